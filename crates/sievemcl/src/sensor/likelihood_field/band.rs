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
//!   estimate has converged, the model fits the signed distances `s` of the scan's valid end
//!   points within 2 `sigma_hit` of a surface (the rest hit what the map lacks) as a depth
//!   plus the estimate's own error, a shift and a turn: `s_i ≈ −b − ∇s_i·δ − h_i δθ` (`∇s`
//!   and `s` bilinear between the field's samples, `h_i` the gradient along the end point's
//!   arc about the laser), in least absolute deviations (with nothing to fit but `b`, the
//!   median depth). `b = clamp(b, 0, 2 sigma_hit)` goes into an exponential average (gain 0.1,
//!   the first value as it is), and the converged filter measures every end point from a
//!   surface `b` behind the face: `d = |s + b|` ([`Band::Depth`]; `b` as it was when it last
//!   moved by more than an eighth of a cell: each new band builds a term table). A scan whose
//!   surfaces cannot tell a depth from a shift (only the wall ahead in view: the fit's
//!   intercept more than 10 times less certain than a plain mean of as many depths) is not
//!   taken.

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
//!   Why a fit and not the median depth at the estimate: walls ahead of and behind the robot
//!   confound depth with the estimate's error along its path, and the confusion fed itself.
//!   An estimate ahead of the truth sees the wall ahead deeper, measures a deeper band, and a
//!   deeper band pulls it further ahead; and the first converged scans of a global
//!   localization, from an estimate still 0.1–0.15 m off, measured 0.09–0.14 m in the
//!   simulator's exactly rasterised rooms (true band 0), taken whole. There the median's band
//!   ended at 0.0125 m (a quarter of a cell) with the estimate 0.011–0.013 m ahead of the
//!   truth; the fit's is 0.000–0.006 m, the estimate 0.000–0.003 m ahead, and the tracking
//!   error fell from 0.016–0.018 to 0.007–0.010 m, under the beam model's 0.012–0.024 m (5
//!   seeds, 2026-12-25; `tests/test_surface_field.py`). The paper room's global localization
//!   holds `converged` more steadily (seeds 1–400 of `tests/test_global_localization.py`'s
//!   test, converged within 10 s and the flag held on 95 % of the scans after: 389 against
//!   380), and `tests/test_odom_centre.py`'s runs with an unmodelled lever arm track at
//!   0.035–0.039 m against 0.044–0.048 m. On maps with thick bands the fit learns them as the
//!   median did (rooms grown by 1 and 2 cells of 0.05 m: 0.047 and 0.105 m) and tracks within
//!   0.004 m of the truth along the path. On Wean Hall the fit measures 0.087 m (the median
//!   0.104 m; 10 seeds: median error 0.079–0.085 m against 0.075–0.088 m, p95 0.184–0.201 m
//!   against 0.173–0.200 m); mit-csail and intel moved within their seeds' spread. The
//!   average is a property of the map as the scans see it, kept across re-initialisations.
//!
//!   Two simpler rules were measured and not kept: the median on the walls beside the path
//!   only (normal at least 60° from the robot's axis) fails on a path diagonal to every
//!   wall, where no wall is beside it: the band was then measured in the turns only, where the
//!   estimate is worst, and reached 0.06–0.08 m in the rooms, doubling the lever-arm runs'
//!   error; the average started at 0 (the faces) instead of the first value fixed the rooms
//!   but learnt thick bands slowly (0.019 and 0.026 m on the grown rooms, trailing by 0.008
//!   and 0.011 m).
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
/// `surface_band: auto`: the weight of one converged scan's measured depth in the smoothed band
/// (an exponential average over about ten scans).
pub const AUTO_BAND_GAIN: f64 = 0.1;
/// `surface_band: auto`: a scan with fewer end points near a surface says nothing of the band.
pub const AUTO_BAND_MIN_POINTS: usize = 10;
/// `surface_band: auto`: a scan whose fit's intercept is this many times less certain than a
/// plain mean of as many depths (its variance inflation) says nothing of the band: the surfaces
/// in view confound depth with the estimate's error (10: the usual limit on a regressor's).
pub const AUTO_BAND_MAX_INFLATION: f64 = 10.0;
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

