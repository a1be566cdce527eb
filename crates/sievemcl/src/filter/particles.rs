//! The particle set: poses and weights, structure-of-arrays.

use rayon::prelude::*;

use crate::geometry::Pose2;
use crate::par;
use crate::sensor::PoseSlice;

/// Particles per chunk of [`ParticleSet::reweight`]'s sums (and of [`ParticleSet::ess`]'s, so
/// that both give the same bits): the filter's chunk, so that the filter takes each chunk into
/// the reweight as soon as its model has weighed it ([`reweight_chunk`]).
pub(crate) const REWEIGHT_CHUNK: usize = crate::filter::rng::CHUNK;

/// The first pass of a reweight over one chunk: its largest log weight and the sum of its
/// weights relative to that.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ChunkWeights {
    max: f64,
    sum: f64,
}

/// The second pass of a reweight ([`ParticleSet::reweight_scales`]): per chunk of
/// [`REWEIGHT_CHUNK`] particles the factor of its weights, and the log normaliser.
#[derive(Debug, Clone)]
pub(crate) struct ReweightScales {
    factors: Vec<f64>,
    lse: f64,
}

impl ReweightScales {
    /// Finishes chunk `k` (`lw`, `w`: its log weights and the weights its first pass wrote):
    /// the normalised log weights and weights; returns their Σ w².
    #[inline]
    pub(crate) fn scale_chunk(&self, k: usize, lw: &mut [f64], w: &mut [f64]) -> f64 {
        let (f, lse) = (self.factors[k], self.lse);
        let mut sq = 0.0;
        for (lw, w) in lw.iter_mut().zip(w) {
            *lw -= lse;
            *w *= f;
            sq += *w * *w;
        }
        sq
    }

    /// The reweight's result, given every chunk's [`scale_chunk`](Self::scale_chunk), in order.
    pub(crate) fn reweight(&self, squares: &[f64]) -> Reweight {
        // Before the update Σ w = 1, so lse = ln Σ w_i p_i.
        Reweight {
            log_mean_likelihood: self.lse,
            uniform_fallback: false,
            ess: ess_of(squares.iter().sum()),
        }
    }
}

/// The first pass of [`ParticleSet::reweight`] over one chunk of [`REWEIGHT_CHUNK`] particles
/// (`lw`, `w`: its log weights and weights; `ll`: their log likelihoods, NaN counting as 0):
/// adds the log likelihoods to the log weights, and writes the weights relative to the
/// chunk's largest log weight (one exp per particle, `math::exp_slice`). Finished by
/// [`ParticleSet::finish_reweight`].
pub(crate) fn reweight_chunk(lw: &mut [f64], w: &mut [f64], ll: &[f64]) -> ChunkWeights {
    let mut max = f64::NEG_INFINITY;
    for (lw, &ll) in lw.iter_mut().zip(ll) {
        let ll = if ll.is_nan() { f64::NEG_INFINITY } else { ll };
        *lw += ll;
        if *lw > max {
            max = *lw;
        }
    }
    if !max.is_finite() {
        // −∞: every weight of the chunk is 0; +∞: the whole set falls back (`finish_reweight`).
        w.iter_mut().for_each(|w| *w = 0.0);
        return ChunkWeights { max, sum: 0.0 };
    }
    for (w, &lw) in w.iter_mut().zip(lw.iter()) {
        *w = lw - max;
    }
    crate::math::exp_slice(w);
    let mut sum = 0.0;
    for &w in w.iter() {
        sum += w;
    }
    ChunkWeights { max, sum }
}

/// Particles as structure-of-arrays: poses `map_from_base` and normalised weights, kept both as
/// logarithms (for updates that multiply likelihoods without underflow) and as plain numbers.
///
/// Invariants after every public operation: all vectors have the same length; `weights` sum to 1
/// (up to rounding) and are finite and ≥ 0; `log_weights[i] == weights[i].ln()`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParticleSet {
    /// x [m] in the map frame.
    pub(crate) x: Vec<f64>,
    /// y [m] in the map frame.
    pub(crate) y: Vec<f64>,
    /// yaw [rad] in the map frame, in (−π, π].
    pub(crate) yaw: Vec<f64>,
    log_w: Vec<f64>,
    w: Vec<f64>,
}

