//! The surface band of the likelihood field's `surface` distance. With `s` the signed distance
//! of an end point to the nearest face between obstacle and free cells (negative inside an
//! obstacle), the field's distance is
//!
//! - `d = max(0, s − front)` in front of the face and `d = max(0, −s − behind)` behind it,
//!   truncated at `max_dist`; unknown cells follow `unknown_is_obstacle` (an obstacle's edge
//!   against unknown space is no face when they are not obstacles, see `surface.rs`).
//!
//! A grid places a surface only to within its cells, and how depends on how the map was made:
//! a plan rasterised from geometry marks the cells whose centres are inside, so the surface
//! lies within half a cell of the face (`behind = front = 0` is unbiased); a map built from
//! range data marks the cells beams ended in, blurred by the mapper's pose and range noise, so
//! the surface lies inside the occupied band (Wean Hall: 83 % of the end points at the
//! reference poses of `robotdata1` lie in occupied cells, median depth 1.3 cells of 0.1 m),
//! and a field that charges that depth pulls the pose away from the walls. No statistic of
//! the map alone told the two apart; the scans do. `likelihood_field_surface_band`
//! ([`SurfaceBand`]):
//!
//! - `auto` (default): while the filter has not converged (global localization, after a
//!   reset), an end point inside an obstacle costs nothing, as in amcl's field, whose wide
//!   basins global localization in a real building needs (with the depth charged,
//!   `robotdata1` settled in a twin corridor 24 m away in every seed). After each update whose
//!   estimate has converged, the model takes the median `s` of the scan's valid end points
//!   within 2 `sigma_hit` of a surface at the estimate (the rest hit what the map lacks),
//!   `b = clamp(−median, 0, 2 sigma_hit)`, into an exponential average (gain 0.1, the first
//!   value as it is), and the converged filter measures every end point from a surface `b`
//!   behind the face: `d = |s + b|` ([`Band::Depth`]; `b` as it was when it last moved by more
//!   than an eighth of a cell: each new band builds a term table).
//!
//!   The surface is a depth, not a band of depths that all cost nothing. A forward-facing
//!   scanner sees the walls across its path from one side only, so those walls alone fix the
//!   pose along the direction of travel. With every depth in `[0, b]` free (the rule until
//!   2026-12-25) the scan's likelihood was flat over `b` along the path and the estimate
//!   settled in the middle, trailing the truth by about `b/2`; and the depths measured at a
//!   trailing estimate were shallower than the surface, so the measured band shrank towards 0
//!   instead of reaching it. In the simulator's paper worlds with the map's occupied cells
//!   grown by one and two cells on every side (as the bands of range-built maps straddle the
//!   surface; `tests/test_surface_field.py`), the flat band trailed by 0.024 and 0.049 m with
//!   bands learnt at 0.014 and 0.026 m (the growth: 0.05 and 0.10 m); measured from a depth,
//!   the estimate is within 0.005 m of the truth along the path and the band learnt is 0.04
//!   and 0.09 m. Walls seen side by side (a corridor's) measure the true depth whatever the
//!   estimate's error along the path, so the average moves towards it.
//!
//!   The rasterised rooms of the simulator give `b` ≈ 0.01 m (a fifth of a cell), Wean Hall
//!   about 0.12 m (1.2 of its 0.1 m cells). The average is a property of the map as the scans
//!   see it, kept across re-initialisations.
//! - `fixed`: `behind = t·h`, `front = t·h/2` with `t = likelihood_field_surface_tolerance`
//!   cells of size `h`, whatever the filter's state (`t = 0`: the plain surface distance).

/// How the surface field's band is set (config key `likelihood_field_surface_band`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum SurfaceBand {
    /// `auto` (default): inside obstacles free until the filter converges, then the surface at
    /// the depth behind the face measured from the scans at the converged estimate
    /// ([`ObservationModel::observe_estimate`](crate::sensor::ObservationModel::observe_estimate)).
    #[default]
    Auto,
    /// `fixed`: `likelihood_field_surface_tolerance` cells behind the face and half as many
    /// in front, whatever the filter's state.
    Fixed,
}

impl crate::config::NamedEnum for SurfaceBand {
    const VARIANTS: &'static [(Self, &'static [&'static str])] =
        &[(SurfaceBand::Auto, &["auto"]), (SurfaceBand::Fixed, &["fixed"])];
}
crate::impl_config_enum!(SurfaceBand);

/// How a surface sample's signed distance `s` becomes the field's distance `d` (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Band {
    /// `d = max(0, −s − behind)` inside an obstacle and `d = max(0, s − front)` in front: end
    /// points up to `behind` behind a face or `front` in front of it count as on it
    /// (`surface_band: fixed`; both 0: the plain distance to the face).
    Tolerance { behind: f64, front: f64 },
    /// `d = max(0, s)`: inside an obstacle costs nothing (`surface_band: auto` until the filter
    /// converges; amcl's field has the same wide basins).
    InsideFree,
    /// The surface lies this far [m] behind the face: `d = |s + depth|` (`surface_band: auto`
    /// once converged).
    Depth(f64),
}

