//! The pose estimate: amcl-style clusters of histogram bins, the best cluster's mean and
//! covariance (circular statistics for yaw), and the plain weighted mean.

use rayon::prelude::*;

use super::bins::{find, number_sets, union, YawMasks};
use super::dense::{DenseBox, Runs, DENSE_MAX_XY_BINS};
use super::kld::{bin_key, pack_bin, unpack_bin, BinTable, YAW_BINS};
use super::modes::{group_clusters, Hypotheses, MAX_HYPOTHESES, NO_MODE};
pub use super::modes::{PoseStats, ALTERNATIVE_MIN_DISTANCE};
use super::particles::{ParticleSet, Reweight, ReweightScales, REWEIGHT_CHUNK};
use crate::geometry::{angle_diff, Pose2};
use crate::par;

/// A converged filter's best cluster carries at least this share of the weight [-]. amcl has no
/// such test (it only checks the spread); 0.9 says that the filter's own posterior puts at most
/// one chance in ten elsewhere. After Wean Hall's global localization the last alternatives
/// keep 2–10 % for a while; a stricter share would hold the flag back for tens of seconds after
/// the estimate is right.
pub const CONVERGED_MIN_CLUSTER_WEIGHT: f64 = 0.9;
/// ... and its position standard deviation (square root of the larger eigenvalue of its x-y
/// covariance) is at most this [m]. Twice this is the 1 m that the `converged` flag vouches for
/// (amcl calls a filter converged when every particle lies within ±0.5 m of the mean). A
/// localized filter's cloud in a Wean Hall corridor has 0.25–0.45 m along the corridor.
pub const CONVERGED_MAX_STDDEV: f64 = 0.5;
/// ... and the scan fits the map at the estimate [-]: at least this share of its valid end
/// points lies within [`super::FIT_TOLERANCE`] of the map's surfaces, on this scan and on
/// average over the recent updates (a kidnapped filter's cloud can find a pose that fits one
/// scan). At the right pose the fit is above 0.6 on 99 % of the Wean Hall scans and 99.9 % of
/// the simulator's, whose rooms hold unmapped obstacles.
pub const CONVERGED_MIN_FIT: f64 = 0.6;
/// ... and no distinct hypothesis ([`ClusterEstimate::alternative`], the second of
/// [`ClusterEstimate::hypotheses`]) holds this share of the weight [-] or more. Resampling keeps
/// a hypothesis alive until the scans have judged it (`filter::modes`): while two places explain
/// the scans, the filter says so instead of picking one. 1 % says the filter's own posterior
/// puts at most one chance in a hundred on a place more than 1 m away.
pub const CONVERGED_MAX_RIVAL_WEIGHT: f64 = 0.01;

/// A distinct hypothesis of the particle set: a cluster other than the best one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Alternative {
    /// Weighted mean of its particles (circular mean for yaw).
    pub mean: Pose2,
    /// Its share of the weight, in [0, 1].
    pub weight: f64,
}

/// The estimate of one filter state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClusterEstimate {
    /// Statistics of the highest-weight cluster (amcl's published pose and covariance).
    pub best: PoseStats,
    /// The whole particle set: its plain weighted mean (circular for yaw), weight and count.
    /// Its covariance is computed only when the set is one cluster (then `all == best`); with
    /// several clusters it is left zero (no caller needs it, and it costs a pass).
    pub all: PoseStats,
    /// Number of clusters.
    pub n_clusters: usize,
    /// The heaviest distinct hypothesis after the first (`hypotheses`' second), if any.
    pub alternative: Option<Alternative>,
    /// The distinct hypotheses (`filter::modes`): the clusters within
    /// [`ALTERNATIVE_MIN_DISTANCE`] of a heavier one joined, heaviest first, each with its
    /// statistics.
    pub hypotheses: Hypotheses,
    /// Whether the filter has converged: see [`CONVERGED_MIN_CLUSTER_WEIGHT`],
    /// [`CONVERGED_MAX_STDDEV`] and [`CONVERGED_MAX_RIVAL_WEIGHT`].
    pub converged: bool,
}

/// Cluster estimator with reusable scratch memory.
#[derive(Debug, Clone, Default)]
pub struct Estimator {
    bins: BinTable,
    particle_bin: Vec<u32>,
    parent: Vec<u32>,
    cluster_of_root: Vec<u32>,
    cluster_of_bin: Vec<u32>,
    key: Vec<u64>,
    sin: Vec<f64>,
    cos: Vec<f64>,
    /// The dense clustering: the runs of occupied cells and their components, and each
    /// particle's.
    runs: Runs,
    labels: Vec<u32>,
    /// The general clustering: which bins exist, per x-y bin.
    masks: YawMasks,
    /// Each particle's hypothesis in the last estimate ([`NO_MODE`] outside every one); empty
    /// when the set was one cluster.
    modes: Vec<u8>,
}

/// Particles per parallel task of the per-particle pass (any size gives the same result).
const PAR_CHUNK: usize = 256;

/// The first pass's sums over a chunk of the set (or the whole set, joined in chunk order):
/// Σw, Σw·x, Σw·y, Σw·cos(yaw), Σw·sin(yaw), and the box of the bins' x-y coordinates.
#[derive(Debug, Clone, Copy)]
struct FirstSums {
    m: [f64; 5],
    lo: (i64, i64),
    hi: (i64, i64),
}