/// What a reweighting did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reweight {
    /// `ln Σ_i w_i · p_i` with the weights before the update and the likelihoods `p_i`: the log
    /// of the weighted mean likelihood (the filter's estimate of p(z_t | z_1:t−1)). −∞ when every
    /// likelihood is 0.
    pub log_mean_likelihood: f64,
    /// True when every likelihood underflowed (or was NaN) and the weights were reset to uniform.
    pub uniform_fallback: bool,
    /// The effective sample size of the new weights ([`ParticleSet::ess`], the same bits).
    pub ess: f64,
}

/// `1 / Σ w²` from Σ w² (0 when it is not positive: an empty set).
fn ess_of(sum_sq: f64) -> f64 {
    if sum_sq > 0.0 {
        1.0 / sum_sq
    } else {
        0.0
    }
}

impl ParticleSet {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// A set with the given poses and uniform weights. The three slices must have equal length
    /// (the shortest one wins otherwise).
    pub fn from_poses(x: &[f64], y: &[f64], yaw: &[f64]) -> Self {
        let n = x.len().min(y.len()).min(yaw.len());
        let mut s = ParticleSet {
            x: x[..n].to_vec(),
            y: y[..n].to_vec(),
            yaw: yaw[..n].iter().map(|&a| crate::geometry::normalize_angle(a)).collect(),
            log_w: Vec::new(),
            w: Vec::new(),
        };
        s.set_uniform();
        s
    }

