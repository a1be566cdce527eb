//! `auto`: the fastest ray casting method that fits the memory budget and whose error bound
//! holds for the map and the laser's range.
//!
//! # The rule
//!
//! Every method has a documented worst-case **displacement** of the ray it casts from the true
//! ray, in cells, over the ranges up to `r` (`r` = `max_range` in cells, capped at the grid
//! diagonal: no ray from the grid hits anything farther):
//!
//! | method | displacement [cells] | from |
//! |---|---|---|
//! | `exact`, `raymarch` | 0 | exact by construction |
//! | `bresenham` | √2 | the line joins the origin cell's centre to the end cell's centre (√2/2 each) |
//! | `lut` | √2/2 + r·sin(π/bins) | origin snapped to the cell centre, heading to the bin centre |
//! | `cddt`, `pcddt` | ½ + r·sin(π/bins) | origin moved across the ray to the lane centre, heading to the bin centre |
//!
//! On a surface hit at incidence up to 45°, a displacement of `e` cells changes the range by at
//! most about `e` cells. A method is **admissible** when its displacement is at most
//! [`AutoRule::max_error_cells`], by default **√2 cells: Bresenham's bound, the error of amcl's
//! own ray casting** (`map_calc_range`). So `auto` never trades accuracy below what amcl
//! accepts at every range, on any map: the rule scales with the map's resolution (cells) and
//! the laser's range, and holds no constant fitted to a map.
//!
//! For the discretised methods the displacement falls with the number of heading bins, so
//! `auto` gives each the fewest bins that make it admissible (at least
//! [`RayCastConfig::theta_bins`]; even for the CDDTs, whose opposite bins share lanes), then
//! predicts its memory with those bins — exactly for the LUT ([`LutCaster::memory_bytes_for`]), by
//! the proven upper bound for the CDDTs ([`CddtCaster::predicted_bytes`]), the mask and the
//! distance field for the others — and rejects it when that exceeds
//! [`RayCastConfig::memory_budget_bytes`]. It picks the first admissible method that fits, in
//! the order of [`RANKING`]; `exact` (one byte per cell) is the last resort.
//!
//! For example, at 12 m on `willow-full-0.05` (0.05 m: `r` = 240 cells) the LUT needs 1067
//! bins (2.1 KB per free cell, 1077 MiB: over the default 1 GiB budget) and the CDDTs 826
//! (bound 236 MiB): `auto` picks `pcddt`. On the warehouse (0.03 m: 400 cells) the LUT would
//! need 1778 bins (4.8 GiB) and the CDDTs 1376 (bound 76 MiB). With the default 360 bins both
//! tables fit, but are off by up to 2.8 (willow) and 4.2 (warehouse) cells at 12 m.
//!
//! # The ranking
//!
//! [`RANKING`] is fastest first by the geometric mean over three maps of the criterion
//! medians of `benches/raycast.rs` — ns per ray, particle-major (the beam model's order), one
//! core, 2000 poses × 100 beams from free cells, `max_range` 20 m, 360 bins — measured
//! 2026-12-14 on the shared 2-core machine at load 3–6 (`docs/benchmarks/raycast.md`):
//!
//! | method | room (400×400, 0.05 m) | willow (0.05 m) | warehouse (0.03 m) | geometric mean |
//! |---|---|---|---|---|
//! | `lut` | 5.1 | 7.5 | 10.3 | 7.3 |
//! | `pcddt` | 39.6 | 199.8 | 89.2 | 89 |
//! | `cddt` | 41.5 | 200.9 | 83.9 | 89 |
//! | `bresenham` | 304.9 | 200.1 | 866.7 | 375 |
//! | `raymarch` | 258.9 | 319.6 | 907.2 | 422 |
//! | `exact` | 559.1 | 260.4 | 1150.0 | 551 |
//!
//! The order is not the same on every map: the CDDTs' cost is a few cache misses into a table
//! of tens of MiB, the traversals' a step per cell, so on willow (short rays, 38.5 cells on
//! average, and 33 intervals per lane from its streaks of free cells through unknown space)
//! `bresenham` ties with them, while on the room and the warehouse (150–190 cells per ray)
//! they are 7–10× faster. `pcddt` goes before `cddt`: the same queries on at most the same
//! intervals (a tie on these maps, where amcl's policy leaves nothing to prune).