/// One end point near a surface, for the band's fit: its signed distance `s` [m] at the
/// estimate, the gradient of `s` there (`gx`, `gy`, per metre, map frame) and `h` [m/rad], how
/// `s` changes with the estimate's heading (the gradient along the end point's arc about the
/// laser).
#[derive(Debug, Clone, Copy)]
pub(super) struct DepthSample {
    pub(super) s: f64,
    pub(super) gx: f64,
    pub(super) gy: f64,
    pub(super) h: f64,
}

impl DepthSample {
    fn regressors(&self) -> [f64; 4] {
        [1.0, self.gx, self.gy, self.h]
    }
}

/// The coefficients of the weighted least-squares fit `s ≈ β0 + β1 gx + β2 gy + β3 h` over
/// `samples`, and the intercept's variance inflation (`Σw (XᵀWX)⁻¹₀₀`: 1 when the gradients
/// average out, large when the surfaces in view cannot tell a depth from a shift of the
/// estimate); `None` when singular.
fn fit(samples: &[DepthSample], weights: &[f64]) -> Option<([f64; 4], f64)> {
    let mut a = [[0.0f64; 5]; 4];
    for (p, &w) in samples.iter().zip(weights) {
        let x = p.regressors();
        for r in 0..4 {
            for c in 0..4 {
                a[r][c] += w * x[r] * x[c];
            }
            a[r][4] += w * x[r] * p.s;
        }
    }
    let beta = solve4(a)?;
    let mut e0 = a;
    for (r, row) in e0.iter_mut().enumerate() {
        row[4] = if r == 0 { 1.0 } else { 0.0 };
    }
    let inv00 = solve4(e0)?[0];
    Some((beta, weights.iter().sum::<f64>() * inv00))
}

/// `x` with `a[..][..4] x = a[..][4]`, Gaussian elimination with partial pivoting; `None` when
/// a pivot vanishes against the matrix's scale.
fn solve4(mut a: [[f64; 5]; 4]) -> Option<[f64; 4]> {
    let scale =
        a.iter().map(|r| r[..4].iter().fold(0.0f64, |m, v| m.max(v.abs()))).fold(0.0, f64::max);
    for col in 0..4 {
        let pivot = (col..4).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        // NaN fails the test.
        if a[pivot][col].abs().partial_cmp(&(1e-9 * scale)) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        a.swap(col, pivot);
        let top = a[col];
        for row in &mut a[col + 1..] {
            let f = row[col] / top[col];
            for (v, t) in row[col..].iter_mut().zip(&top[col..]) {
                *v -= f * t;
            }
        }
    }
    let mut x = [0.0; 4];
    for r in (0..4).rev() {
        let tail: f64 = (r + 1..4).map(|c| a[r][c] * x[c]).sum();
        x[r] = (a[r][4] - tail) / a[r][r];
    }
    Some(x)
}

/// The depth one converged scan measures from its end points' `samples` at the estimate
/// (module docs): those within `window` [m] of a surface, `s` fitted jointly with the
/// estimate's error (a shift and a turn) in least absolute deviations (iteratively reweighted,
/// six rounds: with no error to fit, the intercept is the median `s`); the
/// depth is the intercept, negated and clamped to `[0, window]`. `None` when fewer than
/// [`AUTO_BAND_MIN_POINTS`] are near a surface, or when the surfaces in view cannot tell a
/// depth from a shift (variance inflation over [`AUTO_BAND_MAX_INFLATION`]: a single wall,
/// parallel walls seen from one side).
pub(super) fn fitted_depth(samples: &[DepthSample], window: f64) -> Option<f64> {
    // NaN (off the grid) fails the test.
    let near: Vec<DepthSample> = samples.iter().copied().filter(|p| p.s.abs() <= window).collect();
    if near.len() < AUTO_BAND_MIN_POINTS {
        return None;
    }
    // Rounds of reweighting (the first is least squares), and the share of the window under
    // which a residual weighs as that share (keeps the weights finite).
    const ROUNDS: usize = 6;
    const FLOOR: f64 = 0.01;
    let mut weights = vec![1.0; near.len()];
    let mut beta = [0.0; 4];
    for _ in 0..ROUNDS {
        let (b, inflation) = fit(&near, &weights)?;
        // NaN fails the test.
        if inflation.is_nan() || inflation > AUTO_BAND_MAX_INFLATION {
            return None;
        }
        beta = b;
        for (w, p) in weights.iter_mut().zip(&near) {
            let r = p.s - p.regressors().iter().zip(beta).map(|(x, b)| x * b).sum::<f64>();
            *w = 1.0 / r.abs().max(FLOOR * window);
        }
    }
    Some((-beta[0]).clamp(0.0, window))
}

