//! O(N) resampling: systematic (low-variance) resampling, Walker/Vose alias sampling for
//! KLD-sampling's count, and augmented-MCL recovery injection.

use super::kld::{bin_key, kld_bound_unchecked, BinTable};
use super::modes::{ModeShares, NO_MODE};
use super::particles::ParticleSet;
use crate::geometry::Pose2;
use rand::{Rng, RngCore};

/// Systematic (low-variance) resampling, Probabilistic Robotics table 4.4: `n` evenly spaced
/// pointers `(u + j) / n`, `j = 0 … n−1`, `u ∈ [0, 1)`, walk the cumulative weights once, so the
/// cost is O(N + n) and particle `i` is copied `⌊n·w_i⌋` or `⌈n·w_i⌉` times.
///
/// `weights` must be ≥ 0 and sum to 1 (up to rounding; a shortfall at the end is absorbed by the
/// last particle). Writes the chosen indices, ascending, to `out`.
///
/// Pointer `j` takes the first particle whose cumulative weight `c_i = w_0 + … + w_i` (summed
/// in order) exceeds it. Rather than walk the pointers with a branch per step, which the CPU
/// mispredicts when the weights come in no order (bench `resample_5000`), each particle writes
/// its index at the first pointer it takes (the number of pointers below `c_{i−1}`), and the
/// pointers between take the last index written before them: the walk's result.
pub fn systematic_indices(weights: &[f64], n: usize, u: f64, out: &mut Vec<usize>) {
    out.clear();
    if weights.is_empty() || n == 0 {
        return;
    }
    let step = 1.0 / n as f64;
    let (nf, ni) = (n as f64, n as i64);
    // i64, not usize: one instruction to convert to f64 on x86-64.
    let pointer = |j: i64| (u + j as f64) * step;
    // One slot past the end for the particles after the last pointer.
    out.resize(n + 1, 0);
    let mut cum = 0.0;
    for (i, &w) in weights.iter().enumerate() {
        // The number of pointers below `cum`: ⌊cum·n − u⌋ + 1 up to rounding, then made exact
        // against the pointers themselves. The estimate and the pointers are both within a few
        // ulps of n of the exact values, so it is off by one at most, and only when cum·n − u
        // lies within ~1e-12 of an integer. (Steps, not loops: LLVM turns a `while` here into
        // a vector search whose set-up alone cost 10× the whole walk.)
        let mut k = (crate::math::floor_i64(cum * nf - u) + 1).clamp(0, ni);
        if k > 0 && pointer(k - 1) >= cum {
            k -= 1;
        } else if k < ni && pointer(k) < cum {
            k += 1;
        }
        out[k as usize] = i;
        cum += w;
    }
    out.truncate(n);
    // Pointers no particle starts at take the one before them (indices only grow).
    let mut last = 0;
    for o in out.iter_mut() {
        last = last.max(*o);
        *o = last;
    }
}

/// The pointer walk that [`systematic_indices`] replaces: the reference of its tests.
#[cfg(test)]
fn systematic_walk(weights: &[f64], n: usize, u: f64, out: &mut Vec<usize>) {
    out.clear();
    if weights.is_empty() || n == 0 {
        return;
    }
    let last = weights.len() - 1;
    let step = 1.0 / n as f64;
    let mut i = 0usize;
    let mut cum = weights[0];
    for j in 0..n {
        let target = (u + j as f64) * step;
        while cum <= target && i < last {
            i += 1;
            cum += weights[i];
        }
        out.push(i);
    }
}

/// Walker's alias table (built with Vose's O(N) method) for drawing i.i.d. indices with given
/// probabilities in O(1) each.
#[derive(Debug, Clone, Default)]
pub struct AliasTable {
    prob: Vec<f64>,
    alias: Vec<u32>,
    small: Vec<u32>,
    large: Vec<u32>,
}

impl AliasTable {
    /// Rebuilds the table for `weights` (≥ 0, summing to 1, fewer than 2³² entries), reusing its
    /// memory.
    pub fn rebuild(&mut self, weights: &[f64]) {
        let n = weights.len();
        self.prob.clear();
        self.alias.clear();
        self.small.clear();
        self.large.clear();
        let scale = n as f64 / weights.iter().sum::<f64>().max(f64::MIN_POSITIVE);
        for (i, &w) in weights.iter().enumerate() {
            let p = w * scale;
            self.prob.push(p);
            self.alias.push(i as u32);
            if p < 1.0 {
                self.small.push(i as u32);
            } else {
                self.large.push(i as u32);
            }
        }
        while let (Some(&s), Some(&l)) = (self.small.last(), self.large.last()) {
            self.small.pop();
            self.alias[s as usize] = l;
            let pl = self.prob[l as usize] + self.prob[s as usize] - 1.0;
            self.prob[l as usize] = pl;
            if pl < 1.0 {
                self.large.pop();
                self.small.push(l);
            }
        }
        // Leftovers are 1 up to rounding.
        for &i in self.small.iter().chain(self.large.iter()) {
            self.prob[i as usize] = 1.0;
        }
    }

