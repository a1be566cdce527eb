//! EM learning of the beam model recovers the parameters that simulated the data; the peak
//! analysis of the paper's Fig. 3.

use std::f64::consts::PI;
use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};
use rand_xoshiro::Xoshiro256PlusPlus;
use sievemcl::analysis::{learn_beam_model, peak_ratio, EmOptions};
use sievemcl::raycast::{ExactCaster, ObstaclePolicy, RayCaster};
use sievemcl::sensor::{BeamModel, BeamModelParams, BeamSelection, Combine, LaserScan};
use sievemcl::{OccupancyGrid, Pose2};

/// A 6 m × 5 m room (0.05 m cells), walled, with two interior boxes.
fn room() -> OccupancyGrid {
    let (w, h) = (120, 100);
    let mut data = vec![0i8; w * h];
    for c in 0..w {
        for r in 0..h {
            let wall = c == 0 || r == 0 || c == w - 1 || r == h - 1;
            let box1 = (30..40).contains(&c) && (20..45).contains(&r);
            let box2 = (80..100).contains(&c) && (60..70).contains(&r);
            if wall || box1 || box2 {
                data[r * w + c] = 100;
            }
        }
    }
    OccupancyGrid::new(w, h, 0.05, Pose2::IDENTITY, data).unwrap()
}

/// Samples one reading from the beam-model mixture of NOTES §2 given the expected range.
fn sample(p: &BeamModelParams, z_star: f64, z_max: f64, rng: &mut Xoshiro256PlusPlus) -> f32 {
    let u: f64 = rng.random();
    if u < p.z_hit {
        // Gaussian truncated to [0, z_max): rejection.
        let n = Normal::new(z_star, p.sigma_hit).unwrap();
        loop {
            let z = n.sample(rng);
            if (0.0..z_max).contains(&z) {
                return z as f32;
            }
        }
    } else if u < p.z_hit + p.z_short {
        // Exponential truncated to [0, z*]: inverse CDF.
        let v: f64 = rng.random();
        let l = p.lambda_short;
        (-(1.0 - v * (1.0 - (-l * z_star).exp())).ln() / l) as f32
    } else if u < p.z_hit + p.z_short + p.z_max {
        f32::INFINITY
    } else {
        (rng.random::<f64>() * z_max) as f32
    }
}

