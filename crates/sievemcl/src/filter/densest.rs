//! The reported pose of a spread belief: its densest place, not the mean of a cloud.
//!
//! The estimate's clusters are groups of touching bins (`estimate.rs`). While the particles
//! are spread over a building (global localization, the first seconds of motion) every bin
//! touches another, the best cluster is most of the set, and its mean lies between the
//! candidate places, often inside a wall: on mit-csail it slid from 15 m to 1 m off over the
//! 7 s the cloud took to collapse, while the densest metre of the set was within 1.5 m of the
//! truth from the first second of motion. So where the best cluster's position spreads wider
//! than [`ALTERNATIVE_MIN_DISTANCE`] (the distance that makes hypotheses distinct, so the
//! cluster may hold several), the pose reported is the densest place of the set: the heaviest
//! square of that side, refined by mean shift over the particles within that distance, with
//! the yaw of the heaviest [`BIN_YAW`] sector there. The covariance stays the cluster's: the
//! uncertainty is as large as it was, and `converged` is unchanged.

use super::estimate::{max_eigen_2x2, ALTERNATIVE_MIN_DISTANCE};
use super::kld::{BIN_YAW, YAW_BINS};
use super::modes::PoseStats;
use super::particles::ParticleSet;
use crate::geometry::Pose2;

/// Most squares of the mass grid (8 MiB); a wider box gets squares wider than the radius.
const MAX_SQUARES: f64 = (1u64 << 20) as f64;

/// Mean-shift rounds at most; it stops earlier once a round moves less than [`SHIFT_DONE`].
const SHIFT_ROUNDS: usize = 8;

/// A mean-shift round that moves the centre less than this [m] ends the search.
const SHIFT_DONE: f64 = 0.01;

/// The mean shift reads the particles within this many [`ALTERNATIVE_MIN_DISTANCE`] of its
/// start, and stops where its centre would leave the part of that disc it sees whole [-].
const SEARCH_RADII: f64 = 4.0;

/// Another place (or heading sector) takes over the reported pose only when it holds this many
/// times the weight of the one reported before, within [`ALTERNATIVE_MIN_DISTANCE`] (within a
/// sector) [-]: while the scans barely tell the places apart, their weights trade places from
/// one update to the next, and a pose that jumps between them is wrong in its motion too.
const SWITCH_FACTOR: f64 = 2.0;

/// The pose to report for a best cluster `best` of the set `set`: its mean while its position's
/// standard deviation is at most [`ALTERNATIVE_MIN_DISTANCE`], else the set's densest place
/// ([`densest_place`]), staying near `previous` (the pose reported at the last update) while
/// that place holds enough weight.
pub(crate) fn reported_pose(best: &PoseStats, set: &ParticleSet, previous: Pose2) -> Pose2 {
    let sd = max_eigen_2x2(&best.covariance).sqrt();
    if sd.is_nan() || sd <= ALTERNATIVE_MIN_DISTANCE {
        return best.mean;
    }
    densest_place(set, Some(previous)).unwrap_or(best.mean)
}

