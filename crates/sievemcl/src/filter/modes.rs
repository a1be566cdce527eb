//! Distinct hypotheses of the particle set, and resampling that keeps them alive.
//!
//! The clusters of the estimate (`estimate.rs`) are groups of touching 0.5 m × 0.5 m × 10°
//! bins; a tracking cloud can split into several that lie side by side. A *hypothesis* (a mode
//! of the belief) is the clusters within [`ALTERNATIVE_MIN_DISTANCE`] of a heavier cluster,
//! joined: heaviest first, each cluster joins the first hypothesis whose head (its heaviest
//! cluster) lies within that distance, or starts one. The estimate reports up to
//! [`MAX_HYPOTHESES`] of them, each with its pose, covariance and weight.
//!
//! Plain resampling keeps each hypothesis's *weight* in expectation, but its particle count
//! random-walks, and a hypothesis that the scans cannot yet tell from the best one (a twin
//! corridor) dies the first time its count reaches zero: the filter then reports one place,
//! converged, with no evidence against the other. [`ModeShares`] keeps a floor of particles for
//! every hypothesis that still holds at least [`MODE_KEEP_MIN_WEIGHT`] of the weight: it draws
//! from boosted weights and gives the drawn particles the inverse factor as their weight, so each
//! hypothesis keeps exactly its probability mass (importance resampling with a proposal) and only
//! the scans' evidence moves it. Below that weight a hypothesis is sampled as usual and dies out.

use crate::geometry::Pose2;

/// Weighted statistics of a set of particles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseStats {
    /// Mean pose: weighted mean of x and y [m], circular weighted mean of yaw [rad].
    pub mean: Pose2,
    /// Covariance of (x [m], y [m], yaw [rad]), row-major. The yaw variance is the circular
    /// variance `−2 ln R̄` (`R̄` the weighted mean resultant length; exact for a wrapped normal);
    /// the cross terms use the wrapped yaw residuals `angle_diff(yaw, mean.yaw)`.
    pub covariance: [[f64; 3]; 3],
    /// Sum of the normalised weights of these particles, in [0, 1].
    pub weight: f64,
    /// Number of particles.
    pub count: usize,
}

/// Clusters whose means lie farther apart than this [m] are distinct hypotheses (the estimate's
/// `alternative`, the `converged` target's "more than 1 m off").
pub const ALTERNATIVE_MIN_DISTANCE: f64 = 1.0;

/// Most hypotheses an estimate reports and resampling keeps alive [-].
pub const MAX_HYPOTHESES: usize = 4;

/// A hypothesis below this share of the weight [-] is left to die out: the scans have judged
/// it. One scan's likelihood ratio between a right and a wrong place is rarely below 1/1000 with
/// amcl's flat rule, so a hypothesis falls below this only after several scans against it.
pub const MODE_KEEP_MIN_WEIGHT: f64 = 1e-3;

/// Each hypothesis kept alive gets at least this share of the particles drawn [-]: 100 of
/// 5000 (`max_particles`), 40 at `min_particles` 2000, enough for the cloud of a 0.3 m × 10°
/// pose basin.
pub const MODE_FLOOR_SHARE: f64 = 0.02;

/// The label of a particle outside every reported hypothesis.
pub(crate) const NO_MODE: u8 = u8::MAX;

/// Up to [`MAX_HYPOTHESES`] distinct hypotheses, heaviest first.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hypotheses {
    len: usize,
    stats: [PoseStats; MAX_HYPOTHESES],
}

const EMPTY_STATS: PoseStats = PoseStats {
    mean: Pose2 { x: 0.0, y: 0.0, yaw: 0.0 },
    covariance: [[0.0; 3]; 3],
    weight: 0.0,
    count: 0,
};

impl Default for Hypotheses {
    fn default() -> Self {
        Hypotheses { len: 0, stats: [EMPTY_STATS; MAX_HYPOTHESES] }
    }
}

impl Hypotheses {
    /// One hypothesis: the whole set.
    pub fn one(s: PoseStats) -> Self {
        let mut h = Hypotheses::default();
        h.push(s);
        h
    }