use std::f64::consts::{PI, SQRT_2};

use super::mask::check_max_range;
use super::registry::{self, CasterEntry, RANKING};
use super::{Bins, RayCastConfig, RayCastMethod};
use crate::error::{Error, Result};
use crate::map::OccupancyGrid;

/// Most heading bins `auto` considers (more are refused as needing too many).
const MAX_AUTO_BINS: usize = 1 << 16;

/// The accuracy rule of `auto` (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AutoRule {
    /// Largest admissible displacement of the cast ray from the true one [cells], finite and
    /// > 0. Default √2 (amcl's Bresenham bound).
    pub max_error_cells: f64,
}

impl AutoRule {
    /// The default bound [cells]: √2, Bresenham's.
    pub const DEFAULT_MAX_ERROR_CELLS: f64 = SQRT_2;
}

impl Default for AutoRule {
    fn default() -> Self {
        AutoRule { max_error_cells: Self::DEFAULT_MAX_ERROR_CELLS }
    }
}

/// What `auto` picked ([`choose`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The method (concrete).
    pub method: RayCastMethod,
    /// Heading bins to build it with (the configured `theta_bins` for non-table methods).
    pub theta_bins: usize,
    /// Its predicted memory [bytes] (exact for the LUT, an upper bound for the CDDTs).
    pub predicted_bytes: u64,
    /// The rule, the rejected candidates and why, and the pick.
    pub reason: String,
}

/// The documented displacement bound [cells] of `method` with `theta_bins` bins over ranges
/// up to `range_cells` (module docs; each method's [`Method::error_bound_cells`]; `Auto` has
/// none and returns infinity).
///
/// [`Method::error_bound_cells`]: super::Method::error_bound_cells
pub fn error_bound_cells(method: RayCastMethod, theta_bins: usize, range_cells: f64) -> f64 {
    registry::entry(method)
        .map_or(f64::INFINITY, |e| (e.error_bound_cells)(theta_bins, range_cells))
}

/// The fewest bins, at least `min_bins` (even when the method wants them even), that make the
/// table method `e` admissible, or `None` when none do.
fn bins_for(e: &CasterEntry, range_cells: f64, max_error: f64, min_bins: usize) -> Option<usize> {
    let even = e.bins == Bins::Even;
    // The origin displacement part of its bound.
    let slack = max_error - (e.error_bound_cells)(usize::MAX, 0.0);
    if slack <= 0.0 {
        return None;
    }
    let ratio = slack / range_cells;
    let guess = if ratio >= 1.0 { 1.0 } else { (PI / ratio.asin()).ceil() };
    if guess > MAX_AUTO_BINS as f64 {
        return None;
    }
    let mut bins = (guess as usize).max(min_bins);
    if even && bins % 2 == 1 {
        bins += 1;
    }
    // Rounding of asin: step up until the bound holds.
    while (e.error_bound_cells)(bins, range_cells) > max_error {
        bins += if even { 2 } else { 1 };
        if bins > MAX_AUTO_BINS {
            return None;
        }
    }
    Some(bins)
}

fn mib(bytes: u64) -> String {
    format!("{:.1} MiB", bytes as f64 / (1u64 << 20) as f64)
}