/// The densest place of the weighted set (see the module docs), or the place near `previous`
/// while the densest holds less than [`SWITCH_FACTOR`] times its weight; `None` without weight.
/// Four passes over the set (its box, the squares' weights, the heaviest square's mean, the
/// particles near the two starts); the mean shift and the heading read only those.
pub(crate) fn densest_place(set: &ParticleSet, previous: Option<Pose2>) -> Option<Pose2> {
    let (x, y, yaw, w) = (set.x(), set.y(), set.yaw(), set.weights());
    let r = ALTERNATIVE_MIN_DISTANCE;
    let (mut x0, mut x1, mut y0, mut y1) =
        (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for (&xi, &yi) in x.iter().zip(y) {
        (x0, x1, y0, y1) = (x0.min(xi), x1.max(xi), y0.min(yi), y1.max(yi));
    }
    let (wx, wy) = (x1 - x0, y1 - y0);
    if !(wx.is_finite() && wy.is_finite()) {
        return None;
    }
    let side = r.max(((wx + r) * (wy + r) / MAX_SQUARES).sqrt());
    let (nx, ny) = ((wx / side) as usize + 1, (wy / side) as usize + 1);
    let square = |i: usize| {
        let (c, k) = (((x[i] - x0) / side) as usize, ((y[i] - y0) / side) as usize);
        k.min(ny - 1) * nx + c.min(nx - 1)
    };
    let mut mass = vec![0.0; nx * ny];
    for i in 0..x.len() {
        mass[square(i)] += w[i];
    }
    // The first heaviest square (a fixed order); the search starts at its particles' mean.
    let best = first_heaviest(&mass);
    if mass[best].partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return None;
    }
    let (mut sx, mut sy) = (0.0, 0.0);
    for i in (0..x.len()).filter(|&i| square(i) == best) {
        (sx, sy) = (sx + w[i] * x[i], sy + w[i] * y[i]);
    }
    let start = (sx / mass[best], sy / mass[best]);
    let previous = previous.filter(|p| p.is_finite());
    // The particles within SEARCH_RADII · r of each start: a mean shift that stays within
    // (SEARCH_RADII − 1) · r of its start sees every particle within r of its centre.
    // Squared distances: `hypot` was most of these passes' time.
    let reach = SEARCH_RADII * r;
    let close = |i: usize, c: (f64, f64), d: f64| {
        let (dx, dy) = (x[i] - c.0, y[i] - c.1);
        dx * dx + dy * dy <= d * d
    };
    let (mut near_start, mut near_previous) = (Vec::new(), Vec::new());
    for i in 0..x.len() {
        if close(i, start, reach) {
            near_start.push(i);
        }
        if previous.is_some_and(|p| close(i, (p.x, p.y), reach)) {
            near_previous.push(i);
        }
    }
    let within = |c: (f64, f64), i: usize| close(i, c, r);
    // Mean shift from `from` over `pool`: the centre and the weight within `r` of it.
    let shift = |from: (f64, f64), pool: &[usize]| {
        let (mut c, mut held) = (from, 0.0);
        for _ in 0..SHIFT_ROUNDS {
            let (mut sw, mut sx, mut sy) = (0.0, 0.0, 0.0);
            for &i in pool.iter().filter(|&&i| within(c, i)) {
                (sw, sx, sy) = (sw + w[i], sx + w[i] * x[i], sy + w[i] * y[i]);
            }
            held = sw;
            let next = (sx / sw, sy / sw);
            let moved = (next.0 - c.0).hypot(next.1 - c.1);
            let strayed = (next.0 - from.0).hypot(next.1 - from.1) > reach - r;
            if sw.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) || strayed {
                break;
            }
            c = next;
            if moved < SHIFT_DONE {
                break;
            }
        }
        (c, held)
    };
    let (mut c, densest) = shift(start, &near_start);
    let mut pool = &near_start;
    let kept = previous.map(|p| (p, shift((p.x, p.y), &near_previous)));
    if let Some((_, (at, _))) = kept.filter(|(_, (_, held))| densest < SWITCH_FACTOR * held) {
        (c, pool) = (at, &near_previous);
    }
    // The yaw: the heaviest sector of the particles there (the previous heading's while the
    // heaviest holds less than SWITCH_FACTOR times its weight), then their circular mean
    // within one sector of its centre.
    let mut sectors = [0.0; YAW_BINS as usize];
    let sector = |t: f64| ((t / BIN_YAW).floor() as i64).rem_euclid(YAW_BINS) as usize;
    for &i in pool.iter().filter(|&&i| within(c, i)) {
        sectors[sector(yaw[i])] += w[i];
    }
    let mut s = first_heaviest(&sectors);
    if let Some((p, _)) = kept.filter(|(p, _)| sectors[s] < SWITCH_FACTOR * sectors[sector(p.yaw)])
    {
        s = sector(p.yaw);
    }
    let centre = (s as f64 + 0.5) * BIN_YAW;
    let (mut sc, mut ss) = (0.0, 0.0);
    for &i in pool.iter().filter(|&&i| within(c, i)) {
        if crate::geometry::angle_diff(yaw[i], centre).abs() <= BIN_YAW {
            (sc, ss) = (sc + w[i] * yaw[i].cos(), ss + w[i] * yaw[i].sin());
        }
    }
    let heading = if sc == 0.0 && ss == 0.0 { centre } else { ss.atan2(sc) };
    Some(Pose2::new(c.0, c.1, crate::geometry::normalize_angle(heading)))
}