    /// Draws one index. The table must not be empty.
    #[inline]
    pub fn sample<R: RngCore + ?Sized>(&self, rng: &mut R) -> usize {
        let r = rng.next_u64();
        // High 32 bits pick the column (Lemire's multiply-shift), low 32 bits flip the coin.
        let i = (((r >> 32) * self.prob.len() as u64) >> 32) as usize;
        let coin = (r & 0xFFFF_FFFF) as f64 * (1.0 / 4_294_967_296.0);
        if coin < self.prob[i] {
            i
        } else {
            self.alias[i] as usize
        }
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.prob.len()
    }
    /// Whether the table is empty.
    pub fn is_empty(&self) -> bool {
        self.prob.is_empty()
    }
}

/// Particle-count limits and KLD parameters of a resampling.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResampleParams {
    /// Fewest particles after resampling, ≥ 1 (nav2 `min_particles`).
    pub min_particles: usize,
    /// Most particles after resampling, ≥ `min_particles` (nav2 `max_particles`). With
    /// `min_particles == max_particles` the count is fixed and KLD-sampling is off.
    pub max_particles: usize,
    /// KLD bound ε, in (0, 1) (nav2 `pf_err`).
    pub err: f64,
    /// KLD upper standard-normal quantile, > 0 (nav2 `pf_z`).
    pub z: f64,
}

/// What one resampling did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ResampleOutcome {
    /// Particles after resampling.
    pub n_particles: usize,
    /// Of these, random poses injected by recovery.
    pub injected: usize,
    /// Histogram bins (0.5 m × 0.5 m × 10°) occupied by the KLD count's draws; 0 when the count
    /// is fixed.
    pub bins: usize,
}

/// Resampling with reusable scratch memory: after the first call at a given size, resampling
/// does not allocate.
#[derive(Debug, Clone, Default)]
pub struct Resampler {
    alias: AliasTable,
    bins: BinTable,
    idx: Vec<usize>,
    nx: Vec<f64>,
    ny: Vec<f64>,
    nyaw: Vec<f64>,
    inj: Vec<Pose2>,
    /// The weights drawn from when hypotheses are kept alive.
    q: Vec<f64>,
}

impl Resampler {
    /// A resampler with empty scratch memory.
    pub fn new() -> Self {
        Self::default()
    }