#[test]
fn em_recovers_simulating_parameters() {
    let grid = room();
    let z_max = 6.0;
    let caster = ExactCaster::new(&grid, z_max, ObstaclePolicy::default()).unwrap();
    let truth = BeamModelParams {
        z_hit: 0.7,
        z_short: 0.15,
        z_max: 0.05,
        z_rand: 0.1,
        sigma_hit: 0.1,
        lambda_short: 0.8,
        ..BeamModelParams::default()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(20261212);
    let (m, inc) = (180, 2.0 * PI / 180.0);
    let mut scans = Vec::new();
    let mut poses = Vec::new();
    // 60 scans × 180 beams = 10 800 readings from free poses (rejection on the grid).
    while scans.len() < 60 {
        let pose = Pose2::new(
            rng.random_range(0.2..5.8),
            rng.random_range(0.2..4.8),
            rng.random_range(-PI..PI),
        );
        let (c, r) = grid.world_to_cell(pose.x, pose.y);
        if grid.get(c, r) != Some(0) || caster.cast(pose.x, pose.y, 0.0) < 0.1 {
            continue;
        }
        let ranges = (0..m)
            .map(|k| {
                let zs = (caster.cast(pose.x, pose.y, pose.yaw + k as f64 * inc) as f64).min(z_max);
                sample(&truth, zs, z_max, &mut rng)
            })
            .collect();
        scans.push(LaserScan::new(ranges, 0.0, inc, 0.0, z_max, Pose2::IDENTITY).unwrap());
        poses.push(pose);
    }
    let r = learn_beam_model(&caster, &scans, &poses, &EmOptions::default()).unwrap();
    let p = r.params;
    eprintln!("EM: {r:?}");
    assert!(r.converged, "{r:?}");
    assert_eq!(r.readings, 60 * 180);
    assert_eq!(r.rays_cast, 60 * 180);
    // Tolerances: with ~10 800 readings the binomial std-error of a weight w is
    // √(w(1−w)/n) <= 0.005; 0.02 is 4 std-errors. σ and λ: relative std-error of an MLE from
    // n_c samples ~ 1/√(2 n_c) (σ, n_hit ≈ 7600) and 1/√n_c (λ, n_short ≈ 1600, plus the overlap
    // with z_rand), so 5 % and 15 %.
    for (name, got, want) in [
        ("z_hit", p.z_hit, truth.z_hit),
        ("z_short", p.z_short, truth.z_short),
        ("z_max", p.z_max, truth.z_max),
        ("z_rand", p.z_rand, truth.z_rand),
    ] {
        assert!((got - want).abs() < 0.02, "{name}: {got} vs {want} ({p:?})");
    }
    assert!((p.sigma_hit / truth.sigma_hit - 1.0).abs() < 0.05, "{p:?}");
    assert!((p.lambda_short / truth.lambda_short - 1.0).abs() < 0.15, "{p:?}");
    // The learned model explains the data at least as well as the truth (EM ascends; the
    // truth is not the sample's MLE).
    let truth_ll: f64 = {
        let model = BeamModel::new(truth, Arc::new(caster.clone()), Combine::PRODUCT).unwrap();
        scans
            .iter()
            .zip(&poses)
            .map(|(s, pose)| model.beam_likelihoods(s, *pose).0.iter().map(|v| v.ln()).sum::<f64>())
            .sum()
    };
    assert!(r.log_likelihood >= truth_ll - 1e-6, "{} < {truth_ll}", r.log_likelihood);
    assert!(learn_beam_model(&caster, &scans, &poses[..3], &EmOptions::default()).is_err());
}

#[test]
fn peak_ratio_finds_the_true_pose_and_flattens_with_d() {
    let grid = room();
    let z_max = 6.0;
    let caster = Arc::new(ExactCaster::new(&grid, z_max, ObstaclePolicy::default()).unwrap());
    let params = BeamModelParams::default();
    let model = BeamModel::new(params, caster.clone(), Combine::PRODUCT).unwrap();
    // Candidate poses on a 0.25 m grid of free positions, yaw 0.3; the scans are noiseless
    // from two of them (0.02 m range jitter by a fixed pattern).
    let mut poses = Vec::new();
    for i in 1..24 {
        for j in 1..20 {
            let p = Pose2::new(i as f64 * 0.25, j as f64 * 0.25, 0.3);
            let (c, r) = grid.world_to_cell(p.x, p.y);
            if grid.get(c, r) == Some(0) {
                poses.push(p);
            }
        }
    }
    let truth_idx = [17, poses.len() / 2];
    let (m, inc) = (360, 2.0 * PI / 360.0);
    let scans: Vec<LaserScan> = truth_idx
        .iter()
        .map(|&t| {
            let p = poses[t];
            let ranges = (0..m)
                .map(|k| {
                    caster.cast(p.x, p.y, p.yaw + k as f64 * inc) + 0.02 * ((k % 3) as f32 - 1.0)
                })
                .collect();
            LaserScan::new(ranges, 0.0, inc, 0.0, z_max, Pose2::IDENTITY).unwrap()
        })
        .collect();
    let mut previous = [f64::INFINITY; 2];
    for d in [0.0, 0.05, 0.5] {
        let a = peak_ratio(&model, &scans, &poses, &BeamSelection::Sieve { d }, 0.3).unwrap();
        assert_eq!(a.first, truth_idx.to_vec(), "d = {d}");
        for s in 0..2 {
            let second = a.second[s].unwrap();
            assert!(poses[second].distance(&poses[a.first[s]]) > 0.3);
            let ll = &a.log_likelihoods[s * poses.len()..(s + 1) * poses.len()];
            assert_eq!(a.log_peak_ratio[s], ll[a.first[s]] - ll[second]);
            // Fewer beams, less dominant peak (the paper's Fig. 3 observation).
            assert!(a.log_peak_ratio[s] > 0.0 && a.log_peak_ratio[s] < previous[s], "d = {d}");
            previous[s] = a.log_peak_ratio[s];
        }
    }
}