impl Band {
    /// The plain distance to the face.
    pub(super) const NONE: Band = Band::Tolerance { behind: 0.0, front: 0.0 };

    /// `d` for a sample at distance `mag` [m] from the face, `inside` an obstacle or not.
    #[inline]
    pub(super) fn apply(&self, mag: f64, inside: bool) -> f64 {
        match (*self, inside) {
            (Band::Depth(b), true) => (mag - b).abs(),
            (Band::Depth(b), false) => mag + b,
            (Band::InsideFree, true) => 0.0,
            (Band::InsideFree, false) => mag,
            (Band::Tolerance { behind, .. }, true) => (mag - behind).max(0.0),
            (Band::Tolerance { front, .. }, false) => (mag - front).max(0.0),
        }
    }

    /// Whether inside obstacles is free (the not-yet-converged table of `auto`).
    pub(super) fn inside_free(&self) -> bool {
        matches!(self, Band::InsideFree)
    }
}

/// `surface_band: auto`: end points within this many `sigma_hit` of a surface count towards the
/// measured band (the rest hit something the map lacks); the band is at most this wide.
pub const AUTO_BAND_WINDOW_SIGMAS: f64 = 2.0;
/// `surface_band: auto`: the weight of one converged scan's median depth in the smoothed band
/// (an exponential average over about ten scans).
pub const AUTO_BAND_GAIN: f64 = 0.1;
/// `surface_band: auto`: a scan with fewer end points near a surface says nothing of the band.
pub const AUTO_BAND_MIN_POINTS: usize = 10;
/// `surface_band: auto`: the band in use moves to the measured one only when they differ by
/// more than this many cells. Each new band builds a term table (2.6 M entries for Wean Hall, a
/// few milliseconds); with bands rounded to 1/16 cell instead, the smoothed band's wander
/// rebuilt it on one update in six there. A quarter cell was too coarse: one `robotdata3` seed
/// in 20 then lost the corridor for a third of the log (none with an eighth or a sixteenth).
pub const AUTO_BAND_HYSTERESIS_CELLS: f64 = 0.125;

/// `surface_band: auto`'s state: the smoothed measurement and the band the tables use [m].
#[derive(Debug, Clone, Copy)]
pub(super) struct MeasuredBand {
    pub(super) smoothed: f64,
    pub(super) in_use: f64,
}

impl Band {
    /// The band of a `surface` field under `surface_band` for a filter that has (`converged`)
    /// or has not converged: `fixed`, a tolerance of `fixed_behind` [m] behind the face and
    /// half as much in front; `auto`, inside obstacles free until the filter converges, then
    /// the surface at the depth in use (0 before the first converged scan).
    pub(super) fn of(
        surface_band: SurfaceBand,
        fixed_behind: f64,
        converged: bool,
        in_use: impl FnOnce() -> Option<f64>,
    ) -> Band {
        match surface_band {
            SurfaceBand::Fixed => {
                Band::Tolerance { behind: fixed_behind, front: 0.5 * fixed_behind }
            }
            SurfaceBand::Auto if !converged => Band::InsideFree,
            SurfaceBand::Auto => Band::Depth(in_use().unwrap_or(0.0)),
        }
    }
}

/// The depth one converged scan measures, from the signed distances `s` [m] of its valid end
/// points at the estimate (NaN off the grid): the median of those within `window` [m] of a
/// surface, negated and clamped to `[0, window]`; `None` when fewer than
/// [`AUTO_BAND_MIN_POINTS`] are.
pub(super) fn median_depth(mut s: Vec<f64>, window: f64) -> Option<f64> {
    // NaN (off the grid) fails the test.
    s.retain(|v| v.abs() <= window);
    if s.len() < AUTO_BAND_MIN_POINTS {
        return None;
    }
    let mid = s.len() / 2;
    let (_, median, _) = s.select_nth_unstable_by(mid, f64::total_cmp);
    Some((-*median).clamp(0.0, window))
}