/// Picks the method `auto` builds on `grid` for `config` (whose `method` is ignored) under
/// `rule` (module docs). Errors: [`Error::Config`] on `max_range`, `theta_bins` or
/// `max_error_cells`.
pub fn choose(grid: &OccupancyGrid, config: &RayCastConfig, rule: &AutoRule) -> Result<Plan> {
    check_max_range(config.max_range)?;
    config.check_theta_bins()?;
    let tau = rule.max_error_cells;
    if !(tau.is_finite() && tau > 0.0) {
        return Err(Error::config("max_error_cells", format!("must be finite and > 0, got {tau}")));
    }
    let (w, h) = (grid.width() as f64, grid.height() as f64);
    let range_cells = (config.max_range / grid.resolution()).min((w * w + h * h).sqrt());
    let budget = config.memory_budget_bytes;
    let mut notes = vec![format!(
        "auto (error ≤ {tau:.2} cells up to {:.3} m = {range_cells:.0} cells, budget {})",
        config.max_range,
        mib(budget)
    )];
    for &method in RANKING {
        let Some(e) = registry::entry(method) else { continue };
        let bins = if method.is_precomputed() {
            match bins_for(e, range_cells, tau, config.theta_bins) {
                Some(b) => b,
                None => {
                    notes.push(format!("{method} rejected (no bin count meets the bound)"));
                    continue;
                }
            }
        } else {
            let error = (e.error_bound_cells)(0, range_cells);
            if error > tau {
                notes.push(format!("{method} rejected (error {error:.2} cells)"));
                continue;
            }
            config.theta_bins
        };
        if let Some(why) = (e.refuse_range)(range_cells) {
            notes.push(format!("{method} rejected ({why})"));
            continue;
        }
        let bytes = (e.predicted_bytes)(grid, config.policy, bins).unwrap_or(u64::MAX);
        let binned =
            if method.is_precomputed() { format!("{bins} θ bins, ") } else { String::new() };
        // The last of the ranking is the last resort (exact: one byte per cell).
        if bytes > budget && Some(&method) != RANKING.last() {
            notes.push(format!("{method} rejected ({binned}{} predicted)", mib(bytes)));
            continue;
        }
        notes.push(format!("picked {method} ({binned}{} predicted)", mib(bytes)));
        return Ok(Plan {
            method,
            theta_bins: bins,
            predicted_bytes: bytes,
            reason: notes.join("; "),
        });
    }
    // Unreachable: exact is always admissible and accepted last.
    Err(Error::config("method", "auto found no method (a bug)"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn e(method: RayCastMethod) -> &'static CasterEntry {
        registry::entry(method).unwrap()
    }

    #[test]
    fn bins_for_meets_the_bound_with_the_fewest_bins() {
        for (method, r) in [
            (RayCastMethod::Lut, 240.0),
            (RayCastMethod::Cddt, 240.0),
            (RayCastMethod::Pcddt, 400.0),
            (RayCastMethod::Lut, 3.0),
        ] {
            let b = bins_for(e(method), r, SQRT_2, 1).unwrap();
            assert!(error_bound_cells(method, b, r) <= SQRT_2, "{method} {r}");
            let step = if method == RayCastMethod::Lut { 1 } else { 2 };
            if b > step {
                assert!(error_bound_cells(method, b - step, r) > SQRT_2, "{method} {r}: {b}");
            }
        }
        // 12 m at 0.05 m: the figures quoted in the module docs.
        assert_eq!(bins_for(e(RayCastMethod::Lut), 240.0, SQRT_2, 360), Some(1067));
        assert_eq!(bins_for(e(RayCastMethod::Cddt), 240.0, SQRT_2, 360), Some(826));
        // The configured bins are a floor; a bound below the origin shift admits nothing.
        assert_eq!(bins_for(e(RayCastMethod::Cddt), 1.0, SQRT_2, 360), Some(360));
        assert_eq!(bins_for(e(RayCastMethod::Lut), 10.0, 0.7, 1), None);
        assert!(bins_for(e(RayCastMethod::Cddt), 1e9, SQRT_2, 1).is_none());
    }
}