impl FirstSums {
    const EMPTY: FirstSums =
        FirstSums { m: [0.0; 5], lo: (i64::MAX, i64::MAX), hi: (i64::MIN, i64::MIN) };

    fn join(parts: &[FirstSums]) -> FirstSums {
        let mut t = FirstSums::EMPTY;
        for p in parts {
            add_sums(&mut t.m, &p.m);
            t.lo = (t.lo.0.min(p.lo.0), t.lo.1.min(p.lo.1));
            t.hi = (t.hi.0.max(p.hi.0), t.hi.1.max(p.hi.1));
        }
        t
    }
}

/// The first pass over the chunk of particles from `first` (`w`: its weights; `k`, `s`, `co`:
/// its bins and the sines and cosines of its yaws, written here): a pure function of the
/// poses per particle, so the same at any thread count; the chunk's sums of the mean and the
/// box of its bins.
fn first_sums(
    first: usize,
    (x, y, yaw): (&[f64], &[f64], &[f64]),
    w: &[f64],
    k: &mut [u64],
    s: &mut [f64],
    co: &mut [f64],
) -> FirstSums {
    let end = first + k.len();
    crate::math::sin_cos_slice(&yaw[first..end], s, co);
    let mut f = FirstSums::EMPTY;
    for (j, k) in k.iter_mut().enumerate() {
        let i = first + j;
        *k = bin_key(x[i], y[i], yaw[i]);
        let (ix, iy, _) = unpack_bin(*k);
        f.lo = (f.lo.0.min(ix), f.lo.1.min(iy));
        f.hi = (f.hi.0.max(ix), f.hi.1.max(iy));
        let wi = w[j];
        f.m[0] += wi;
        f.m[1] += wi * x[i];
        f.m[2] += wi * y[i];
        f.m[3] += wi * co[j];
        f.m[4] += wi * s[j];
    }
    f
}

/// Boxes of at most this many words of bits (those of [`DENSE_MAX_XY_BINS`] x-y bins, the
/// dense boxes whatever the number of particles) are marked by each chunk of the second pass in
/// its own bit field, joined after.
const CHUNK_MARK_MAX_WORDS: usize = (DENSE_MAX_XY_BINS * YAW_BINS) as usize / 64;

/// Adds a particle's weighted centred second moments `w·d·dᵀ` (the upper triangle, row by row)
/// to `m`; `d` = (x, y, yaw) minus the mean.
#[inline]
fn add_moments(m: &mut [f64; 6], w: f64, d: [f64; 3]) {
    m[0] += w * d[0] * d[0];
    m[1] += w * d[0] * d[1];
    m[2] += w * d[0] * d[2];
    m[3] += w * d[1] * d[1];
    m[4] += w * d[1] * d[2];
    m[5] += w * d[2] * d[2];
}

/// The sum of [`add_moments`] over the particles of `range` that `member` takes, about the mean
/// `(x, y, yaw)`, in order.
fn centred_moments(
    set: &ParticleSet,
    range: std::ops::Range<usize>,
    (mx, my, myaw): (f64, f64, f64),
    member: impl Fn(usize) -> bool,
) -> [f64; 6] {
    let (x, y, yaw, w) = (set.x(), set.y(), set.yaw(), set.weights());
    let mut m = [0.0; 6];
    for i in range.filter(|&i| member(i)) {
        add_moments(&mut m, w[i], [x[i] - mx, y[i] - my, angle_diff(yaw[i], myaw)]);
    }
    m
}

/// Adds a chunk's sums to the running total `t`, term by term.
#[inline]
fn add_sums<const K: usize>(t: &mut [f64; K], v: &[f64; K]) {
    for (t, v) in t.iter_mut().zip(v) {
        *t += v;
    }
}

/// Statistics from the weighted mean, its yaws' mean resultant length `r`, the summed moments
/// `m` ([`add_moments`]) and the total weight (> 0).
fn pose_stats(mean: Pose2, r: f64, m: [f64; 6], total: f64, count: usize) -> PoseStats {
    let m = m.map(|v| v * (1.0 / total));
    let c22 = if r > 0.0 { -2.0 * r.min(1.0).ln() } else { f64::INFINITY };
    PoseStats {
        mean,
        covariance: [[m[0], m[1], m[2]], [m[1], m[3], m[4]], [m[2], m[4], c22]],
        weight: total,
        count,
    }
}

/// The estimate of a set that is one cluster, from its statistics.
fn one_cluster(whole: PoseStats) -> ClusterEstimate {
    ClusterEstimate {
        best: whole,
        all: whole,
        n_clusters: 1,
        alternative: None,
        hypotheses: Hypotheses::one(whole),
        converged: is_converged(&whole),
    }
}

impl Estimator {
    /// An estimator with empty scratch memory.
    pub fn new() -> Self {
        Self::default()
    }

    /// Clusters the particles as amcl does (`pf_cluster_stats`): particles are binned into
    /// 0.5 m × 0.5 m × 10° cells, occupied cells that touch (the 26 neighbours, yaw wrapping
    /// around; amcl does not wrap) form a cluster, and the cluster with the largest total weight
    /// gives the estimate. O(N + 26·bins). Returns `None` for an empty set.
    ///
    /// The sums over the whole set (its weighted mean and, when it is one cluster, its
    /// covariance) run over fixed chunks of the set, then over the chunks' sums in order: the
    /// same bits at any thread count.
    pub fn estimate(&mut self, set: &ParticleSet) -> Option<ClusterEstimate> {
        self.estimate_with(set, true)
    }