impl MeasuredBand {
    /// The state after a scan that measured `depth` [m]: the first value as it is, then an
    /// exponential average with [`AUTO_BAND_GAIN`]; the band in use follows the average when
    /// they differ by more than `hysteresis` [m].
    pub(super) fn next(prev: Option<MeasuredBand>, depth: f64, hysteresis: f64) -> MeasuredBand {
        let b = prev.unwrap_or(MeasuredBand { smoothed: depth, in_use: depth });
        let smoothed = b.smoothed + AUTO_BAND_GAIN * (depth - b.smoothed);
        let moved = (smoothed - b.in_use).abs() > hysteresis;
        MeasuredBand { smoothed, in_use: if moved { smoothed } else { b.in_use } }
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
        // A converged estimate's scan: the band becomes the depth it measures, the walls' 0.1 m
        // (to the lattice).
        let depth = lf.scan_depth(&deep, pose).unwrap();
        assert!((depth - 0.1).abs() <= 0.0125, "depth {depth}");
        lf.observe(&deep, pose);
        let b = lf.measured_band().unwrap();
        assert_eq!(b, depth);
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

    /// A scan from `(x, y, yaw)` in [`room_and_scan`]'s room: `n` beams over `fan` [rad] centred
    /// on the heading, each ending `depth` [m] past the wall it meets (along the beam).
    fn fan_scan(x: f64, y: f64, yaw: f64, fan: f64, n: usize, depth: f64) -> LaserScan {
        let step = fan / (n - 1) as f64;
        let ranges: Vec<f32> = (0..n)
            .map(|k| {
                let (s, c) = (yaw - 0.5 * fan + k as f64 * step).sin_cos();
                // The distance along the beam to the room's walls lo and hi on one axis.
                let to_wall = |p: f64, d: f64, lo: f64, hi: f64| match d {
                    d if d > 1e-12 => (hi - p) / d,
                    d if d < -1e-12 => (lo - p) / d,
                    _ => f64::INFINITY,
                };
                let (tx, ty) = (to_wall(x, c, 0.5, 4.5), to_wall(y, s, 0.5, 3.5));
                (tx.min(ty) + depth) as f32
            })
            .collect();
        LaserScan::new(ranges, -0.5 * fan, step, 0.1, 30.0, Pose2::default()).unwrap()
    }

    #[test]
    fn the_band_fit_takes_the_estimates_error_out() {
        // 0.6 m short of the room's east wall, heading to it, a 180° scanner: three quarters of
        // the end points are on that wall, 0.1 m past its face. From an estimate 0.06 m behind
        // or ahead of the pose that wall reads 0.04 or 0.16 m deep, and the median end point's
        // depth with it (the error fed itself back through the band); the walls beside the
        // path read 0.1 m whatever the error along it, and the fit of the depth with a shift
        // and a turn of the estimate reads what the true pose reads.
        let (grid, _, _) = room_and_scan(0.0);
        let lf = LikelihoodField::new(&grid, LikelihoodFieldParams::default(), Combine::PRODUCT)
            .unwrap();
        let scan = fan_scan(3.9, 2.0, 0.0, std::f64::consts::PI, 181, 0.1);
        let truth = lf.scan_depth(&scan, Pose2::new(3.9, 2.0, 0.0)).unwrap();
        assert!((truth - 0.1).abs() <= 0.0125, "depth {truth}");
        for (dx, dy, dyaw) in
            [(-0.06, 0.0, 0.0), (0.06, 0.0, 0.0), (0.0, 0.04, 0.0), (0.03, -0.03, 0.01)]
        {
            let b = lf.scan_depth(&scan, Pose2::new(3.9 + dx, 2.0 + dy, dyaw)).unwrap();
            assert!((b - truth).abs() <= 0.005, "({dx}, {dy}, {dyaw}): {b} against {truth}");
        }
        // Only the wall ahead in view (a 40° fan): its depth and the estimate's error along
        // the path cannot be told apart, and the scan says nothing of the band.
        let narrow = fan_scan(3.9, 2.0, 0.0, 40f64.to_radians(), 41, 0.1);
        assert_eq!(lf.scan_depth(&narrow, Pose2::new(3.9, 2.0, 0.0)), None);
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
