//! Motion-model sampling, one core: particles per second for N ∈ {1k, 5k, 20k, 100k}, per model
//! (conditioned once on an odometry delta of 0.2 m / 0.1 rad, then sampled per particle).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use sievemcl::motion::{
    DifferentialDrive, MotionModel, MotionStep, NoiseForm, OmniAlphaLayout, Omnidirectional,
};
use sievemcl::Pose2;

fn motion(c: &mut Criterion) {
    let prev = Pose2::new(1.0, 2.0, 0.3);
    let curr = prev * Pose2::new(0.2, 0.01, 0.1);
    let diff = DifferentialDrive::new([0.2; 4], NoiseForm::Corrected).expect("model");
    let omni =
        Omnidirectional::new([0.2; 5], NoiseForm::Corrected, OmniAlphaLayout::Nav2).expect("model");
    let mut g = c.benchmark_group("motion_sample");
    for n in [1_000usize, 5_000, 20_000, 100_000] {
        let mut x = vec![1.0; n];
        let mut y = vec![2.0; n];
        let mut t = vec![0.3; n];
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::new("diff-corrected", n), &n, |b, _| {
            b.iter(|| {
                let step = diff.condition(&prev, &curr);
                step.sample_all(&mut x, &mut y, &mut t, &mut rng);
                black_box(x[0])
            })
        });
        g.bench_with_input(BenchmarkId::new("omni-nav2", n), &n, |b, _| {
            b.iter(|| {
                let step = omni.condition(&prev, &curr);
                step.sample_all(&mut x, &mut y, &mut t, &mut rng);
                black_box(x[0])
            })
        });
    }
    g.finish();
}

criterion_group!(benches, motion);
criterion_main!(benches);