    /// [`estimate`](Self::estimate) of a set whose reweight is not finished: each chunk's
    /// second reweight pass ([`ReweightScales::scale_chunk`]) runs in this first pass, just
    /// before its sums read the weights (one loop fewer). The same bits as
    /// [`ParticleSet::finish_reweight`], then [`estimate`](Self::estimate); returns the
    /// reweight's result too.
    pub(crate) fn estimate_reweighting(
        &mut self,
        set: &mut ParticleSet,
        scales: &ReweightScales,
    ) -> (Reweight, Option<ClusterEstimate>) {
        const { assert!(PAR_CHUNK == REWEIGHT_CHUNK) };
        let n = set.len();
        self.resize(n);
        let (x, y, yaw, log_w, w) = set.parts_mut();
        let (x, y, yaw) = (&*x, &*y, &*yaw);
        let chunks = (self.key.par_chunks_mut(PAR_CHUNK).zip(self.sin.par_chunks_mut(PAR_CHUNK)))
            .zip(self.cos.par_chunks_mut(PAR_CHUNK))
            .zip(log_w.par_chunks_mut(PAR_CHUNK).zip(w.par_chunks_mut(PAR_CHUNK)));
        let parts: Vec<(FirstSums, f64)> =
            par::collect(chunks.enumerate().map(|(c, (((k, s), co), (lw, w)))| {
                let sq = scales.scale_chunk(c, lw, w);
                (first_sums(c * PAR_CHUNK, (x, y, yaw), w, k, s, co), sq)
            }));
        let squares: Vec<f64> = parts.iter().map(|p| p.1).collect();
        let sums: Vec<FirstSums> = parts.iter().map(|p| p.0).collect();
        let rw = scales.reweight(&squares);
        if n == 0 {
            return (rw, None);
        }
        (rw, self.finish_estimate(set, &FirstSums::join(&sums), true))
    }

    /// [`estimate`](Self::estimate); `dense: false` skips the dense test for one cluster (the
    /// tests compare both ways).
    fn estimate_with(&mut self, set: &ParticleSet, dense: bool) -> Option<ClusterEstimate> {
        let n = set.len();
        if n == 0 {
            return None;
        }
        let (x, y, yaw, w) = (set.x(), set.y(), set.yaw(), set.weights());
        self.resize(n);
        let chunks = self
            .key
            .par_chunks_mut(PAR_CHUNK)
            .zip(self.sin.par_chunks_mut(PAR_CHUNK))
            .zip(self.cos.par_chunks_mut(PAR_CHUNK));
        let parts: Vec<FirstSums> = par::collect(chunks.enumerate().map(|(c, ((k, s), co))| {
            let first = c * PAR_CHUNK;
            first_sums(first, (x, y, yaw), &w[first..first + k.len()], k, s, co)
        }));
        self.finish_estimate(set, &FirstSums::join(&parts), dense)
    }

    /// The per-particle scratch for `n` particles.
    fn resize(&mut self, n: usize) {
        self.key.resize(n, 0);
        self.sin.resize(n, 0.0);
        self.cos.resize(n, 0.0);
    }

    /// The estimate after the first pass (its sums `first`, and the bins and yaws' sines and
    /// cosines in the scratch) of a set of at least one particle.
    fn finish_estimate(
        &mut self,
        set: &ParticleSet,
        first: &FirstSums,
        dense: bool,
    ) -> Option<ClusterEstimate> {
        if dense {
            if let Some(b) = DenseBox::new(first.lo, first.hi, set.len()) {
                let (occupied, whole) = self.second_pass(set, first, Some(&b));
                let count = b.components(&occupied, &mut self.runs);
                let e = if count == 1 {
                    self.modes.clear();
                    one_cluster(whole)
                } else {
                    // Each particle's component once: `finish` reads it three times.
                    let (key, runs, labels) = (&self.key, &self.runs, &mut self.labels);
                    labels.clear();
                    par::extend(labels, key.par_iter().map(|&k| b.label(runs, k)));
                    let (trig, labels) = ((&self.sin[..], &self.cos[..]), &self.labels);
                    finish(set, first, trig, count, |i| labels[i], &mut self.modes)
                };
                return Some(e);
            }
        }
        self.clusters(set, first)
    }