/// The index of the first largest of `mass` (a fixed order among equals; 0 when empty).
fn first_heaviest(mass: &[f64]) -> usize {
    (0..mass.len()).fold(0, |b, s| if mass[s] > mass[b] { s } else { b })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::stats;

    /// A set of `(x, y, yaw, weight)` particles, weights normalised.
    fn set(p: &[(f64, f64, f64, f64)]) -> ParticleSet {
        let col = |f: fn(&(f64, f64, f64, f64)) -> f64| p.iter().map(f).collect::<Vec<_>>();
        let mut s = ParticleSet::from_poses(&col(|q| q.0), &col(|q| q.1), &col(|q| q.2));
        s.set_relative_weights(p.iter().map(|q| q.3));
        s
    }

    #[test]
    fn a_compact_cluster_reports_its_mean() {
        let s = set(&[(1.0, 1.0, 0.1, 1.0), (1.2, 1.1, 0.2, 1.0), (0.9, 1.0, 0.0, 1.0)]);
        let best = stats(&s, 0..s.len());
        assert_eq!(reported_pose(&best, &s, Pose2::IDENTITY), best.mean);
    }

    #[test]
    fn a_spread_set_reports_its_densest_place_with_its_heading() {
        // Two places 20 m apart: a dense one at (10, 5) heading 1 rad (and a few particles the
        // other way round there), and a lighter, wider one at (-10, -5).
        let mut p = Vec::new();
        for k in 0..50 {
            let d = (k as f64 / 50.0 - 0.5) * 0.4;
            p.push((10.0 + d, 5.0 - d, 1.0 + d * 0.1, 1.0));
        }
        p.extend([(10.1, 5.1, 1.0 + std::f64::consts::PI, 1.0), (9.9, 4.9, -2.1, 1.0)]);
        for k in 0..40 {
            let d = (k as f64 / 40.0 - 0.5) * 6.0;
            p.push((-10.0 + d, -5.0 + d * 0.5, -1.0, 1.0));
        }
        let s = set(&p);
        let best = stats(&s, 0..s.len());
        assert!(max_eigen_2x2(&best.covariance).sqrt() > ALTERNATIVE_MIN_DISTANCE);
        let pose = reported_pose(&best, &s, Pose2::new(-30.0, 0.0, 0.0));
        assert!((pose.x - 10.0).hypot(pose.y - 5.0) < 0.05, "{pose:?}");
        assert!(crate::geometry::angle_diff(pose.yaw, 1.0).abs() < 0.02, "{pose:?}");
        // The cluster's mean lies between the places, 10 m from either.
        assert!(best.mean.x.abs() < 2.0, "{:?}", best.mean);
    }

    #[test]
    fn the_grid_stays_bounded_on_a_set_spread_over_kilometres() {
        let s = set(&[
            (-5000.0, -5000.0, 0.0, 1.0),
            (5000.0, 5000.0, 0.0, 1.0),
            (5000.2, 5000.0, 0.0, 3.0),
        ]);
        let pose = densest_place(&s, None).expect("a place");
        assert!((pose.x - 5000.15).abs() < 0.1 && (pose.y - 5000.0).abs() < 0.1, "{pose:?}");
    }

    /// Two places `a` and `b` 10 m apart, `b` holding `ratio` times `a`'s weight.
    fn two_places(ratio: f64) -> ParticleSet {
        let mut p = Vec::new();
        for k in 0..20 {
            let d = (k as f64 / 20.0 - 0.5) * 0.3;
            p.push((0.0 + d, 0.0, 0.5, 1.0));
            p.push((10.0 + d, 0.0, -0.5, ratio));
        }
        set(&p)
    }

    #[test]
    fn the_reported_place_moves_only_to_a_clearly_denser_one() {
        let at_a = Pose2::new(0.2, 0.1, 0.5);
        let s = two_places(1.5);
        let best = stats(&s, 0..s.len());
        let p = reported_pose(&best, &s, at_a);
        assert!(p.x.abs() < 0.05 && (p.yaw - 0.5).abs() < 0.01, "{p:?}");
        // Without a place reported before, or once the other holds more than twice the weight.
        let p = densest_place(&s, None).expect("a place");
        assert!((p.x - 10.0).abs() < 0.05, "{p:?}");
        let s = two_places(2.5);
        let p = reported_pose(&stats(&s, 0..s.len()), &s, at_a);
        assert!((p.x - 10.0).abs() < 0.05 && (p.yaw + 0.5).abs() < 0.01, "{p:?}");
    }
}