    /// Resamples `set` in place; the new weights are uniform, unless `modes` keeps hypotheses
    /// alive (`filter::modes`).
    ///
    /// - Count: fixed at `max_particles` when `min_particles == max_particles`; otherwise
    ///   KLD-sampling (Fox 2003): i.i.d. draws from the weighted set (O(1) each with an alias
    ///   table) are counted into 0.5 m × 0.5 m × 10° bins until their number reaches
    ///   [`kld_sample_bound`](super::kld_sample_bound) of the occupied bins, clamped to
    ///   `[min_particles, max_particles]`, as amcl's `pf_update_resample`.
    /// - Each of these draws is, with probability `inject_prob`, a random pose from
    ///   `random_pose` instead (augmented MCL, Probabilistic Robotics table 8.3).
    /// - The particles that are not injected are then drawn with systematic resampling, which
    ///   has lower variance than the i.i.d. draws that fixed the count.
    ///
    /// - With `modes` (the shares and each particle's hypothesis), the draws are from the
    ///   weights times each particle's `ModeShares::factor`, and each drawn particle's new
    ///   weight is the inverse factor (normalised; the injected ones weigh as an unboosted
    ///   draw): every hypothesis keeps its probability mass, in expectation, with at least its
    ///   floor of particles.
    ///
    /// All numbers come from `rng`, in a fixed order: the result is a function of `set`, the
    /// parameters and the stream only. O(N_old + N_new).
    pub fn resample<R, F>(
        &mut self,
        set: &mut ParticleSet,
        params: &ResampleParams,
        inject_prob: f64,
        mut random_pose: F,
        modes: Option<(&ModeShares, &[u8])>,
        rng: &mut R,
    ) -> ResampleOutcome
    where
        R: Rng + ?Sized,
        F: FnMut(&mut R) -> Pose2,
    {
        let old_n = set.len();
        self.inj.clear();
        let max = params.max_particles.max(1);
        let min = params.min_particles.clamp(1, max);
        let inject_prob = if inject_prob.is_finite() { inject_prob.clamp(0.0, 1.0) } else { 0.0 };
        if old_n == 0 {
            return ResampleOutcome::default();
        }
        if let Some((shares, labels)) = modes {
            self.q.clear();
            let w = set.weights().iter().zip(labels);
            self.q.extend(w.map(|(&w, &m)| w * shares.factor(m)));
        }
        let draw: &[f64] = if modes.is_some() { &self.q } else { set.weights() };
        let (n, bins) = if min == max {
            for _ in 0..max {
                if inject_prob > 0.0 && rng.random::<f64>() < inject_prob {
                    self.inj.push(random_pose(rng));
                }
            }
            (max, 0)
        } else {
            self.alias.rebuild(draw);
            self.bins.reset(max);
            let mut n = 0usize;
            while n < max {
                let key = if inject_prob > 0.0 && rng.random::<f64>() < inject_prob {
                    let p = random_pose(rng);
                    self.inj.push(p);
                    bin_key(p.x, p.y, p.yaw)
                } else {
                    let j = self.alias.sample(rng);
                    bin_key(set.x[j], set.y[j], set.yaw[j])
                };
                self.bins.insert(key);
                n += 1;
                let bound = kld_bound_unchecked(self.bins.len(), params.err, params.z);
                if n >= bound.clamp(min, max) {
                    break;
                }
            }
            (n, self.bins.len())
        };
        let injected = self.inj.len();
        let drawn = n - injected;
        let u: f64 = rng.random();
        systematic_indices(draw, drawn, u, &mut self.idx);
        // One array at a time, each a gather of known length (no capacity check per push).
        let idx = &self.idx;
        for (new, old) in
            [(&mut self.nx, &set.x), (&mut self.ny, &set.y), (&mut self.nyaw, &set.yaw)]
        {
            new.clear();
            new.extend(idx.iter().map(|&i| old[i]));
        }
        self.nx.extend(self.inj.iter().map(|p| p.x));
        self.ny.extend(self.inj.iter().map(|p| p.y));
        self.nyaw.extend(self.inj.iter().map(|p| p.yaw));
        // The new poses become the set's, the old ones the next resampling's scratch.
        set.swap_poses(&mut self.nx, &mut self.ny, &mut self.nyaw);
        if let Some((shares, labels)) = modes {
            let drawn = self.idx.iter().map(|&i| 1.0 / shares.factor(labels[i]));
            let unboosted = 1.0 / shares.factor(NO_MODE);
            set.set_relative_weights(drawn.chain(std::iter::repeat_n(unboosted, injected)));
        }
        ResampleOutcome { n_particles: n, injected, bins }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn systematic_copies_floor_or_ceil() {
        let w = [0.1, 0.0, 0.45, 0.05, 0.4];
        let mut out = Vec::new();
        for &u in &[0.0, 0.3, 0.999] {
            systematic_indices(&w, 20, u, &mut out);
            assert_eq!(out.len(), 20);
            for (i, &wi) in w.iter().enumerate() {
                let c = out.iter().filter(|&&j| j == i).count() as f64;
                let e = 20.0 * wi;
                assert!(c >= e.floor() - 1e-9 && c <= e.ceil() + 1e-9, "u {u} i {i}: {c} vs {e}");
            }
            assert!(out.windows(2).all(|p| p[0] <= p[1]));
        }
    }

    #[test]
    fn systematic_indices_equal_the_pointer_walk() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        let (mut got, mut want) = (Vec::new(), Vec::new());
        for case in 0..400 {
            let len = 1 + case % 97 * 13;
            // Peaked, flat, with zeros, and with a shortfall at the end.
            let mut w: Vec<f64> = (0..len)
                .map(|i| match case % 4 {
                    0 => (-((i as f64 - len as f64 / 3.0).powi(2)) / 50.0).exp(),
                    1 => 1.0,
                    2 => {
                        if rng.random::<f64>() < 0.7 {
                            0.0
                        } else {
                            rng.random::<f64>()
                        }
                    }
                    _ => rng.random::<f64>().powi(8),
                })
                .collect();
            if w.iter().sum::<f64>() == 0.0 {
                w[0] = 1.0;
            }
            let total: f64 = w.iter().sum();
            let short = if case % 5 == 0 { 1.0 - 1e-9 } else { 1.0 };
            w.iter_mut().for_each(|v| *v *= short / total);
            for n in [1, 2, len, 3 * len + 1, 5000] {
                let u = if case % 7 == 0 { 0.0 } else { rng.random::<f64>() };
                systematic_indices(&w, n, u, &mut got);
                systematic_walk(&w, n, u, &mut want);
                assert_eq!(got, want, "case {case} n {n} u {u}");
            }
        }
        // Pointers that fall exactly on cumulative weights.
        let w = [0.25, 0.25, 0.0, 0.5];
        for u in [0.0, 0.5, 0.999] {
            systematic_indices(&w, 8, u, &mut got);
            systematic_walk(&w, 8, u, &mut want);
            assert_eq!(got, want, "u {u}");
        }
    }