    /// The second pass over the set, about the mean of the first: per chunk the weighted
    /// centred moments of the whole set, and (with `dense`) the cells of `dense` it occupies.
    /// Returns the occupied cells (empty without `dense`) and the whole set's statistics.
    fn second_pass(
        &self,
        set: &ParticleSet,
        first: &FirstSums,
        dense: Option<&DenseBox>,
    ) -> (Vec<u64>, PoseStats) {
        let n = set.len();
        let total = first.m[0];
        // A tracking set's small box is marked by the chunks, each in its own bit field, joined
        // after; a large box in one pass (a bit field a chunk would cost the box's size a chunk).
        let by_chunk = dense.filter(|b| b.words() <= CHUNK_MARK_MAX_WORDS);
        let whole_box = |b: &DenseBox, keys: &[u64]| {
            let mut occ = vec![0u64; b.words()];
            b.mark_keys(&mut occ, keys);
            occ
        };
        // NaN-safe: a NaN or zero total counts the particles equally (as `stats`).
        if total.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            let (sin, cos) = (&self.sin, &self.cos);
            let whole = stats_with(set, 0..n, |i| (sin[i], cos[i]));
            return (dense.map_or_else(Vec::new, |b| whole_box(b, &self.key)), whole);
        }
        let inv = 1.0 / total;
        let (mx, my, mc, ms) =
            (first.m[1] * inv, first.m[2] * inv, first.m[3] * inv, first.m[4] * inv);
        let mean_yaw = ms.atan2(mc);
        let r = mc.hypot(ms);
        let chunks = self.key.par_chunks(PAR_CHUNK);
        let parts: Vec<(Vec<u64>, [f64; 6])> = par::collect(chunks.enumerate().map(|(c, k)| {
            let first = c * PAR_CHUNK;
            let occ = by_chunk.map_or_else(Vec::new, |b| whole_box(b, k));
            let m = centred_moments(set, first..first + k.len(), (mx, my, mean_yaw), |_| true);
            (occ, m)
        }));
        let mut occupied = match (dense, by_chunk) {
            (Some(b), None) => whole_box(b, &self.key),
            (Some(b), Some(_)) => vec![0u64; b.words()],
            (None, _) => Vec::new(),
        };
        let mut m = [0.0; 6];
        for (occ, pm) in &parts {
            for (o, v) in occupied.iter_mut().zip(occ) {
                *o |= v;
            }
            add_sums(&mut m, pm);
        }
        let whole = pose_stats(Pose2::new(mx, my, mean_yaw), r, m, total, n);
        (occupied, whole)
    }

    /// The general clustering: the bins in a hash table, joined by union-find.
    fn clusters(&mut self, set: &ParticleSet, first: &FirstSums) -> Option<ClusterEstimate> {
        let n = set.len();
        self.bins.reset(n);
        self.particle_bin.clear();
        // Resampled particles come in runs of copies: look a run's bin up once.
        let mut last: Option<(u64, u32)> = None;
        for &k in &self.key {
            let id = match last {
                Some((lk, id)) if lk == k => id,
                _ => self.bins.insert(k).0,
            };
            last = Some((k, id));
            self.particle_bin.push(id);
        }
        let nb = self.bins.len();
        self.parent.clear();
        self.parent.extend(0..nb as u32);
        self.masks.build(first.lo, first.hi, &self.bins.order);
        for b in 0..nb {
            let key = self.bins.order[b];
            let (ix, iy, it) = unpack_bin(key);
            for dx in -1..=1i64 {
                for dy in -1..=1i64 {
                    for dt in -1..=1i64 {
                        // Joining is symmetric: each pair of neighbouring bins is joined from
                        // the bin that sees the other at a positive offset (the partition and
                        // each cluster's root, its smallest bin, do not depend on the order).
                        if (dx, dy, dt) <= (0, 0, 0) {
                            continue;
                        }
                        let (jx, jy, jt) = (ix + dx, iy + dy, (it + dt).rem_euclid(YAW_BINS));
                        if !self.masks.may_hold(jx, jy, jt) {
                            continue;
                        }
                        if let Some(o) = self.bins.get(pack_bin(jx, jy, jt)) {
                            union(&mut self.parent, b as u32, o);
                        }
                    }
                }
            }
        }
        // Dense cluster ids, numbered by their smallest bin.
        let n_clusters = number_sets(&mut self.parent, &mut self.cluster_of_root);
        if n_clusters == 1 {
            // The best cluster is the whole set (a long chain of bins the dense test did not
            // take): the same statistics as there.
            self.modes.clear();
            return Some(one_cluster(self.second_pass(set, first, None).1));
        }
        // The cluster of every bin, once (not a root search per particle).
        self.cluster_of_bin.clear();
        for b in 0..nb {
            let r = find(&mut self.parent, b as u32) as usize;
            self.cluster_of_bin.push(self.cluster_of_root[r]);
        }
        let (cluster_of_bin, particle_bin) = (&self.cluster_of_bin, &self.particle_bin);
        let trig = (&self.sin[..], &self.cos[..]);
        let cluster_of = |i| cluster_of_bin[particle_bin[i] as usize];
        Some(finish(set, first, trig, n_clusters, cluster_of, &mut self.modes))
    }

    /// Each particle's hypothesis in the last estimate (`filter::modes`), `None` when the set
    /// was one cluster (one hypothesis) or has changed since.
    pub(crate) fn modes(&self, n: usize) -> Option<&[u8]> {
        (self.modes.len() == n && n > 0).then_some(&self.modes[..])
    }
}

