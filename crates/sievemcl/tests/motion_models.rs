//! Motion models: exact zero-noise motion, and the mean and spread of the noise.

use std::f64::consts::{FRAC_PI_2, PI};

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use sievemcl::geometry::{angle_diff, Pose2};
use sievemcl::motion::{
    DifferentialDrive, MotionModel, MotionStep, NoiseForm, OmniAlphaLayout, Omnidirectional,
    Stationary,
};

fn close(a: &Pose2, b: &Pose2, tol: f64) -> bool {
    (a.x - b.x).abs() < tol && (a.y - b.y).abs() < tol && angle_diff(a.yaw, b.yaw).abs() < tol
}

/// Zero noise: a particle at `start` ends at `start ⊕ (prev⁻¹ ⊕ curr)`, whatever the odometry
/// frame, for each model and noise form.
#[test]
fn zero_noise_cases_are_exact() {
    let cases = [
        ("translate", Pose2::new(1.5, 0.0, 0.0)),
        ("rotate-translate-rotate", Pose2::new(0.8, 0.6, -1.1)),
        ("backwards", Pose2::new(-0.7, 0.0, 0.0)),
        ("backwards with a turn", Pose2::new(-0.5, -0.2, 0.4)),
        ("rotate in place", Pose2::new(0.0, 0.0, 2.5)),
        ("sideways", Pose2::new(0.0, 0.9, 0.0)),
    ];
    let prev = Pose2::new(-3.0, 2.0, 2.2);
    let start = Pose2::new(4.0, 1.0, -0.4);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    for noise in [NoiseForm::Corrected, NoiseForm::AmclLegacy] {
        let diff = DifferentialDrive::new([0.0; 4], noise).unwrap();
        for layout in [OmniAlphaLayout::Ros1, OmniAlphaLayout::Nav2] {
            let omni = Omnidirectional::new([0.0; 5], noise, layout).unwrap();
            for (name, delta) in &cases {
                let curr = prev * *delta;
                let want = start * *delta;
                let d = diff.condition(&prev, &curr).sample(start, &mut rng);
                let o = omni.condition(&prev, &curr).sample(start, &mut rng);
                // The differential model cannot move sideways exactly: it turns, drives, turns,
                // which reaches the same pose.
                assert!(close(&d, &want, 1e-9), "diff {noise:?} {name}: {d:?} vs {want:?}");
                assert!(close(&o, &want, 1e-9), "omni {noise:?} {layout:?} {name}: {o:?}");
            }
        }
    }
    // Backwards by hand: facing +x at the origin, 1 m back ends at (−1, 0) facing +x.
    let diff = DifferentialDrive::new([0.0; 4], NoiseForm::Corrected).unwrap();
    let step = diff.condition(&Pose2::IDENTITY, &Pose2::new(-1.0, 0.0, 0.0));
    let p = step.sample(Pose2::IDENTITY, &mut rng);
    assert!(close(&p, &Pose2::new(-1.0, 0.0, 0.0), 1e-12), "{p:?}");
    // Rotate-translate-rotate by hand: from (0,0,0) to (0, 1, π/2) is rot1 = π/2, trans 1,
    // rot2 = 0; applied at (2, 0, π/2) it ends at (1, 0, π).
    let step = diff.condition(&Pose2::IDENTITY, &Pose2::new(0.0, 1.0, FRAC_PI_2));
    let p = step.sample(Pose2::new(2.0, 0.0, FRAC_PI_2), &mut rng);
    assert!(close(&p, &Pose2::new(1.0, 0.0, PI), 1e-12), "{p:?}");
}

struct Moments {
    mean: [f64; 3],
    sd: [f64; 3],
}

