//! KLD-sampling: the bound against Fox's formula, and the resampler's particle count.

use sievemcl::filter::{kld_sample_bound, ParticleSet, ResampleParams, Resampler};
use sievemcl::Pose2;

/// Fox 2003, eq. 9, written out independently of the library.
fn fox(k: usize, err: f64, z: f64) -> usize {
    let k1 = (k - 1) as f64;
    let b = 2.0 / (9.0 * k1);
    (k1 / (2.0 * err) * (1.0 - b + b.sqrt() * z).powi(3)).ceil() as usize
}

#[test]
fn bound_matches_fox_for_several_parameters() {
    for &k in &[2usize, 3, 5, 10, 37, 100, 999, 10_000, 1_000_000] {
        for &(err, z) in &[(0.05, 3.0), (0.01, 2.326), (0.05, 0.99), (0.25, 1.645)] {
            assert_eq!(kld_sample_bound(k, err, z).unwrap(), fox(k, err, z), "k {k} ε {err} z {z}");
        }
    }
    // Hand-checked: k = 10, ε = 0.05, z = 3: b = 2/81, x = 1 − 0.02469 + 0.15713·3 = 1.44671,
    // x³ = 3.02791, n = 9/0.1 · 3.02791 = 272.51… → 273.
    assert_eq!(kld_sample_bound(10, 0.05, 3.0).unwrap(), 273);
}

#[test]
fn resampler_count_follows_the_bound() {
    // 4000 particles on a regular 20 × 20 grid of 0.5 m bins, all yaw 0: the i.i.d. draws occupy
    // (almost) all 400 bins, and the count is the bound of the bins they occupied.
    let mut x = Vec::new();
    let mut y = Vec::new();
    for i in 0..4000 {
        x.push(((i % 20) as f64 + 0.5) * 0.5);
        y.push((((i / 20) % 20) as f64 + 0.5) * 0.5);
    }
    let yaw = vec![0.0; 4000];
    let params = ResampleParams { min_particles: 50, max_particles: 20_000, err: 0.05, z: 3.0 };
    let mut r = Resampler::new();
    let mut rng = sievemcl::filter::rng::stream(1, 1, sievemcl::filter::rng::Stage::Resample, 0);
    let mut set = ParticleSet::from_poses(&x, &y, &yaw);
    let o = r.resample(&mut set, &params, 0.0, |_| Pose2::IDENTITY, None, &mut rng);
    assert!(o.bins > 380 && o.bins <= 400, "{o:?}");
    assert_eq!(o.n_particles, kld_sample_bound(o.bins, 0.05, 3.0).unwrap());
    assert_eq!(set.len(), o.n_particles);
    // Capped at max_particles.
    let capped = ResampleParams { max_particles: 1000, ..params };
    let mut set = ParticleSet::from_poses(&x, &y, &yaw);
    let o = r.resample(&mut set, &capped, 0.0, |_| Pose2::IDENTITY, None, &mut rng);
    assert_eq!(o.n_particles, 1000);
}