/// The estimate of a set of `n_clusters ≥ 2` clusters, `cluster_of(i)` particle `i`'s (`sin`,
/// `cos`: of each particle's yaw): per
/// cluster its weight, count and weighted sums, by chunks of the set (in parallel, then in
/// order); the clusters numbered by their first particle (the hash table's order, whichever
/// way the clusters were found); the heaviest one's statistics (a second chunked pass over its
/// particles); the whole set's mean; the hypotheses (a third pass: their moments, and each
/// particle's hypothesis into `modes`).
fn finish(
    set: &ParticleSet,
    first: &FirstSums,
    (sin, cos): (&[f64], &[f64]),
    n_clusters: u32,
    cluster_of: impl Fn(usize) -> u32 + Sync,
    modes: &mut Vec<u8>,
) -> ClusterEstimate {
    let n = set.len();
    let nc = n_clusters as usize;
    let (x, y, w) = (set.x(), set.y(), set.weights());
    // Per chunk: per cluster Σw, count, Σw·x, Σw·y, Σw·cos, Σw·sin, and its first particle.
    let starts: Vec<usize> = (0..n).step_by(PAR_CHUNK).collect();
    // Only the clusters a chunk holds (a dense row per chunk and cluster took 35 s for 390 000
    // clusters on a map of 5 m cells); in index order within the chunk, then chunk by chunk.
    let parts: Vec<Vec<(u32, [f64; 6], usize)>> = par::collect(starts.par_iter().map(|&s0| {
        let mut members: Vec<(u32, usize)> =
            (s0..(s0 + PAR_CHUNK).min(n)).map(|i| (cluster_of(i), i)).collect();
        members.sort_unstable();
        let mut sums: Vec<(u32, [f64; 6], usize)> = Vec::new();
        for &(c, i) in &members {
            if sums.last().is_none_or(|l| l.0 != c) {
                sums.push((c, [0.0; 6], i));
            }
            let Some((_, a, _)) = sums.last_mut() else { continue };
            let (si, ci) = (sin[i], cos[i]);
            let wi = w[i];
            a[0] += wi;
            a[1] += 1.0;
            a[2] += wi * x[i];
            a[3] += wi * y[i];
            a[4] += wi * ci;
            a[5] += wi * si;
        }
        sums
    }));
    let mut acc = vec![[0.0; 6]; nc];
    let mut firsts = vec![usize::MAX; nc];
    for part in &parts {
        for (c, sums, first) in part {
            add_sums(&mut acc[*c as usize], sums);
            firsts[*c as usize] = firsts[*c as usize].min(*first);
        }
    }
    // Numbered by first particle.
    let mut order: Vec<usize> = (0..nc).collect();
    order.sort_by_key(|&c| firsts[c]);
    let acc: Vec<[f64; 6]> = order.iter().map(|&c| acc[c]).collect();
    let best_rank = (0..nc).max_by(|&a, &b| acc[a][0].total_cmp(&acc[b][0])).unwrap_or(0);
    let best_c = order[best_rank] as u32;
    let a = acc[best_rank];
    let total = a[0];
    let best = if total.partial_cmp(&0.0) == Some(std::cmp::Ordering::Greater) {
        let inv = 1.0 / total;
        let (mx, my, mc, ms) = (a[2] * inv, a[3] * inv, a[4] * inv, a[5] * inv);
        let mean_yaw = ms.atan2(mc);
        let r = mc.hypot(ms);
        let parts: Vec<[f64; 6]> = par::collect(starts.par_iter().map(|&s0| {
            let chunk = s0..(s0 + PAR_CHUNK).min(n);
            centred_moments(set, chunk, (mx, my, mean_yaw), |i| cluster_of(i) == best_c)
        }));
        let mut m = [0.0; 6];
        for pm in &parts {
            add_sums(&mut m, pm);
        }
        pose_stats(Pose2::new(mx, my, mean_yaw), r, m, total, a[1] as usize)
    } else {
        // No weight in the heaviest cluster: its particles count equally (as `stats`).
        stats(set, (0..n).filter(|&i| cluster_of(i) == best_c))
    };
    // The whole set is needed for its mean only (the published `mean`).
    let all = mean_of(first, n);
    let hypotheses = hypotheses(set, &acc, &order, &cluster_of, modes);
    let alternative = hypotheses.second().map(|h| Alternative { mean: h.mean, weight: h.weight });
    let converged =
        is_converged(&best) && alternative.is_none_or(|a| a.weight < CONVERGED_MAX_RIVAL_WEIGHT);
    ClusterEstimate { best, all, n_clusters: nc, alternative, hypotheses, converged }
}

/// The hypotheses of clusters whose sums `acc` are in rank order (`order[rank]`: the cluster's
/// number for `cluster_of`): grouped (`modes::group_clusters`), then one chunked pass for their
/// centred moments, writing each particle's hypothesis into `modes`.
fn hypotheses(
    set: &ParticleSet,
    acc: &[[f64; 6]],
    order: &[usize],
    cluster_of: &(impl Fn(usize) -> u32 + Sync),
    modes: &mut Vec<u8>,
) -> Hypotheses {
    let n = set.len();
    let (mode_of_rank, sums) = group_clusters(acc);
    let mut mode_of_cluster = vec![NO_MODE; order.len()];
    for (rank, &c) in order.iter().enumerate() {
        mode_of_cluster[c] = mode_of_rank[rank];
    }
    let means: Vec<(Pose2, f64)> = sums
        .iter()
        .map(|a| {
            let inv = 1.0 / a[0];
            let (c, s) = (a[4] * inv, a[5] * inv);
            (Pose2::new(a[2] * inv, a[3] * inv, s.atan2(c)), c.hypot(s))
        })
        .collect();
    modes.resize(n, NO_MODE);
    let (x, y, yaw, w) = (set.x(), set.y(), set.yaw(), set.weights());
    let parts: Vec<[[f64; 6]; MAX_HYPOTHESES]> =
        par::collect(modes.par_chunks_mut(PAR_CHUNK).enumerate().map(|(k, out)| {
            let mut m = [[0.0; 6]; MAX_HYPOTHESES];
            for (j, label) in out.iter_mut().enumerate() {
                let i = k * PAR_CHUNK + j;
                *label = mode_of_cluster[cluster_of(i) as usize];
                if let Some(&(mean, _)) = means.get(*label as usize) {
                    let d = [x[i] - mean.x, y[i] - mean.y, angle_diff(yaw[i], mean.yaw)];
                    add_moments(&mut m[*label as usize], w[i], d);
                }
            }
            m
        }));
    let mut h = Hypotheses::default();
    for (k, (a, &(mean, r))) in sums.iter().zip(&means).enumerate() {
        let mut m = [0.0; 6];
        for p in &parts {
            add_sums(&mut m, &p[k]);
        }
        h.push(pose_stats(mean, r, m, a[0], a[1] as usize));
    }
    h
}