    #[test]
    fn alias_matches_probabilities() {
        // 200 000 draws: the std-dev of a frequency p is sqrt(p(1−p)/n) ≤ 0.0012; 5σ = 0.006.
        let w = [0.5, 0.25, 0.125, 0.0, 0.125];
        let mut t = AliasTable::default();
        t.rebuild(&w);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let mut c = [0usize; 5];
        let n = 200_000;
        for _ in 0..n {
            c[t.sample(&mut rng)] += 1;
        }
        for (ci, wi) in c.iter().zip(w) {
            assert!((*ci as f64 / n as f64 - wi).abs() < 0.006, "{c:?}");
        }
        assert_eq!(c[3], 0);
    }

    #[test]
    fn kld_count_grows_with_spread() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
        let params = ResampleParams { min_particles: 10, max_particles: 5000, err: 0.05, z: 3.0 };
        let mut r = Resampler::new();
        // All particles in one bin: the count is min_particles.
        let mut tight = ParticleSet::from_poses(&[0.1; 1000], &[0.1; 1000], &[0.01; 1000]);
        let o = r.resample(&mut tight, &params, 0.0, |_| Pose2::IDENTITY, None, &mut rng);
        assert_eq!((o.n_particles, o.bins, tight.len()), (10, 1, 10));
        // Spread over 100 x-bins: the count is the KLD bound of the occupied bins.
        let xs: Vec<f64> = (0..1000).map(|i| (i % 100) as f64 * 0.5 + 0.25).collect();
        let mut wide = ParticleSet::from_poses(&xs, &[0.1; 1000], &[0.01; 1000]);
        let o = r.resample(&mut wide, &params, 0.0, |_| Pose2::IDENTITY, None, &mut rng);
        assert_eq!(o.n_particles, kld_bound_unchecked(o.bins, 0.05, 3.0).clamp(10, 5000));
        assert!(o.bins > 50 && o.bins <= 100, "{o:?}");
        assert!((wide.weights().iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn injection_rate() {
        // 4000 particles, injection probability 0.25: the count is Binomial(4000, 0.25),
        // std-dev 27; 5σ = 137.
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let params = ResampleParams { min_particles: 4000, max_particles: 4000, err: 0.05, z: 3.0 };
        let mut set = ParticleSet::from_poses(&[0.0; 4000], &[0.0; 4000], &[0.0; 4000]);
        let far = Pose2::new(50.0, 50.0, 1.0);
        let o = Resampler::new().resample(&mut set, &params, 0.25, |_| far, None, &mut rng);
        assert!((o.injected as f64 - 1000.0).abs() < 137.0, "{o:?}");
        assert_eq!(set.x().iter().filter(|&&x| x == 50.0).count(), o.injected);
    }

    #[test]
    fn a_small_hypothesis_keeps_its_floor_of_particles_and_its_mass() {
        // 2000 particles at x = 0 and 10 at x = 10 holding 0.5 % of the weight: plain
        // resampling draws about 10 of them; kept alive, it draws 2 % of the set and each
        // drawn particle weighs a quarter, so its mass stays 0.5 %.
        let n = 2010;
        let x: Vec<f64> = (0..n).map(|i| if i < 2000 { 0.0 } else { 10.0 }).collect();
        let mut set = ParticleSet::from_poses(&x, &vec![0.0; n], &vec![0.0; n]);
        let ll: Vec<f64> =
            (0..n).map(|i| if i < 2000 { 0.0 } else { (0.005 / 0.995 * 200.0f64).ln() }).collect();
        set.reweight(&ll);
        let labels: Vec<u8> = (0..n).map(|i| u8::from(i >= 2000)).collect();
        let shares = ModeShares::new(&[0.995, 0.005]).unwrap();
        let params = ResampleParams { min_particles: 2000, max_particles: 2000, err: 0.05, z: 3.0 };
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let mut r = Resampler::new();
        r.resample(&mut set, &params, 0.0, |_| Pose2::IDENTITY, Some((&shares, &labels)), &mut rng);
        let far: Vec<usize> = (0..set.len()).filter(|&i| set.x()[i] == 10.0).collect();
        assert!((far.len() as i64 - 40).abs() <= 1, "{}", far.len());
        let mass: f64 = far.iter().map(|&i| set.weights()[i]).sum();
        assert!((mass - 0.005).abs() < 2e-4, "{mass}");
        assert!((set.weights().iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }
}