fn moments(samples: &[Pose2], reference: &Pose2) -> Moments {
    let n = samples.len() as f64;
    let d: Vec<[f64; 3]> = samples
        .iter()
        .map(|p| [p.x - reference.x, p.y - reference.y, angle_diff(p.yaw, reference.yaw)])
        .collect();
    let mut mean = [0.0; 3];
    let mut sd = [0.0; 3];
    for k in 0..3 {
        mean[k] = d.iter().map(|v| v[k]).sum::<f64>() / n;
        sd[k] = (d.iter().map(|v| (v[k] - mean[k]).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    }
    Moments { mean, sd }
}

/// Statistics of the differential model, translation only: with only α3, `δtrans ~ N(t, α3 t²)`
/// and the rotations are exact, so x spreads with σ = sqrt(α3)·t and y, yaw not at all.
///
/// n = 40 000 samples: the standard error of a mean is σ/√n (0.5 % of σ), of a standard deviation
/// σ/√(2n) (0.35 % of σ); the tolerances are 5 standard errors, so a correct model fails with
/// probability below 1e-6 and a factor error (variance vs std-dev, a missing square root) is far
/// outside them.
#[test]
fn differential_translation_noise_statistics() {
    let n = 40_000;
    let t = 2.0;
    let a3 = 0.01; // σ = 0.1 · 2 = 0.2 m (corrected); legacy σ = 0.01 · 4 = 0.04 m.
    let start = Pose2::new(1.0, 1.0, 0.0);
    for (noise, sigma) in [(NoiseForm::Corrected, 0.2), (NoiseForm::AmclLegacy, 0.04)] {
        let m = DifferentialDrive::new([0.0, 0.0, a3, 0.0], noise).unwrap();
        let step = m.condition(&Pose2::IDENTITY, &Pose2::new(t, 0.0, 0.0));
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        let s: Vec<Pose2> = (0..n).map(|_| step.sample(start, &mut rng)).collect();
        let mo = moments(&s, &Pose2::new(start.x + t, start.y, start.yaw));
        let se_mean = sigma / (n as f64).sqrt();
        let se_sd = sigma / (2.0 * n as f64).sqrt();
        assert!(mo.mean[0].abs() < 5.0 * se_mean, "{noise:?} mean {}", mo.mean[0]);
        assert!((mo.sd[0] - sigma).abs() < 5.0 * se_sd, "{noise:?} sd {} vs {sigma}", mo.sd[0]);
        assert!(mo.sd[1] < 1e-12 && mo.sd[2] < 1e-12);
    }
}

/// Rotation noise of the differential model for an in-place turn: δrot1 = 0, δtrans = 0,
/// δrot2 = θ, so only δrot2 is perturbed, with σ = sqrt(α1)·|θ|; position unchanged (α4 = 0).
/// Same sample size and 5-standard-error tolerances as above.
#[test]
fn differential_rotation_noise_statistics() {
    let n = 40_000;
    let theta = 1.0;
    let m = DifferentialDrive::new([0.04, 0.0, 0.0, 0.0], NoiseForm::Corrected).unwrap();
    let step = m.condition(&Pose2::IDENTITY, &Pose2::new(0.0, 0.0, theta));
    assert_eq!((step.rot1, step.trans), (0.0, 0.0));
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(12);
    let start = Pose2::new(0.0, 0.0, 0.5);
    let s: Vec<Pose2> = (0..n).map(|_| step.sample(start, &mut rng)).collect();
    let mo = moments(&s, &Pose2::new(0.0, 0.0, 0.5 + theta));
    let sigma = 0.2;
    assert!(mo.mean[2].abs() < 5.0 * sigma / (n as f64).sqrt(), "{}", mo.mean[2]);
    assert!((mo.sd[2] - sigma).abs() < 5.0 * sigma / (2.0 * n as f64).sqrt(), "{}", mo.sd[2]);
    assert!(mo.sd[0] < 1e-12 && mo.sd[1] < 1e-12);
}

/// Omnidirectional (nav2 layout): driving 1 m straight with α3 (along) and α5 (strafe) gives
/// independent Gaussian errors along and across the heading, σ_along = sqrt(α3), σ_across =
/// sqrt(α5); here the heading is +y in the map, so along = y and across = x.
#[test]
fn omni_noise_statistics() {
    let n = 40_000;
    let m = Omnidirectional::new(
        [0.0, 0.0, 0.09, 0.0, 0.01],
        NoiseForm::Corrected,
        OmniAlphaLayout::Nav2,
    )
    .unwrap();
    let step = m.condition(&Pose2::IDENTITY, &Pose2::new(1.0, 0.0, 0.0));
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(13);
    let start = Pose2::new(0.0, 0.0, FRAC_PI_2);
    let s: Vec<Pose2> = (0..n).map(|_| step.sample(start, &mut rng)).collect();
    let mo = moments(&s, &Pose2::new(0.0, 1.0, FRAC_PI_2));
    let rn = (n as f64).sqrt();
    let r2n = (2.0 * n as f64).sqrt();
    assert!(mo.mean[0].abs() < 5.0 * 0.1 / rn && mo.mean[1].abs() < 5.0 * 0.3 / rn);
    assert!((mo.sd[1] - 0.3).abs() < 5.0 * 0.3 / r2n, "along {}", mo.sd[1]);
    assert!((mo.sd[0] - 0.1).abs() < 5.0 * 0.1 / r2n, "across {}", mo.sd[0]);
    assert!(mo.sd[2] < 1e-12);
}

/// The stationary model ignores the odometry and diffuses with the configured std-devs.
#[test]
fn stationary_diffusion_statistics() {
    let n = 40_000;
    let m = Stationary::new(0.05, 0.02).unwrap();
    let step = m.condition(&Pose2::IDENTITY, &Pose2::new(5.0, 5.0, 1.0));
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(14);
    let start = Pose2::new(1.0, 2.0, 3.0);
    let s: Vec<Pose2> = (0..n).map(|_| step.sample(start, &mut rng)).collect();
    let mo = moments(&s, &start);
    let r2n = (2.0 * n as f64).sqrt();
    for (k, sigma) in [(0, 0.05), (1, 0.05), (2, 0.02)] {
        assert!(mo.mean[k].abs() < 5.0 * sigma / (n as f64).sqrt(), "mean {k}");
        assert!((mo.sd[k] - sigma).abs() < 5.0 * sigma / r2n, "sd {k}: {}", mo.sd[k]);
    }
    assert!(Stationary::new(-0.1, 0.0).is_err());
}

/// Sampling a slice equals sampling one particle at a time with the same stream.
#[test]
fn sample_all_matches_sample() {
    let m = DifferentialDrive::new([0.1, 0.05, 0.1, 0.05], NoiseForm::Corrected).unwrap();
    let step = m.condition(&Pose2::IDENTITY, &Pose2::new(0.3, 0.1, 0.2));
    let mut x = vec![0.0, 1.0, 2.0];
    let mut y = vec![0.0, -1.0, 0.5];
    let mut t = vec![0.0, 3.0, -2.0];
    let starts: Vec<Pose2> = (0..3).map(|i| Pose2 { x: x[i], y: y[i], yaw: t[i] }).collect();
    let mut r1 = Xoshiro256PlusPlus::seed_from_u64(5);
    let mut r2 = Xoshiro256PlusPlus::seed_from_u64(5);
    step.sample_all(&mut x, &mut y, &mut t, &mut r1);
    for (i, s) in starts.iter().enumerate() {
        let p = step.sample(*s, &mut r2);
        assert_eq!((p.x, p.y, p.yaw), (x[i], y[i], t[i]));
    }
}