    pub(crate) fn push(&mut self, s: PoseStats) {
        if self.len < MAX_HYPOTHESES {
            self.stats[self.len] = s;
            self.len += 1;
        }
    }

    /// The hypotheses, heaviest first.
    pub fn as_slice(&self) -> &[PoseStats] {
        &self.stats[..self.len]
    }

    /// Number of hypotheses.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there is none (an empty set).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Every mean composed with `delta` (the odometry since the update that found them).
    pub(crate) fn move_by(&mut self, delta: Pose2) {
        for s in &mut self.stats[..self.len] {
            s.mean = s.mean * delta;
        }
    }

    /// The heaviest hypothesis other than the first, if any.
    pub fn second(&self) -> Option<&PoseStats> {
        self.as_slice().get(1)
    }
}

/// The cluster-to-hypothesis grouping of the module's doc: `acc[c]` holds cluster `c`'s
/// `[Σw, count, Σw·x, Σw·y, Σw·cos, Σw·sin]`. Returns each cluster's hypothesis
/// ([`NO_MODE`] beyond [`MAX_HYPOTHESES`]) and each hypothesis's summed `acc`, heaviest
/// hypothesis first.
pub(crate) fn group_clusters(acc: &[[f64; 6]]) -> (Vec<u8>, Vec<[f64; 6]>) {
    let mean = |a: &[f64; 6]| (a[2] / a[0], a[3] / a[0]);
    let mut by_weight: Vec<usize> = (0..acc.len()).collect();
    // Heaviest first; ties by cluster number (a fixed order).
    by_weight.sort_by(|&a, &b| acc[b][0].total_cmp(&acc[a][0]).then(a.cmp(&b)));
    let mut mode_of = vec![NO_MODE; acc.len()];
    let mut heads: Vec<(f64, f64)> = Vec::with_capacity(MAX_HYPOTHESES);
    let mut sums: Vec<[f64; 6]> = Vec::with_capacity(MAX_HYPOTHESES);
    for &c in &by_weight {
        let a = &acc[c];
        if a[0].partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            continue;
        }
        let (x, y) = mean(a);
        // Squared distances: libm's hypot for every cluster and head was 1 % of a global update
        // on a campus (378 000 clusters).
        let near = heads.iter().position(|&(hx, hy)| {
            (x - hx) * (x - hx) + (y - hy) * (y - hy) <= ALTERNATIVE_MIN_DISTANCE.powi(2)
        });
        let m = match near {
            Some(m) => m,
            None if heads.len() < MAX_HYPOTHESES => {
                heads.push((x, y));
                sums.push([0.0; 6]);
                heads.len() - 1
            }
            None => continue,
        };
        mode_of[c] = m as u8;
        for (s, v) in sums[m].iter_mut().zip(a) {
            *s += v;
        }
    }
    // Joined clusters can reorder the hypotheses' weights: heaviest first again.
    let mut rank: Vec<usize> = (0..sums.len()).collect();
    rank.sort_by(|&a, &b| sums[b][0].total_cmp(&sums[a][0]).then(a.cmp(&b)));
    let mut new_of_old = vec![0u8; sums.len()];
    for (new, &old) in rank.iter().enumerate() {
        new_of_old[old] = new as u8;
    }
    for m in mode_of.iter_mut().filter(|m| **m != NO_MODE) {
        *m = new_of_old[*m as usize];
    }
    let sums = rank.iter().map(|&o| sums[o]).collect();
    (mode_of, sums)
}

/// How resampling keeps the hypotheses alive: per hypothesis (and for the particles outside
/// every one, the last entry) the factor its particles' weights are multiplied by to draw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeShares {
    boost: [f64; MAX_HYPOTHESES + 1],
}

