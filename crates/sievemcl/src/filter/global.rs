//! Global localization sized to the map, and recovery by fit-gated global re-initialisation.
//!
//! **Initial set.** amcl spreads `max_particles` uniformly over the free cells, whatever the
//! map's size: 2000 particles over Wean Hall's 485 m² of free space are 4 per m², one for every
//! 35 of KLD-sampling's 0.5 m × 0.5 m × 10° histogram bins, so the right pose is usually not
//! among them. Here the set is sized to the free area ([`global_particle_count`]) and KLD-sampling
//! shrinks it once the weights concentrate.
//!
//! **Recovery.** A [`LostDetector`] averages the scan fit of the estimate
//! ([`FitScorer`](super::FitScorer), no ground truth, independent of the observation model) over
//! the last updates. When the average stays below `recovery_fit_threshold`, the filter adds a
//! fresh global set to its particles ([`Mcl`](super::Mcl)), giving it half the probability mass
//! and keeping the other half on the current particles: if the drop was clutter, the current
//! hypothesis keeps its weight and wins again as soon as the scans fit it; if the robot was
//! kidnapped, the new set holds the right pose and the scans pick it within a few updates. The
//! augmented-MCL averages (`recovery_alpha_slow` / `recovery_alpha_fast`) inject particles
//! whenever the *relative* likelihood drops, which happens whenever the robot drives from a
//! well-mapped stretch into a cluttered one; the fit threshold is absolute.

/// Updates over which the fit of the estimate is averaged before the filter may declare itself
/// lost [-]. With an update every 5 cm of travel (the default gating) this is 0.5 m of driving:
/// a few cluttered scans (a person crossing the laser's view) do not reset the filter, and a
/// kidnapped one is noticed within a second at 1 m/s.
pub const LOST_FIT_UPDATES: u64 = 10;

/// Prior probability mass given to the fresh global set when the filter declares itself lost
/// [-]: as likely to be elsewhere as where it was. Any value well inside (0, 1) works, since the
/// scans change the odds by a factor of several per update; 0.5 keeps the current hypothesis
/// alive through a false alarm.
pub const LOST_GLOBAL_MASS: f64 = 0.5;

/// After a reset, the reported pose is held — the estimate before the reset, carried by the
/// odometry — until the best cluster's position standard deviation is at most this [m] again.
/// The fresh global set and the current particles touch, so for a few updates the best cluster
/// is the whole map, and its weighted mean lies between the current hypothesis and the map's
/// centre: reporting it moved the estimate by 3 m on mit-csail while the pose was right. Twice
/// [`CONVERGED_MAX_STDDEV`](super::CONVERGED_MAX_STDDEV): a tracking cloud stretched along a
/// corridor is compact by this measure; the global set over any room is not.
pub const RESET_HOLD_MAX_STDDEV: f64 = 1.0;

/// Particles of a global initialisation on a map with `free_area` [m²] of free space:
/// `⌈per_m2 · free_area⌉`, at least `min` (the tracking cap `max_particles`) and at most `max`
/// (`global_max_particles`, the memory bound).
pub fn global_particle_count(free_area: f64, per_m2: f64, min: usize, max: usize) -> usize {
    let n = (per_m2 * free_area).ceil();
    // NaN (a NaN area) and anything at or above the cap give the cap.
    if n < max as f64 {
        (n as usize).clamp(min.min(max), max)
    } else {
        max
    }
}

/// The running average of the estimate's scan fit, and whether it says the filter is lost.
///
/// The average is exponential with rate `1/LOST_FIT_UPDATES`, started without bias (the `k`-th
/// update since a restart uses rate `max(1/LOST_FIT_UPDATES, 1/k)`), and it counts only updates
/// with a fit (scans with valid readings).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LostDetector {
    threshold: f64,
    average: f64,
    updates: u64,
}

impl LostDetector {
    /// A detector that calls the filter lost when the average fit is below `threshold`, in
    /// [0, 1); 0 never does.
    pub fn new(threshold: f64) -> Self {
        LostDetector { threshold, average: 0.0, updates: 0 }
    }

    /// Forgets the history (after an initialisation or a reset).
    pub fn restart(&mut self) {
        self.average = 0.0;
        self.updates = 0;
    }

    /// Adds the fit of one update (NaN: no valid reading, ignored).
    pub fn observe(&mut self, fit: f64) {
        if fit.is_nan() {
            return;
        }
        self.updates += 1;
        let rate = (1.0 / LOST_FIT_UPDATES as f64).max(1.0 / self.updates as f64);
        self.average += rate * (fit - self.average);
    }

    /// The average fit, `None` before the first observation.
    pub fn average(&self) -> Option<f64> {
        (self.updates > 0).then_some(self.average)
    }

    /// Whether at least [`LOST_FIT_UPDATES`] fits were seen since the last restart and their
    /// average is below the threshold.
    pub fn lost(&self) -> bool {
        self.threshold > 0.0 && self.updates >= LOST_FIT_UPDATES && self.average < self.threshold
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn count_follows_the_free_area_within_bounds() {
        assert_eq!(global_particle_count(485.0, 400.0, 5000, 1_000_000), 194_000);
        assert_eq!(global_particle_count(1.0, 400.0, 5000, 1_000_000), 5000);
        assert_eq!(global_particle_count(1e6, 400.0, 5000, 1_000_000), 1_000_000);
        assert_eq!(global_particle_count(f64::INFINITY, 400.0, 5000, 1_000_000), 1_000_000);
    }

    #[test]
    fn lost_needs_a_persistent_low_fit() {
        let mut d = LostDetector::new(0.5);
        for _ in 0..LOST_FIT_UPDATES - 1 {
            d.observe(0.1);
        }
        // Too few updates to judge.
        assert!(!d.lost());
        d.observe(0.1);
        assert!(d.lost());
        assert!((d.average().unwrap() - 0.1).abs() < 1e-12);
        // Good fits bring the average back up: from 0.1 to above 0.5 takes
        // ln(0.4 / 0.8) / ln(0.9) ≈ 6.6 updates at fit 0.9.
        for i in 0..7 {
            assert!(d.lost(), "update {i}");
            d.observe(0.9);
        }
        assert!(!d.lost(), "{:?}", d.average());
        // One bad scan among good ones does not make it lost.
        d.restart();
        for i in 0..30 {
            d.observe(if i == 20 { 0.0 } else { 0.85 });
            assert!(!d.lost());
        }
        d.observe(f64::NAN);
        assert!(!d.lost());
        // Threshold 0: never lost.
        let mut off = LostDetector::new(0.0);
        for _ in 0..50 {
            off.observe(0.0);
        }
        assert!(!off.lost());
    }
}