    /// Number of particles.
    #[inline]
    pub fn len(&self) -> usize {
        self.poses().len()
    }
    /// Whether the set is empty.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.poses().is_empty()
    }
    /// x [m] in the map frame.
    pub fn x(&self) -> &[f64] {
        &self.x
    }
    /// y [m] in the map frame.
    pub fn y(&self) -> &[f64] {
        &self.y
    }
    /// yaw [rad] in the map frame, in (−π, π].
    pub fn yaw(&self) -> &[f64] {
        &self.yaw
    }
    /// Normalised weights, summing to 1.
    pub fn weights(&self) -> &[f64] {
        &self.w
    }
    /// Natural logarithms of the normalised weights (−∞ for weight 0).
    pub fn log_weights(&self) -> &[f64] {
        &self.log_w
    }
    /// Pose of particle `i`.
    #[inline]
    pub fn pose(&self, i: usize) -> Pose2 {
        self.poses().get(i)
    }
    /// The poses as a [`PoseSlice`] for observation models (and the set's pose accessors).
    #[inline]
    pub fn poses(&self) -> PoseSlice<'_> {
        PoseSlice { x: &self.x, y: &self.y, yaw: &self.yaw }
    }

    /// Sets every weight to `1/N`.
    pub fn set_uniform(&mut self) {
        let n = self.x.len();
        let w = 1.0 / n.max(1) as f64;
        self.w.clear();
        self.w.resize(n, w);
        self.log_w.clear();
        self.log_w.resize(n, w.ln());
    }

    /// Exchanges the poses with `x`, `y`, `yaw` (of equal lengths; the weights become
    /// uniform): no copy.
    pub(crate) fn swap_poses(&mut self, x: &mut Vec<f64>, y: &mut Vec<f64>, yaw: &mut Vec<f64>) {
        debug_assert!(x.len() == y.len() && y.len() == yaw.len());
        std::mem::swap(&mut self.x, x);
        std::mem::swap(&mut self.y, y);
        std::mem::swap(&mut self.yaw, yaw);
        self.set_uniform();
    }

    /// Sets the weights in proportion to `rel` (one finite value > 0 per particle), normalised
    /// (a serial sum: the same bits at any thread count).
    pub(crate) fn set_relative_weights(&mut self, rel: impl Iterator<Item = f64>) {
        self.w.clear();
        self.w.extend(rel);
        debug_assert_eq!(self.w.len(), self.x.len());
        let inv = 1.0 / self.w.iter().sum::<f64>();
        self.log_w.clear();
        for w in &mut self.w {
            *w *= inv;
            self.log_w.push(w.ln());
        }
    }

    /// Resizes to `n` particles (new ones at the origin) with uniform weights; for initialisers
    /// that then write every pose.
    pub(crate) fn resize_uniform(&mut self, n: usize) {
        self.x.resize(n, 0.0);
        self.y.resize(n, 0.0);
        self.yaw.resize(n, 0.0);
        self.set_uniform();
    }

    /// Mutable pose arrays (x, y, yaw).
    pub(crate) fn poses_mut(&mut self) -> (&mut [f64], &mut [f64], &mut [f64]) {
        (&mut self.x, &mut self.y, &mut self.yaw)
    }

    /// Appends `m` particles at the origin that share the probability mass `mass` in (0, 1)
    /// equally, scaling the current weights by `1 − mass`; returns the index of the first new
    /// particle, whose poses the caller then writes. An empty set gets weights `1/m`.
    pub(crate) fn append_with_mass(&mut self, m: usize, mass: f64) -> usize {
        let first = self.len();
        if m == 0 {
            return first;
        }
        let (keep, each) =
            if first == 0 { (0.0, 1.0 / m as f64) } else { (1.0 - mass, mass / m as f64) };
        for (lw, w) in self.log_w.iter_mut().zip(self.w.iter_mut()) {
            *w *= keep;
            *lw += keep.ln();
        }
        self.x.resize(first + m, 0.0);
        self.y.resize(first + m, 0.0);
        self.yaw.resize(first + m, 0.0);
        self.w.resize(first + m, each);
        self.log_w.resize(first + m, each.ln());
        first
    }

    /// Multiplies every weight by `exp(log_likelihoods[i])` and renormalises, in log space with
    /// the log-sum-exp trick, so no finite input produces NaN or all-zero weights. NaN
    /// likelihoods count as 0. If every product is 0 (all −∞), the weights become uniform and the
    /// result says so. `log_likelihoods.len()` must equal `len()`.
    pub fn reweight(&mut self, log_likelihoods: &[f64]) -> Reweight {
        debug_assert_eq!(log_likelihoods.len(), self.len());
        let chunks = (self.log_w.par_chunks_mut(REWEIGHT_CHUNK))
            .zip(self.w.par_chunks_mut(REWEIGHT_CHUNK))
            .zip(log_likelihoods.par_chunks(REWEIGHT_CHUNK));
        let parts: Vec<ChunkWeights> =
            par::collect(chunks.map(|((lw, w), ll)| reweight_chunk(lw, w, ll)));
        self.finish_reweight(&parts)
    }

    /// The poses, log weights and weights (x, y, yaw, log w, w), borrowed apart: for a loop
    /// that moves and weighs a chunk of [`REWEIGHT_CHUNK`] particles and takes it into the
    /// reweight at once ([`reweight_chunk`], then [`finish_reweight`](Self::finish_reweight)).
    #[allow(clippy::type_complexity)] // Five arrays of one set.
    pub(crate) fn parts_mut(
        &mut self,
    ) -> (&mut [f64], &mut [f64], &mut [f64], &mut [f64], &mut [f64]) {
        (&mut self.x, &mut self.y, &mut self.yaw, &mut self.log_w, &mut self.w)
    }

    /// The second pass of [`reweight`](Self::reweight), given the first pass's
    /// [`reweight_chunk`] of every chunk of [`REWEIGHT_CHUNK`] particles, in order.
    pub(crate) fn finish_reweight(&mut self, parts: &[ChunkWeights]) -> Reweight {
        let scales = match self.reweight_scales(parts) {
            Ok(s) => s,
            Err(fallback) => return fallback,
        };
        let chunks = (self.log_w.par_chunks_mut(REWEIGHT_CHUNK))
            .zip(self.w.par_chunks_mut(REWEIGHT_CHUNK))
            .enumerate();
        let squares: Vec<f64> =
            par::collect(chunks.map(|(k, (lw, w))| scales.scale_chunk(k, lw, w)));
        scales.reweight(&squares)
    }

    /// The scalar part of the second pass of a reweight: each chunk's factor and the log
    /// normaliser, for [`ReweightScales::scale_chunk`]; or, when there is nothing to normalise
    /// against (every likelihood 0, or one +∞: a model bug), the weights made uniform and the
    /// reweight's result.
    pub(crate) fn reweight_scales(
        &mut self,
        parts: &[ChunkWeights],
    ) -> Result<ReweightScales, Reweight> {
        // Two passes over fixed chunks, the same bits at any thread count. The first added the
        // log likelihoods and, per chunk, took its maximum m_c and its weights relative to it
        // and their sum; the second scales each chunk by e^(m_c − max) / Σ and shifts the log
        // weights by lse = ln Σ e^(v_i). Every sum runs over a chunk, then over the chunks in
        // order (a serial sum of 5000 terms is a chain of dependent additions).
        debug_assert_eq!(parts.len(), self.len().div_ceil(REWEIGHT_CHUNK));
        let max = parts.iter().fold(f64::NEG_INFINITY, |m, c| if c.max > m { c.max } else { m });
        if !max.is_finite() {
            self.set_uniform();
            return Err(Reweight {
                log_mean_likelihood: max,
                uniform_fallback: true,
                ess: self.ess(),
            });
        }
        // e^(m_c − max) per chunk (0 for a chunk of zeros), then Σ = Σ_c e^(m_c − max) Σ_c.
        let scale: Vec<f64> = parts.iter().map(|c| (c.max - max).exp()).collect();
        let sum: f64 = parts.iter().zip(&scale).map(|(c, &f)| c.sum * f).sum();
        let inv = 1.0 / sum;
        Ok(ReweightScales { factors: scale.iter().map(|f| f * inv).collect(), lse: max + sum.ln() })
    }

    /// Effective sample size `1 / Σ w_i²`, in [1, N] (0 for an empty set). Σ runs over chunks
    /// of the set, then over the chunks' sums in order: the bits of [`Reweight::ess`].
    pub fn ess(&self) -> f64 {
        ess_of(self.w.chunks(REWEIGHT_CHUNK).map(|c| c.iter().map(|w| w * w).sum::<f64>()).sum())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_sum_exp_survives_huge_log_likelihoods() {
        let mut s = ParticleSet::from_poses(&[0.0; 3], &[0.0; 3], &[0.0; 3]);
        // Plain exp() of these underflows to 0 for all three.
        let r = s.reweight(&[-2000.0, -2001.0, -2000.0 - 1e9]);
        assert!(!r.uniform_fallback);
        let w = s.weights();
        let e = (-1.0f64).exp();
        assert!((w[0] - 1.0 / (1.0 + e)).abs() < 1e-12, "{w:?}");
        assert!((w[1] - e / (1.0 + e)).abs() < 1e-12);
        assert_eq!(w[2], 0.0);
        assert!((r.log_mean_likelihood - (-2000.0 + (1.0 + e).ln() - 3f64.ln())).abs() < 1e-9);
        assert!((s.ess() - 1.0 / (w[0] * w[0] + w[1] * w[1])).abs() < 1e-12);
        assert_eq!(r.ess.to_bits(), s.ess().to_bits());
    }

    #[test]
    fn a_chunk_of_zero_likelihoods_gets_no_weight() {
        let n = 3 * REWEIGHT_CHUNK;
        let ll: Vec<f64> = (0..n)
            .map(|i| match i / REWEIGHT_CHUNK {
                1 => f64::NEG_INFINITY,
                0 => -((i % 17) as f64),
                _ => -900.0 - (i % 5) as f64, // e^(-900) of the others: far below the first
            })
            .collect();
        let mut s = ParticleSet::from_poses(&vec![0.0; n], &vec![0.0; n], &vec![0.0; n]);
        let r = s.reweight(&ll);
        assert!(!r.uniform_fallback);
        let w = s.weights();
        assert!(w[REWEIGHT_CHUNK..].iter().all(|&v| v == 0.0));
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        let lw = s.log_weights();
        for i in 0..REWEIGHT_CHUNK {
            assert!((lw[i] - w[i].ln()).abs() < 1e-12, "{i}");
        }
        // The log weights of the far chunk are finite, their weights 0 (underflow).
        assert!(lw[2 * REWEIGHT_CHUNK..].iter().all(|v| v.is_finite() && *v < -800.0));
        assert!(lw[REWEIGHT_CHUNK..2 * REWEIGHT_CHUNK].iter().all(|v| *v == f64::NEG_INFINITY));
    }

    #[test]
    fn chunked_sums_are_the_same_at_any_thread_count() {
        // 3 chunks and a bit: the weights and the ESS do not depend on how the chunks ran.
        let n = 3 * REWEIGHT_CHUNK + 7;
        let ll: Vec<f64> = (0..n).map(|i| -((i * 7919 % 1000) as f64) / 37.0).collect();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let mut s = ParticleSet::from_poses(&vec![0.0; n], &vec![0.0; n], &vec![0.0; n]);
                let r = s.reweight(&ll);
                (s, r)
            })
        };
        let (s1, r1) = par::serial(|| {
            let mut s = ParticleSet::from_poses(&vec![0.0; n], &vec![0.0; n], &vec![0.0; n]);
            let r = s.reweight(&ll);
            (s, r)
        });
        for t in [1, 2, 3] {
            let (s, r) = run(t);
            assert_eq!(s, s1);
            assert_eq!(r.ess.to_bits(), r1.ess.to_bits());
            assert_eq!(r.log_mean_likelihood.to_bits(), r1.log_mean_likelihood.to_bits());
        }
        assert_eq!(r1.ess.to_bits(), s1.ess().to_bits());
        assert!((s1.weights().iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn all_zero_likelihoods_fall_back_to_uniform() {
        let mut s = ParticleSet::from_poses(&[0.0; 4], &[0.0; 4], &[0.0; 4]);
        let r = s.reweight(&[f64::NEG_INFINITY, f64::NAN, f64::NEG_INFINITY, f64::NAN]);
        assert!(r.uniform_fallback);
        assert!(s.weights().iter().all(|&w| w == 0.25));
        assert!((s.ess() - 4.0).abs() < 1e-12);
    }

    #[test]
    fn appended_particles_share_their_mass() {
        let mut s = ParticleSet::from_poses(&[0.0; 2], &[0.0; 2], &[0.0; 2]);
        s.reweight(&[0.0, 3f64.ln()]);
        let first = s.append_with_mass(4, 0.5);
        assert_eq!((first, s.len()), (2, 6));
        let w = s.weights();
        assert!((w[0] - 0.125).abs() < 1e-12 && (w[1] - 0.375).abs() < 1e-12, "{w:?}");
        assert!(w[2..].iter().all(|&v| (v - 0.125).abs() < 1e-12));
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(s.log_weights().iter().zip(w).all(|(l, v)| (l - v.ln()).abs() < 1e-12));
    }

    #[test]
    fn weights_accumulate_without_resampling() {
        let mut s = ParticleSet::from_poses(&[0.0; 2], &[0.0; 2], &[0.0; 2]);
        s.reweight(&[0.0, 2f64.ln()]);
        s.reweight(&[0.0, 2f64.ln()]);
        assert!((s.weights()[1] - 0.8).abs() < 1e-12);
        assert!((s.log_weights()[0] - 0.2f64.ln()).abs() < 1e-12);
    }
}