impl ModeShares {
    /// The factors for hypotheses of weights `weights` (heaviest first, summing to at most 1):
    /// every hypothesis after the first with at least [`MODE_KEEP_MIN_WEIGHT`] and less than
    /// [`MODE_FLOOR_SHARE`] is drawn as if it held the floor; the other particles share the
    /// rest in proportion to their weights. `None` when no hypothesis needs it.
    pub fn new(weights: &[f64]) -> Option<Self> {
        let lifted = |w: f64| (MODE_KEEP_MIN_WEIGHT..MODE_FLOOR_SHARE).contains(&w);
        let (mut w_low, mut n_low) = (0.0, 0usize);
        for &w in weights.iter().skip(1).filter(|&&w| lifted(w)) {
            w_low += w;
            n_low += 1;
        }
        if n_low == 0 {
            return None;
        }
        let q_low = n_low as f64 * MODE_FLOOR_SHARE;
        // The others' factor: their weight 1 − w_low drawn as 1 − q_low.
        let rest = (1.0 - q_low) / (1.0 - w_low);
        let mut boost = [rest; MAX_HYPOTHESES + 1];
        for (k, &w) in weights.iter().enumerate().skip(1).take(MAX_HYPOTHESES - 1) {
            if lifted(w) {
                boost[k] = MODE_FLOOR_SHARE / w;
            }
        }
        Some(ModeShares { boost })
    }

    /// The factor of a particle labelled `mode` ([`NO_MODE`] outside every hypothesis).
    #[inline]
    pub(crate) fn factor(&self, mode: u8) -> f64 {
        self.boost[(mode as usize).min(MAX_HYPOTHESES)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cluster(w: f64, x: f64, y: f64) -> [f64; 6] {
        [w, 10.0, w * x, w * y, w, 0.0]
    }

    #[test]
    fn clusters_side_by_side_are_one_hypothesis() {
        // 0 and 2 lie 0.6 m apart; 1 is 10 m away.
        let acc = [cluster(0.5, 0.0, 0.0), cluster(0.3, 10.0, 0.0), cluster(0.2, 0.6, 0.0)];
        let (mode_of, sums) = group_clusters(&acc);
        assert_eq!(mode_of, vec![0, 1, 0]);
        assert!((sums[0][0] - 0.7).abs() < 1e-12 && (sums[1][0] - 0.3).abs() < 1e-12);
    }

    #[test]
    fn joined_clusters_can_outweigh_the_heaviest_cluster() {
        // The heaviest cluster (0.4) is alone; 0.35 + 0.25 side by side make 0.6.
        let acc = [cluster(0.4, 0.0, 0.0), cluster(0.35, 5.0, 0.0), cluster(0.25, 5.5, 0.0)];
        let (mode_of, sums) = group_clusters(&acc);
        assert_eq!(mode_of, vec![1, 0, 0]);
        assert!((sums[0][0] - 0.6).abs() < 1e-12);
    }

    #[test]
    fn at_most_max_hypotheses_the_rest_unlabelled() {
        let acc: Vec<[f64; 6]> = (0..MAX_HYPOTHESES + 2)
            .map(|k| cluster(1.0 / (k + 1) as f64, 5.0 * k as f64, 0.0))
            .collect();
        let (mode_of, sums) = group_clusters(&acc);
        assert_eq!(sums.len(), MAX_HYPOTHESES);
        assert_eq!(mode_of.iter().filter(|&&m| m == NO_MODE).count(), 2);
    }

    #[test]
    fn shares_keep_the_mass_and_lift_the_small_hypotheses() {
        // A 0.005 hypothesis is drawn as 0.02; a 0.0005 one is left alone.
        let w = [0.9945, 0.005, 0.0005];
        let s = ModeShares::new(&w).unwrap();
        let drawn: Vec<f64> = (0..3).map(|k| w[k] * s.factor(k as u8)).collect();
        let outside = 0.0; // no particle outside the three here
        assert!((drawn.iter().sum::<f64>() + outside - 1.0).abs() < 1e-12, "{drawn:?}");
        assert!((drawn[1] - MODE_FLOOR_SHARE).abs() < 1e-12);
        assert_eq!(s.factor(2), s.factor(0));
        assert_eq!(s.factor(NO_MODE), s.factor(0));
        // Nothing to lift: no shares.
        assert!(ModeShares::new(&[0.97, 0.03]).is_none());
        assert!(ModeShares::new(&[0.9999, 0.0001]).is_none());
        assert!(ModeShares::new(&[1.0]).is_none());
    }
}