/// The cluster-level part of `converged`: [`CONVERGED_MIN_CLUSTER_WEIGHT`] and
/// [`CONVERGED_MAX_STDDEV`] (the filter adds the scan's fit).
fn is_converged(best: &PoseStats) -> bool {
    let sd = max_eigen_2x2(&best.covariance).sqrt();
    best.weight >= CONVERGED_MIN_CLUSTER_WEIGHT && sd <= CONVERGED_MAX_STDDEV
}

/// Largest eigenvalue of the x-y block of a covariance.
pub(crate) fn max_eigen_2x2(c: &[[f64; 3]; 3]) -> f64 {
    let (a, b, d) = (c[0][0], c[0][1], c[1][1]);
    let t = 0.5 * (a + d);
    let disc = (0.25 * (a - d) * (a - d) + b * b).sqrt();
    (t + disc).max(0.0)
}

/// The weighted mean of every particle (circular for yaw) from the first pass's sums;
/// `covariance` is left zero. (The set's weights sum to 1 after every reweight; a zero total
/// would give the origin rather than NaN.)
fn mean_of(first: &FirstSums, n: usize) -> PoseStats {
    let t = &first.m;
    let total = t[0];
    let inv = if total > 0.0 { 1.0 / total } else { 0.0 };
    PoseStats {
        mean: Pose2::new(t[1] * inv, t[2] * inv, t[4].atan2(t[3])),
        covariance: [[0.0; 3]; 3],
        weight: if total > 0.0 { total } else { 0.0 },
        count: n,
    }
}

/// Weighted statistics of the particles `idx` (two passes: mean, then centred moments). With a
/// zero total weight the particles count equally.
pub fn stats<I: Iterator<Item = usize> + Clone>(set: &ParticleSet, idx: I) -> PoseStats {
    let yaw = set.yaw();
    stats_with(set, idx, |i| crate::math::sin_cos(yaw[i]))
}