impl MeasuredBand {
    /// The state after a scan that measured `depth` [m]: the first value as it is, then an
    /// exponential average with [`AUTO_BAND_GAIN`]; the band in use follows the average when
    /// they differ by more than `hysteresis` [m].
    pub(super) fn next(prev: Option<MeasuredBand>, depth: f64, hysteresis: f64) -> MeasuredBand {
        match prev {
            None => MeasuredBand { smoothed: depth, in_use: depth },
            Some(b) => {
                let smoothed = b.smoothed + AUTO_BAND_GAIN * (depth - b.smoothed);
                let moved = (smoothed - b.in_use).abs() > hysteresis;
                MeasuredBand { smoothed, in_use: if moved { smoothed } else { b.in_use } }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Pose2, PoseSlice};
    use crate::map::OccupancyGrid;
    use crate::sensor::likelihood_field::{FieldDistance, LikelihoodField, LikelihoodFieldParams};
    use crate::sensor::{weigh, Combine, LaserScan, ObservationModel, UpdateContext};

    /// A 4 × 3 m room with walls 0.5 m thick, 0.05 m cells, and a 360° scan from its middle
    /// whose end points lie `depth` [m] behind the wall faces.
    fn room_and_scan(depth: f64) -> (OccupancyGrid, LaserScan, Pose2) {
        let res = 0.05;
        let (w, h) = (100, 80); // 5 × 4 m: the room is [0.5, 4.5] × [0.5, 3.5]
        let data: Vec<i8> = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f64 * res + 0.025, (i / w) as f64 * res + 0.025);
                if (0.5..4.5).contains(&x) && (0.5..3.5).contains(&y) {
                    0
                } else {
                    100
                }
            })
            .collect();
        let grid = OccupancyGrid::new(w, h, res, Pose2::new(0.0, 0.0, 0.0), data).unwrap();
        let pose = Pose2::new(2.5, 2.0, 0.0);
        let n = 360;
        let ranges: Vec<f32> = (0..n)
            .map(|k| {
                let a = -std::f64::consts::PI + k as f64 * std::f64::consts::TAU / n as f64;
                let (c, s) = (a.cos(), a.sin());
                // Distance to the room's box from its middle along (c, s).
                let tx = if c.abs() < 1e-12 { f64::INFINITY } else { 2.0 / c.abs() };
                let ty = if s.abs() < 1e-12 { f64::INFINITY } else { 1.5 / s.abs() };
                (tx.min(ty) + depth) as f32
            })
            .collect();
        let step = std::f64::consts::TAU / n as f64;
        let scan = LaserScan::new(ranges, -std::f64::consts::PI, step, 0.1, 30.0, Pose2::default())
            .unwrap();
        (grid, scan, pose)
    }

    fn ll(lf: &LikelihoodField, scan: &LaserScan, pose: Pose2, converged: bool) -> f64 {
        let beams: Vec<usize> = (0..scan.len()).collect();
        let (x, y, yaw) = (vec![pose.x], vec![pose.y], vec![pose.yaw]);
        let poses = PoseSlice { x: &x, y: &y, yaw: &yaw };
        let c = lf.condition(scan, &UpdateContext { beams: &beams, poses, converged });
        let mut out = [0.0];
        weigh(c.as_ref(), poses, &mut out);
        out[0]
    }

    #[test]
    fn auto_band_is_free_inside_until_converged_then_the_measured_depth() {
        let params = LikelihoodFieldParams::default();
        assert_eq!(params.distance, FieldDistance::Surface);
        assert_eq!(params.surface_band, SurfaceBand::Auto);
        let (grid, deep, pose) = room_and_scan(0.1);
        let (_, exact, _) = room_and_scan(0.0);
        let lf = LikelihoodField::new(&grid, params, Combine::PRODUCT).unwrap();
        // Every end point at distance 0: 360 ln(z_hit + z_rand / z_max).
        let best = 360.0 * (0.5f64 + 0.5 / 30.0).ln();
        // Not converged: 0.1 m inside the walls is as good as on the face.
        assert!(
            (ll(&lf, &deep, pose, false) - best).abs() < 1e-4,
            "{}",
            ll(&lf, &deep, pose, false)
        );
        assert!(ll(&lf, &exact, pose, false) > best - 0.5);
        // Converged, nothing measured yet: the depth costs, as in the plain surface field.
        assert_eq!(lf.measured_band(), None);
        let charged = ll(&lf, &deep, pose, true);
        assert!(charged < best - 1.0, "{charged} vs {best}");
        // A converged estimate's scan: the band becomes the median depth (to the lattice).
        lf.observe(&deep, pose);
        let b = lf.measured_band().unwrap();
        assert!((b - 0.1).abs() <= 0.0125, "band {b}");
        assert!((ll(&lf, &deep, pose, true) - best).abs() < 0.05 * (best - charged).abs());
        // Smoothed, with a hysteresis: a scan 0.04 m deeper moves the measurement by the gain
        // (0.004 m, under an eighth of a 0.05 m cell) and leaves the band in use; one on the
        // face moves it by about 0.009 m: over a few of them the band in use follows.
        let (_, deeper, _) = room_and_scan(0.14);
        lf.observe(&deeper, pose);
        let b2 = lf.measured_band().unwrap();
        assert!(b2 > b && b2 - b < AUTO_BAND_HYSTERESIS_CELLS * 0.05, "band {b2} after {b}");
        assert_eq!(lf.band_in_use(), Some(b));
        lf.observe(&exact, pose);
        let b3 = lf.measured_band().unwrap();
        assert!((b3 - b2 * (1.0 - AUTO_BAND_GAIN)).abs() < 0.005, "band {b3} after {b2}");
        for _ in 0..3 {
            lf.observe(&exact, pose);
        }
        let (b4, used) = (lf.measured_band().unwrap(), lf.band_in_use().unwrap());
        assert!(used < b && (used - b4).abs() <= AUTO_BAND_HYSTERESIS_CELLS * 0.05, "{used} {b4}");
        // A fixed band of 0 always charges the depth; cell_centre never does.
        let fixed = LikelihoodFieldParams { surface_band: SurfaceBand::Fixed, ..params };
        let lf = LikelihoodField::new(&grid, fixed, Combine::PRODUCT).unwrap();
        assert!(ll(&lf, &deep, pose, false) < best - 1.0);
        lf.observe(&deep, pose);
        assert_eq!(lf.measured_band(), None);
    }

    #[test]
    fn auto_band_is_a_depth_not_a_range_of_free_depths() {
        // Once a depth of 0.1 m is measured, the converged field peaks there: end points on
        // the face (0.1 m short of the surface) cost as much as end points 0.2 m deep (0.1 m
        // past it), and both more than at the depth. A range of free depths [0, b] made the
        // face as good as the depth, so the likelihood was flat along a forward-facing
        // scanner's path and the estimate trailed the truth by about b/2.
        let params = LikelihoodFieldParams::default();
        let (grid, deep, pose) = room_and_scan(0.1);
        let lf = LikelihoodField::new(&grid, params, Combine::PRODUCT).unwrap();
        for _ in 0..3 {
            lf.observe(&deep, pose);
        }
        let b = lf.band_in_use().unwrap();
        assert!((b - 0.1).abs() <= 0.0125, "band {b}");
        let at = |depth: f64| ll(&lf, &room_and_scan(depth).1, pose, true);
        let (face, surface, past) = (at(0.0), at(b), at(2.0 * b));
        assert!(surface > face + 1.0 && surface > past + 1.0, "{face} {surface} {past}");
        // Along the normal of the room's west face (x = 0.5 m, the wall behind it): the
        // distance is |depth − b|, to within the field's sampling error (0.354 cells).
        let d = |depth: f64| lf.distance_at(0.5 - depth, 2.0);
        for (depth, want) in [(0.0, b), (b, 0.0), (2.0 * b, b), (-0.1, b + 0.1)] {
            assert!((d(depth) - want).abs() <= 0.354 * 0.05, "{depth}: {} vs {want}", d(depth));
        }
        // Not converged: every depth inside is free, the face too.
        assert!((ll(&lf, &room_and_scan(0.0).1, pose, false) - at(b)).abs() < 1.0);
    }

    #[test]
    fn auto_band_keeps_two_tables_only_while_they_fit() {
        let (grid, scan, pose) = room_and_scan(0.0);
        let params = LikelihoodFieldParams::default();
        let lf = LikelihoodField::new(&grid, params, Combine::PRODUCT).unwrap();
        let (a, b) = (ll(&lf, &scan, pose, false), ll(&lf, &scan, pose, true));
        assert_eq!(lf.term_tables(), 2);
        assert_ne!(a, b);
        // Over the limit: one table at a time, the same weights.
        let mut one = LikelihoodField::new(&grid, params, Combine::PRODUCT).unwrap();
        one.two_tables_max_bytes = 0;
        for _ in 0..2 {
            assert_eq!(ll(&one, &scan, pose, false), a);
            assert_eq!(one.term_tables(), 1);
            assert_eq!(ll(&one, &scan, pose, true), b);
            assert_eq!(one.term_tables(), 1);
        }
        // Another range_max replaces every table.
        let other = LaserScan::new(
            scan.ranges().to_vec(),
            scan.angle_min(),
            scan.angle_increment(),
            scan.range_min(),
            20.0,
            scan.base_from_laser(),
        )
        .unwrap();
        ll(&lf, &other, pose, true);
        assert_eq!(lf.term_tables(), 1);
    }

    #[test]
    fn auto_band_ignores_end_points_far_from_any_surface() {
        // A scan with too few end points near a surface (all 1 m short of the walls: an
        // unmapped crowd) leaves the band as it was.
        let (grid, short, pose) = room_and_scan(-1.0);
        let lf = LikelihoodField::new(&grid, LikelihoodFieldParams::default(), Combine::PRODUCT)
            .unwrap();
        lf.observe(&short, pose);
        assert_eq!(lf.measured_band(), None);
    }
}