/// [`stats`] with `sin_cos(i)` the sine and cosine of particle `i`'s yaw.
#[allow(clippy::needless_range_loop)] // 3×3 moment matrix: indices read as the maths does.
fn stats_with<I, F>(set: &ParticleSet, idx: I, sin_cos: F) -> PoseStats
where
    I: Iterator<Item = usize> + Clone,
    F: Fn(usize) -> (f64, f64),
{
    let (x, y, yaw, w) = (set.x(), set.y(), set.yaw(), set.weights());
    let total: f64 = idx.clone().map(|i| w[i]).sum();
    let count = idx.clone().count();
    // NaN-safe: a NaN or zero total counts the particles equally.
    let uniform = total.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater);
    let wt = |i: usize| if uniform { 1.0 / count.max(1) as f64 } else { w[i] / total };
    let (mut mx, mut my, mut mc, mut ms) = (0.0, 0.0, 0.0, 0.0);
    for i in idx.clone() {
        let v = wt(i);
        let (s, c) = sin_cos(i);
        mx += v * x[i];
        my += v * y[i];
        mc += v * c;
        ms += v * s;
    }
    let mean_yaw = ms.atan2(mc);
    let r = mc.hypot(ms);
    let mut c = [[0.0; 3]; 3];
    for i in idx {
        let v = wt(i);
        let d = [x[i] - mx, y[i] - my, angle_diff(yaw[i], mean_yaw)];
        for a in 0..3 {
            for b in a..3 {
                c[a][b] += v * d[a] * d[b];
            }
        }
    }
    c[2][2] = if r > 0.0 { -2.0 * r.min(1.0).ln() } else { f64::INFINITY };
    for a in 0..3 {
        for b in 0..a {
            c[a][b] = c[b][a];
        }
    }
    PoseStats {
        mean: Pose2::new(mx, my, mean_yaw),
        covariance: c,
        weight: if uniform { 0.0 } else { total },
        count,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn two_clusters_heavier_wins() {
        // 3 particles near (0, 0), 2 near (10, 10) with more weight in total.
        let xs = [0.1, 0.2, 0.3, 10.1, 10.2];
        let ys = [0.1, 0.2, 0.1, 10.1, 10.1];
        let yaws = [0.0, 0.05, -0.05, PI - 0.01, -PI + 0.01];
        let mut s = ParticleSet::from_poses(&xs, &ys, &yaws);
        s.reweight(&[0.0, 0.0, 0.0, 1.0, 1.0]);
        let e = Estimator::new().estimate(&s).unwrap();
        assert_eq!(e.n_clusters, 2);
        assert_eq!(e.best.count, 2);
        assert!((e.best.mean.x - 10.15).abs() < 1e-12);
        // Circular mean across ±π is π, not 0.
        assert!((e.best.mean.yaw.abs() - PI).abs() < 1e-9, "{}", e.best.mean.yaw);
        // Two yaws at ±0.01 around π: R̄ = cos(0.01), variance −2 ln cos(0.01) ≈ 1e-4.
        assert!((e.best.covariance[2][2] - (-2.0 * 0.01f64.cos().ln())).abs() < 1e-12);
        assert!((e.best.covariance[0][0] - 0.0025).abs() < 1e-12);
        let e1 = 1.0f64.exp();
        assert!((e.best.weight - 2.0 * e1 / (3.0 + 2.0 * e1)).abs() < 1e-12);
        assert!(!e.converged);
        assert_eq!(e.all.count, 5);
        // The lighter cluster is the distinct alternative, with its weighted mean.
        let alt = e.alternative.unwrap();
        assert!((alt.weight - 3.0 / (3.0 + 2.0 * e1)).abs() < 1e-12);
        assert!((alt.mean.x - 0.2).abs() < 1e-12 && (alt.mean.y - 0.4 / 3.0).abs() < 1e-12);
        // The whole set's mean, from the clusters' sums.
        let wx = (0.1 + 0.2 + 0.3 + e1 * (10.1 + 10.2)) / (3.0 + 2.0 * e1);
        assert!((e.all.mean.x - wx).abs() < 1e-12, "{}", e.all.mean.x);
    }

    #[test]
    fn one_cluster_is_the_whole_set_in_order() {
        let n = 700;
        let f = |i: usize, k: f64| ((i as f64 * k).sin() * 0.2, (i as f64 * k * 1.7).cos());
        let xs: Vec<f64> = (0..n).map(|i| 3.0 + f(i, 0.37).0).collect();
        let ys: Vec<f64> = (0..n).map(|i| -1.0 + f(i, 0.11).0).collect();
        let yaws: Vec<f64> = (0..n).map(|i| 3.1 + 0.05 * f(i, 0.23).1).collect();
        let mut s = ParticleSet::from_poses(&xs, &ys, &yaws);
        let ll: Vec<f64> = (0..n).map(|i| -3.0 * f(i, 0.05).1.abs()).collect();
        s.reweight(&ll);
        let e = Estimator::new().estimate(&s).unwrap();
        assert_eq!(e.n_clusters, 1);
        // The serial sums of `stats`, up to rounding (the estimate sums by chunks).
        let st = stats(&s, 0..n);
        let m = |p: &Pose2| [p.x, p.y, p.yaw];
        for (a, b) in m(&e.best.mean).iter().zip(m(&st.mean)) {
            assert!((a - b).abs() < 1e-12, "{:?} {:?}", e.best, st);
        }
        for (ra, rb) in e.best.covariance.iter().zip(&st.covariance) {
            for (a, b) in ra.iter().zip(rb) {
                assert!((a - b).abs() < 1e-12, "{:?} {:?}", e.best, st);
            }
        }
        assert!((e.best.weight - st.weight).abs() < 1e-12);
        assert_eq!(e.best.count, n);
        assert_eq!(e.all, e.best);
        assert!(e.alternative.is_none());
    }

    /// Sets of several shapes: tracking clouds, two clouds in a small box, chains of bins,
    /// yaws across ±π, and a spread set (seeded, so the test is the same on every run).
    fn assorted_sets() -> Vec<ParticleSet> {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(11);
        let mut sets = Vec::new();
        for case in 0..60 {
            let n = 50 + case * 37;
            let (mut xs, mut ys, mut ts) = (Vec::new(), Vec::new(), Vec::new());
            let spread = [0.05, 0.2, 0.5, 1.5, 3.0, 3.0][case % 6];
            let modes = 1 + case % 3;
            for i in 0..n {
                let m = (i % modes) as f64;
                let g = |r: &mut rand_xoshiro::Xoshiro256PlusPlus| {
                    (0..4).map(|_| r.random::<f64>() - 0.5).sum::<f64>()
                };
                xs.push(3.0 + 1.3 * m + spread * g(&mut rng));
                ys.push(-2.0 + 0.4 * m + spread * g(&mut rng));
                ts.push(std::f64::consts::PI * (1.0 - 0.02 * m) + spread * g(&mut rng));
            }
            if case % 5 == 4 {
                // A chain along x, one bin wide: one cluster, whatever its length.
                for i in 0..n {
                    xs[i] = i as f64 * 0.45;
                    ys[i] = 0.1;
                    ts[i] = 0.0;
                }
            }
            let mut s = ParticleSet::from_poses(&xs, &ys, &ts);
            let ll: Vec<f64> = (0..n).map(|_| -5.0 * rng.random::<f64>()).collect();
            s.reweight(&ll);
            sets.push(s);
        }
        sets
    }

    #[test]
    fn dense_test_agrees_with_the_hash_table() {
        let (mut one, mut several) = (0, 0);
        for s in assorted_sets() {
            let dense = Estimator::new().estimate_with(&s, true).unwrap();
            let hash = Estimator::new().estimate_with(&s, false).unwrap();
            assert_eq!(dense, hash);
            if dense.n_clusters == 1 {
                one += 1;
            } else {
                several += 1;
            }
        }
        // Both kinds of set were seen, and boxes of more than 256 x-y bins (the dense box's
        // limit before it labelled runs) as well as fewer.
        assert!(one >= 10 && several >= 10, "{one} one-cluster sets, {several} others");
        let xy_bins = |s: &ParticleSet| {
            let span = |v: &[f64]| {
                let lo = v.iter().fold(f64::INFINITY, |a, &b| a.min(b));
                let hi = v.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b));
                ((hi / 0.5).floor() - (lo / 0.5).floor() + 1.0) as i64
            };
            span(s.x()) * span(s.y())
        };
        let wide = assorted_sets().iter().map(xy_bins).filter(|&b| b > 256 && b <= 1024).count();
        assert!(wide >= 5, "{wide} sets with 257-1024 x-y bins");
    }

    /// A global localization's set: many particles spread over a building, in a box of far
    /// more than 1024 x-y bins, some places dense and some bare; clustered densely (up to two
    /// x-y bins a particle), as by the hash table.
    #[test]
    fn a_spread_set_clustered_densely_agrees_with_the_hash_table() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(31);
        for (n, w, h) in [(20_000, 40.0, 30.0), (60_000, 70.0, 50.0), (9_000, 25.0, 40.0)] {
            let (mut xs, mut ys, mut ts) = (Vec::new(), Vec::new(), Vec::new());
            while xs.len() < n {
                let (x, y): (f64, f64) = (rng.random::<f64>() * w, rng.random::<f64>() * h);
                // Rooms of 6 m with walls of 1 m between them: many components.
                if x % 6.0 < 5.0 && y % 6.0 < 5.0 {
                    xs.push(x);
                    ys.push(y);
                    ts.push(rng.random::<f64>() * 6.3 - 3.15);
                }
            }
            let mut s = ParticleSet::from_poses(&xs, &ys, &ts);
            let ll: Vec<f64> = (0..n).map(|_| -30.0 * rng.random::<f64>()).collect();
            s.reweight(&ll);
            let bins = ((w / 0.5).ceil() * (h / 0.5).ceil()) as usize;
            assert!(bins > 1024 && bins <= 2 * n, "{bins} x-y bins");
            let dense = Estimator::new().estimate_with(&s, true).unwrap();
            assert!(dense.n_clusters > 10, "{} clusters", dense.n_clusters);
            assert_eq!(dense, Estimator::new().estimate_with(&s, false).unwrap());
        }
    }

    /// The reweight's second pass inside the estimate's first gives the bits of the reweight,
    /// then the estimate (weights, log weights, the reweight's result and the estimate).
    #[test]
    fn reweighting_in_the_first_pass_gives_the_bits_of_two_steps() {
        use crate::filter::particles::reweight_chunk;
        use rand::{Rng, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(12);
        for s in assorted_sets() {
            let ll: Vec<f64> = (0..s.len()).map(|_| -40.0 * rng.random::<f64>()).collect();
            let mut two = s.clone();
            let rw = two.reweight(&ll);
            let want = Estimator::new().estimate(&two);
            let mut one = s.clone();
            let (_, _, _, log_w, w) = one.parts_mut();
            let parts: Vec<_> =
                (log_w.chunks_mut(REWEIGHT_CHUNK).zip(w.chunks_mut(REWEIGHT_CHUNK)))
                    .zip(ll.chunks(REWEIGHT_CHUNK))
                    .map(|((lw, w), ll)| reweight_chunk(lw, w, ll))
                    .collect();
            let scales = one.reweight_scales(&parts).unwrap();
            let (got_rw, got) = Estimator::new().estimate_reweighting(&mut one, &scales);
            assert_eq!((got_rw, got), (rw, want));
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(one.weights()), bits(two.weights()));
            assert_eq!(bits(one.log_weights()), bits(two.log_weights()));
        }
    }

    #[test]
    fn estimates_are_the_same_at_any_thread_count() {
        for s in assorted_sets() {
            let want = crate::par::serial(|| Estimator::new().estimate(&s));
            for t in [1, 2, 3] {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap();
                assert_eq!(pool.install(|| Estimator::new().estimate(&s)), want);
            }
        }
    }

    #[test]
    fn yaw_bins_wrap_into_one_cluster() {
        let s = ParticleSet::from_poses(&[0.1, 0.1], &[0.1, 0.1], &[PI - 0.01, -PI + 0.01]);
        let e = Estimator::new().estimate(&s).unwrap();
        assert_eq!(e.n_clusters, 1);
        assert!(e.converged);
    }

    #[test]
    fn chain_of_touching_bins_is_one_cluster() {
        // Particles every 0.4 m along x: neighbouring bins touch, so one cluster.
        let xs: Vec<f64> = (0..30).map(|i| i as f64 * 0.4).collect();
        let s = ParticleSet::from_poses(&xs, &vec![0.0; 30], &vec![0.0; 30]);
        let e = Estimator::new().estimate(&s).unwrap();
        assert_eq!(e.n_clusters, 1);
        // A gap of more than one bin splits it.
        let mut xs2 = xs.clone();
        xs2.push(100.0);
        let s = ParticleSet::from_poses(&xs2, &vec![0.0; 31], &vec![0.0; 31]);
        assert_eq!(Estimator::new().estimate(&s).unwrap().n_clusters, 2);
    }
}
