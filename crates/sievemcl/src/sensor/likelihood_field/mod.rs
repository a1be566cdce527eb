//! The likelihood field model (Probabilistic Robotics section 6.4, table 6.3; ROS amcl
//! `likelihood_field` and `likelihood_field_prob` with beam skipping).
//!
//! The distance of an end point to the map's obstacles is measured one of two ways
//! ([`FieldDistance`], config key `likelihood_field_distance`): to the obstacle *surface*,
//! signed, sub-cell ([`SurfaceDistanceField`](SurfaceDistanceField), ours, the
//! default), or amcl's and beluga's *cell-centre* distance ([`DistanceField`]), 0 inside
//! obstacles, for parity.
//!
//! **The surface band.** With `s` the signed distance of an end point to the nearest face
//! between obstacle and free cells (negative inside an obstacle), the field's distance is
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
//!   reset), `behind = ∞`: an end point inside an obstacle costs nothing, as in amcl's field,
//!   whose wide basins global localization in a real building needs (with the depth charged,
//!   `robotdata1` settled in a twin corridor 24 m away in every seed). After each update whose
//!   estimate has converged, the model takes the median `s` of the scan's valid end points
//!   within 2 `sigma_hit` of a surface at the estimate (the rest hit what the map lacks),
//!   `b = clamp(−median, 0, 2 sigma_hit)`, into an exponential average (gain 0.1, the first
//!   value as it is); the converged filter weighs with `behind = b`, `front = 0` (`b` as it
//!   was when it last moved by more than an eighth of a cell: each new band builds a term
//!   table).
//!   The rasterised rooms of the simulator give `b` ≈ 0.005 m (a tenth of a cell), Wean Hall
//!   0.05–0.22 m as the robot moves (0.07–0.10 m at the logs' ends, 5 seeds each). The average
//!   is a property of the map as the scans see it, kept across re-initialisations.
//! - `fixed`: `behind = t·h`, `front = t·h/2` with `t = likelihood_field_surface_tolerance`
//!   cells of size `h`, whatever the filter's state (`t = 0`: the plain surface distance).
//!
//! Measured (`docs/config.md`, deviation 8): on the simulator's rooms the default tracks
//! 0.013–0.025 m off, within 0.007 m of the truth along the heading, where amcl's field is
//! 0.18–0.24 m off and 0.08–0.12 m ahead; on Wean Hall it is right on all of `robotdata1`'s
//! scored scans in 10 of 10 seeds (in 8 of 10, with 0.994 and 0.974 in the others, before the
//! random streams changed), median error 0.065–0.074 m (amcl's field: 0.09–0.13 m), 95th
//! percentile 0.24–0.28 m (amcl's field: 0.16–0.23 m).

mod surface;

use std::sync::{Arc, Mutex};

use surface::{
    fill as fill_surface_samples, lattice_step as surface_lattice_step,
    sample_count as surface_sample_count, BEYOND_CAP as SURFACE_BEYOND_CAP,
};
pub use surface::{SurfaceDistanceField, SAMPLES_PER_CELL};

use rayon::prelude::*;

use super::combine::{weigh_blocks, CombineRule, POSE_BLOCK};
use super::entry::ModelEntry;
use super::model::{weigh, ConditionedModel, ObservationModel, UpdateContext};
use super::select::SelectorKind;
use super::{BeamStatus, Combine, LaserScan, CHUNK};
use crate::config::keys_of;
use crate::config::Section;
use crate::error::{Error, Result};
use crate::geometry::{Pose2, PoseSlice};
use crate::map::{DistanceField, OccupancyGrid};
use crate::par::{self, Replicated};

/// How the likelihood field measures the distance `d` of a beam end point to the map's
/// obstacles (config key `likelihood_field_distance`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum FieldDistance {
    /// `surface` (default): `d = |s|` less the surface band ([`SurfaceBand`]), the distance
    /// to the obstacle surface in front of it and the depth behind it, sampled at half the
    /// cell size ([`SurfaceDistanceField`](SurfaceDistanceField): worst-case error
    /// 0.354 × resolution). End points past a wall cost what end points short of it cost.
    #[default]
    Surface,
    /// `cell_centre`: amcl's and beluga's field, from the end point's cell centre to the
    /// nearest obstacle cell centre ([`DistanceField`]); 0 anywhere inside an obstacle, so end
    /// points past a wall surface cost nothing, and a forward-facing scanner pulls the pose
    /// towards the walls it sees. For parity with amcl.
    CellCentre,
}

impl crate::config::NamedEnum for FieldDistance {
    const VARIANTS: &'static [(Self, &'static [&'static str])] =
        &[(FieldDistance::Surface, &["surface"]), (FieldDistance::CellCentre, &["cell_centre"])];
}
crate::impl_config_enum!(FieldDistance);

/// How the surface field's band is set (config key `likelihood_field_surface_band`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum SurfaceBand {
    /// `auto` (default): inside obstacles free until the filter converges, then the band
    /// behind the face measured from the scans at the converged estimate
    /// ([`ObservationModel::observe_estimate`]).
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

fn check_field(p: &LikelihoodFieldParams) -> Result<()> {
    if p.z_hit + p.z_rand <= 0.0 {
        return Err(Error::config("z_hit", "z_hit + z_rand must be > 0"));
    }
    Ok(())
}

crate::params! {
    /// Parameters of the likelihood field (Probabilistic Robotics table 6.3; ROS
    /// `laser_model_type: likelihood_field`). Defaults are nav2's: z_hit 0.5, z_rand 0.5,
    /// sigma_hit 0.2, laser_likelihood_max_dist 2.0. (amcl does not require
    /// `z_hit + z_rand = 1`; neither do we.)
    #[derive(Copy)]
    pub struct LikelihoodFieldParams {
        check = check_field;
        /// Hit weight.
        z_hit: f64 = 0.5 => super::keys::Z_HIT,
        /// Random-reading weight; `z_hit + z_rand > 0`.
        z_rand: f64 = 0.5 => super::keys::Z_RAND,
        /// Std-dev of the hit Gaussian.
        sigma_hit: f64 = 0.2 => super::keys::SIGMA_HIT,
        /// Likelihood field distance truncation: distances to the nearest obstacle are
        /// truncated here, and end points off the map count as this far.
        max_dist: f64 = 2.0 => crate::config::Key::new("laser_likelihood_max_dist")
            .aliases(&["max_dist"]).ros1("2.0").unit("m").above(0.0),
        /// Unknown cells count as obstacles in the distance transform (amcl: false, only
        /// occupied cells do); ours.
        unknown_is_obstacle: bool = false => crate::config::Key::new("unknown_is_obstacle"),
        /// The hit Gaussian carries its normaliser 1/(σ√(2π)) (Thrun table 6.3: true; amcl:
        /// false, see its "should have a normalization" note); ours.
        normalize_gaussian: bool = false => crate::config::Key::new("normalize_gaussian"),
        /// How an end point's distance to the obstacles is measured: `surface` (default, ours)
        /// to the obstacle surface, sub-cell, the depth behind it penalised as the gap in front,
        /// less a band (`likelihood_field_surface_band`); `cell_centre` amcl's cell-centre to
        /// obstacle-centre distance, 0 inside obstacles, for parity with amcl (biased towards
        /// the walls a forward-facing scanner sees).
        distance: FieldDistance = FieldDistance::Surface
            => crate::config::Key::new("likelihood_field_distance").aliases(&["distance"])
                .choices(<FieldDistance as crate::config::NamedEnum>::choices),
        /// The fixed surface band [cells] (ours; `surface` with `likelihood_field_surface_band:
        /// fixed` only): end points up to this many cells behind an obstacle face, or half as
        /// many in front of it, count as on the surface (distance 0), the rest are measured
        /// from the band's edges. 0 is the exact distance to the face, unbiased on rasterised
        /// maps; 1 shifts the estimate there by about a quarter cell.
        surface_tolerance: f64 = 0.0 => crate::config::Key::new("likelihood_field_surface_tolerance")
            .aliases(&["surface_tolerance"]).unit("cells").closed(0.0, 16.0),
        /// How the surface band is set (ours; `surface` only): `auto` (default) measures it
        /// from the scans, `fixed` takes `likelihood_field_surface_tolerance`. With `auto`,
        /// while the filter has not converged, end points inside obstacles cost nothing (as in
        /// amcl's field: the wide basin global localization needs); once it has, the band
        /// behind the face is the median depth of the end points at the converged estimate
        /// (those within 2 `sigma_hit` of a surface), smoothed over the scans: about 0 on a
        /// rasterised map, about a cell on a map built from range data. See the module doc.
        surface_band: SurfaceBand = SurfaceBand::Auto
            => crate::config::Key::new("likelihood_field_surface_band")
                .aliases(&["surface_band"])
                .choices(<SurfaceBand as crate::config::NamedEnum>::choices),
    }
}

impl LikelihoodFieldParams {
    /// Checks every field; errors name the ROS key.
    pub fn validate(&self) -> Result<()> {
        crate::config::Section::validate(self)
    }

    /// The per-beam likelihood of an end point at distance `dist` [m] (already truncated at
    /// `max_dist`) from the nearest obstacle, for a sensor with max range `z_max` [m]:
    /// `z_hit · exp(−dist²/(2σ²)) [/(σ√(2π))] + z_rand / z_max`.
    #[inline]
    pub fn likelihood(&self, dist: f64, z_max: f64) -> f64 {
        let s = self.sigma_hit;
        let mut g = (-(dist * dist) / (2.0 * s * s)).exp();
        if self.normalize_gaussian {
            g *= 0.398_942_280_401_432_7 / s;
        }
        self.z_hit * g + self.z_rand / z_max
    }
}

/// The magnitude of a surface sample at or beyond the field's cap (the low 15 bits).
const FAR_CODE: u16 = 0x7FFF;
/// The bit of a surface code that marks a sample inside an obstacle (`s < 0`).
const INSIDE_BIT: u16 = 0x8000;

/// How the low 15 bits of a surface sample's u16 code encode `|s|` (the high bit is the
/// sign, [`INSIDE_BIT`]).
#[derive(Debug, Clone, Copy)]
enum SurfaceCode {
    /// `|s| = √code · lattice_step` exactly (the transform's integer squared distance), used
    /// when every squared distance below the cap fits below [`FAR_CODE`]: a cap under 45
    /// cells (2.26 m at 0.05 m; the default band's 2.4 m takes the quantised code there).
    Exact { lattice_step: f64 },
    /// `|s| = code · cap / 32767`, rounded: error ≤ `cap / 65534` (37 µm at 2.4 m).
    Quantised,
}

/// The band applied to a surface sample's signed distance `s` (module doc): `d = max(0, −s −
/// behind)` inside an obstacle (0 when `inside_free`), `d = max(0, s − front)` in front.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Band {
    behind: f64,
    front: f64,
    inside_free: bool,
}

impl Band {
    const NONE: Band = Band { behind: 0.0, front: 0.0, inside_free: false };

    #[inline]
    fn apply(&self, mag: f64, inside: bool) -> f64 {
        match (inside, self.inside_free) {
            (true, true) => 0.0,
            (true, false) => (mag - self.behind).max(0.0),
            (false, _) => (mag - self.front).max(0.0),
        }
    }
}

/// The truncated distances of a [`Field`], one per sample.
#[derive(Debug, Clone)]
enum Distances {
    /// `min(EDT, max_dist)` per cell [m] (amcl's field), 4 bytes per cell.
    CellCentre(Vec<f32>),
    /// The signed distance `s` per sub-cell sample as a u16 code: `min(|s|, cap)` in the low
    /// 15 bits ([`FAR_CODE`]: the cap), [`INSIDE_BIT`] for `s < 0`; 2 bytes per sample. The
    /// band is applied when the codes become terms, so one field serves every band.
    Surface { codes: Vec<u16>, code: SurfaceCode },
}

/// Sample geometry and the truncated distances shared by the likelihood field models. A sample
/// is a grid cell (`cell_centre`) or a sub-cell (`surface`); `width`, `height`, `resolution`
/// are the sample grid's, so the kernel is the same for both.
#[derive(Debug, Clone)]
struct Field {
    width: usize,
    height: usize,
    /// Sample spacing [m].
    resolution: f64,
    /// The map's cell size [m].
    cell: f64,
    origin: Pose2,
    /// sin and cos of the origin's yaw (once: the band and the diagnostics look up every beam).
    origin_sin_cos: (f64, f64),
    dist: Distances,
    max_dist: f64,
    /// The largest `|s|` coded [m] (`surface`): `max_dist` plus the widest band, so that a
    /// band never brings a sample beyond the cap below `max_dist`.
    cap: f64,
}

impl Field {
    fn new(
        grid: &OccupancyGrid,
        max_dist: f64,
        unknown_is_obstacle: bool,
        distance: FieldDistance,
        max_band: f64,
    ) -> Result<Self> {
        let (width, height, resolution, dist, cap) = match distance {
            FieldDistance::CellCentre => {
                if grid.width() * grid.height() >= u32::MAX as usize {
                    return Err(Error::map(
                        "data",
                        format!(
                            "a {}×{} grid has too many cells for the likelihood field: at most {}",
                            grid.width(),
                            grid.height(),
                            u32::MAX - 1
                        ),
                    ));
                }
                let df = DistanceField::new(grid, unknown_is_obstacle);
                let cap = max_dist as f32;
                let dist = df.distances().iter().map(|&d| d.min(cap)).collect();
                let dist = Distances::CellCentre(dist);
                (grid.width(), grid.height(), grid.resolution(), dist, max_dist)
            }
            FieldDistance::Surface => {
                let n = surface_sample_count(grid)?;
                let k = SAMPLES_PER_CELL;
                let lattice_step = surface_lattice_step(grid.resolution());
                let far = FAR_CODE as f64;
                let cap = max_dist + max_band;
                // Squared lattice distances below the cap are integers below (cap / step)²; a
                // margin of one keeps them off FAR_CODE whatever the rounding of that bound.
                let code = if (cap / lattice_step).powi(2) < far - 1.0 {
                    SurfaceCode::Exact { lattice_step }
                } else {
                    SurfaceCode::Quantised
                };
                let mut codes = vec![0u16; n];
                fill_surface_samples(grid, unknown_is_obstacle, cap, &mut codes, |d2, inside| {
                    let sign = if inside { INSIDE_BIT } else { 0 };
                    sign | match (d2, code) {
                        (SURFACE_BEYOND_CAP, _) => FAR_CODE,
                        // d2 < (cap / lattice_step)² < 32766: fits, below FAR_CODE.
                        (_, SurfaceCode::Exact { .. }) => d2 as u16,
                        (_, SurfaceCode::Quantised) => {
                            let d = (d2 as f64).sqrt() * lattice_step;
                            (d / cap * far).round().min(far) as u16
                        }
                    }
                });
                (
                    grid.width() * k,
                    grid.height() * k,
                    grid.resolution() / k as f64,
                    Distances::Surface { codes, code },
                    cap,
                )
            }
        };
        Ok(Field {
            width,
            height,
            resolution,
            cell: grid.resolution(),
            origin: grid.origin(),
            origin_sin_cos: grid.origin().yaw.sin_cos(),
            dist,
            max_dist,
            cap,
        })
    }

    /// `|s|` [m] of a surface code, at most the cap.
    #[inline]
    fn magnitude(&self, c: u16, code: SurfaceCode) -> f64 {
        let m = c & FAR_CODE;
        match code {
            _ if m == FAR_CODE => self.cap,
            SurfaceCode::Exact { lattice_step } => (m as f64).sqrt() * lattice_step,
            SurfaceCode::Quantised => m as f64 * (self.cap / FAR_CODE as f64),
        }
    }

    /// The distance `d` [m] a surface code stands for under `band`, truncated at `max_dist`.
    #[inline]
    fn decode(&self, c: u16, code: SurfaceCode, band: Band) -> f64 {
        band.apply(self.magnitude(c, code), c & INSIDE_BIT != 0).min(self.max_dist)
    }

    /// The signed distance `s` [m] of surface sample `i` to the face (negative inside, its
    /// magnitude at most the cap); `None` for `cell_centre`.
    #[inline]
    fn signed(&self, i: usize) -> Option<f64> {
        match &self.dist {
            Distances::CellCentre(_) => None,
            Distances::Surface { codes, code } => {
                let mag = self.magnitude(codes[i], *code);
                Some(if codes[i] & INSIDE_BIT != 0 { -mag } else { mag })
            }
        }
    }

    #[inline]
    fn dist(&self, i: usize, band: Band) -> f64 {
        match &self.dist {
            Distances::CellCentre(d) => d[i] as f64,
            Distances::Surface { codes, code } => self.decode(codes[i], *code, band),
        }
    }

    /// Whether sample `i` is closer than `limit` [m] to an obstacle under `band` (compared in
    /// f32 for `cell_centre`, as before the surface field existed).
    #[inline]
    fn closer_than(&self, i: usize, limit: f64, band: Band) -> bool {
        match &self.dist {
            Distances::CellCentre(d) => d[i] < limit as f32,
            Distances::Surface { codes, code } => self.decode(codes[i], *code, band) < limit,
        }
    }

    /// One f32 term per sample, `term(distance)` under `band`, then `term(max_dist)` for
    /// off-grid end points (the sentinel index `width · height`).
    fn terms(&self, term: impl Fn(f64) -> f32 + Sync, band: Band) -> Vec<f32> {
        // Sized up front: pushing the sentinel onto a full Vec would double a table that can
        // take most of a gigabyte.
        let mut out = Vec::with_capacity(self.width * self.height + 1);
        crate::mem::advise_huge_pages(&mut out);
        match &self.dist {
            Distances::CellCentre(d) => {
                par::extend(&mut out, d.par_iter().map(|&d| term(d as f64)))
            }
            Distances::Surface { codes, code } => {
                // 65536 distinct codes: tabulate the term once, then look it up.
                let lut: Vec<f32> =
                    (0..=u16::MAX).map(|c| term(self.decode(c, *code, band))).collect();
                par::extend(&mut out, codes.par_iter().map(|&c| lut[c as usize]));
            }
        }
        out.push(term(self.max_dist));
        out
    }

    /// Linear sample index of a map-frame point, `None` off the grid.
    #[inline]
    fn cell_of(&self, x: f64, y: f64) -> Option<usize> {
        let (s, c) = self.origin_sin_cos;
        let (dx, dy) = (x - self.origin.x, y - self.origin.y);
        let gx = (c * dx + s * dy) / self.resolution;
        let gy = (-s * dx + c * dy) / self.resolution;
        self.cell_of_grid(gx, gy)
    }

    #[inline(always)]
    fn cell_of_grid(&self, gx: f64, gy: f64) -> Option<usize> {
        // `as usize` truncates toward zero = floor for the non-negative values let through; NaN
        // fails the comparisons and lands off the grid.
        if gx >= 0.0 && gy >= 0.0 {
            let (col, row) = (gx as usize, gy as usize);
            if col < self.width && row < self.height {
                return Some(row * self.width + col);
            }
        }
        None
    }

    fn dist_at(&self, x: f64, y: f64, band: Band) -> f64 {
        self.cell_of(x, y).map_or(self.max_dist, |i| self.dist(i, band))
    }
}

/// Per-beam end points of one scan in the laser frame, in cells (the conditioning phase).
struct Endpoints {
    ex: Vec<f64>,
    ey: Vec<f64>,
}

/// End points in grid units of the valid beams among `beams`.
fn endpoints(scan: &LaserScan, beams: &[usize], resolution: f64) -> Endpoints {
    let status = scan.status();
    let inv = 1.0 / resolution;
    let (ex, ey) = beams
        .iter()
        .filter(|&&k| k < scan.len() && status[k] == BeamStatus::Valid)
        .map(|&k| {
            let (x, y) = scan.endpoint_in_laser(k);
            (x * inv, y * inv)
        })
        .unzip();
    Endpoints { ex, ey }
}

/// The per-scan constants that take a base pose to its laser pose in continuous grid
/// coordinates with one `sin_cos` per particle (the heading's; the mounting yaw and the grid's
/// yaw enter through constant rotations): bench `filter_update_lf_m360`, where the two
/// `sin_cos` of `laser_pose` then `laser_in_grid` were a tenth of an update.
#[derive(Clone, Copy)]
struct BaseToGrid {
    /// `base_from_laser` translation [m].
    bx: f64,
    by: f64,
    /// The grid origin [m] and its yaw's cosine and sine.
    ox: f64,
    oy: f64,
    co: f64,
    so: f64,
    inv_res: f64,
    /// cos and sin of `base_from_laser.yaw − origin.yaw`.
    cd: f64,
    sd: f64,
}

impl BaseToGrid {
    fn new(field: &Field, base_from_laser: Pose2) -> Self {
        let (so, co) = field.origin.yaw.sin_cos();
        let (sd, cd) = (base_from_laser.yaw - field.origin.yaw).sin_cos();
        BaseToGrid {
            bx: base_from_laser.x,
            by: base_from_laser.y,
            ox: field.origin.x,
            oy: field.origin.y,
            co,
            so,
            inv_res: 1.0 / field.resolution,
            cd,
            sd,
        }
    }

    /// `(gx, gy, cos, sin)`: the laser of base pose `i` in grid units and its heading relative
    /// to the grid axes.
    #[inline(always)]
    fn at(&self, poses: PoseSlice<'_>, i: usize) -> (f64, f64, f64, f64) {
        let (s, c) = crate::math::sin_cos(poses.yaw[i]);
        self.at_with(poses, i, s, c)
    }

    /// As [`Self::at`], given the sine `s` and cosine `c` of pose `i`'s yaw.
    #[inline(always)]
    fn at_with(&self, poses: PoseSlice<'_>, i: usize, s: f64, c: f64) -> (f64, f64, f64, f64) {
        let lx = poses.x[i] + c * self.bx - s * self.by;
        let ly = poses.y[i] + s * self.bx + c * self.by;
        let (dx, dy) = (lx - self.ox, ly - self.oy);
        let gx = (self.co * dx + self.so * dy) * self.inv_res;
        let gy = (-self.so * dx + self.co * dy) * self.inv_res;
        (gx, gy, c * self.cd - s * self.sd, s * self.cd + c * self.sd)
    }
}

/// Added to grid coordinates [cells] before truncating to an index: `as i64` truncates toward
/// zero, which is a floor for the shifted (positive) values of any end point less than 2²⁰
/// cells off the grid; farther ones stay off the grid either way. NaN becomes 0 − offset: off.
const GRID_OFFSET: f64 = (1u32 << 20) as f64;

/// A laser pose in shifted grid coordinates: origin `(gx, gy)` [cells] + [`GRID_OFFSET`], and the
/// cosine and sine of its heading relative to the grid axes.
#[derive(Clone, Copy)]
struct GridPose {
    gx: f64,
    gy: f64,
    co: f64,
    si: f64,
}

/// Writes the linear cell index of every end point of `e` seen from `g` into `idx`, or
/// `sentinel` for end points off the grid: the portable definition of the kernel's indexing
/// (branch-free, so that it vectorises; no FMA contraction, so that [`field_sum_avx2`] gives the
/// same indices).
#[inline(always)]
#[allow(clippy::manual_clamp)] // `clamp` would keep NaN; `max(0.0)` maps it to 0 (off the grid).
fn cell_indices_generic(
    e: &Endpoints,
    g: GridPose,
    w: u32,
    h: u32,
    sentinel: u32,
    idx: &mut [u32],
) {
    for ((o, &x), &y) in idx.iter_mut().zip(&e.ex).zip(&e.ey) {
        *o = cell_index(x, y, g, w, h, sentinel);
    }
}

/// The cell index of one end point `(x, y)` [cells, laser frame] seen from `g`, or `sentinel`.
#[inline(always)]
#[allow(clippy::manual_clamp)] // `clamp` would keep NaN; `max(0.0)` maps it to 0 (off the grid).
fn cell_index(x: f64, y: f64, g: GridPose, w: u32, h: u32, sentinel: u32) -> u32 {
    const OFF: i32 = 1 << 20;
    const HIGH: f64 = (1u32 << 30) as f64;
    // Clamped to [0, 2³⁰] (NaN → 0), both far off the grid after the shift back, so the
    // truncating conversion below is in range; the plain saturating `as` does not vectorise.
    let cx = (g.gx + g.co * x - g.si * y).max(0.0).min(HIGH);
    let cy = (g.gy + g.si * x + g.co * y).max(0.0).min(HIGH);
    // SAFETY: cx, cy are finite and in [0, 2³⁰], inside i32's range.
    let (cx, cy): (i32, i32) = unsafe { (cx.to_int_unchecked(), cy.to_int_unchecked()) };
    // The unsigned compare also rejects negative cells.
    let col = cx.wrapping_sub(OFF) as u32;
    let row = cy.wrapping_sub(OFF) as u32;
    if col < w && row < h {
        row * w + col
    } else {
        sentinel
    }
}

/// The eight lanes' sum, in a fixed order.
#[inline(always)]
fn reduce8(s: [f64; 8]) -> f64 {
    ((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7]))
}

/// `Σ_j terms[idx[j]]` in f64, accumulated in eight lanes (`j mod 8`) reduced in a fixed order:
/// the portable definition of the kernel's sum ([`field_sum_avx2`] gives the same bits). Eight
/// partial sums also break the add latency chain (bench `likelihood_field`). Every index must be
/// in bounds.
fn sum_terms_generic(terms: &[f32], idx: &[u32]) -> f64 {
    let mut acc = [0.0f64; 8];
    let mut blocks = idx.chunks_exact(8);
    for b in &mut blocks {
        for (a, &k) in acc.iter_mut().zip(b) {
            *a += terms[k as usize] as f64;
        }
    }
    for (a, &k) in acc.iter_mut().zip(blocks.remainder()) {
        *a += terms[k as usize] as f64;
    }
    reduce8(acc)
}

/// `Σ_j terms[cell(e_j)]` of every end point of `e` seen from `g` (the sentinel's term for end
/// points off the grid, `w·h`): [`cell_indices_generic`] then [`sum_terms_generic`], the
/// portable definition of the block kernel [`field_sums`]. `idx` is scratch of `e`'s length.
#[inline]
fn field_sum_generic(
    e: &Endpoints,
    g: GridPose,
    w: u32,
    h: u32,
    terms: &[f32],
    idx: &mut [u32],
) -> f64 {
    cell_indices_generic(e, g, w, h, w * h, idx);
    sum_terms_generic(terms, idx)
}

/// The laser poses of a block of at most [`POSE_BLOCK`] particles ([`GridPose`]s as a structure
/// of arrays). Entries from `len` on are padding: whatever they hold, the kernel's indices stay
/// in bounds, and their sums are not read.
struct GridPoses {
    gx: [f64; POSE_BLOCK],
    gy: [f64; POSE_BLOCK],
    co: [f64; POSE_BLOCK],
    si: [f64; POSE_BLOCK],
    len: usize,
}

impl GridPoses {
    fn new() -> Self {
        let z = [0.0; POSE_BLOCK];
        GridPoses { gx: z, gy: z, co: z, si: z, len: 0 }
    }

    #[inline(always)]
    fn at(&self, i: usize) -> GridPose {
        GridPose { gx: self.gx[i], gy: self.gy[i], co: self.co[i], si: self.si[i] }
    }

    #[inline(always)]
    fn set(&mut self, i: usize, g: GridPose) {
        (self.gx[i], self.gy[i], self.co[i], self.si[i]) = (g.gx, g.gy, g.co, g.si);
    }
}

/// `out[i] =` [`field_sum_generic`] of every pose `i < g.len` of the block: the same bits, with
/// the index and the term of every end point in bounds (`terms` has `w·h + 1` entries,
/// asserted: a cell of the `w × h` grid or the sentinel `w·h`). On x86_64 with AVX2 the block
/// kernel [`field_sums_avx2`] goes beam by beam over eight poses at a time, so that one gather
/// reads the cells near one beam's end points in neighbouring particles (copies of one parent
/// after resampling): the reads stay in cache where per-pose sums, eight beams at a time,
/// spread over every beam's region of the map. `prefetch` makes it prefetch one beam ahead
/// ([`PREFETCH_OVER_L2`]); no result depends on it. `idx` is scratch for the portable build,
/// of `e`'s length.
#[allow(clippy::too_many_arguments)] // The kernel's inputs, as the portable definition's.
fn field_sums(
    e: &Endpoints,
    g: &GridPoses,
    w: u32,
    h: u32,
    terms: &[f32],
    prefetch: bool,
    idx: &mut [u32],
    out: &mut [f64],
) {
    let sentinel = w * h;
    assert!(terms.len() == sentinel as usize + 1, "term table of {} entries", terms.len());
    assert!(g.len <= POSE_BLOCK && out.len() >= g.len, "a block of {} poses", g.len);
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 is available; `terms` has w·h + 1 entries; g.len <= POSE_BLOCK
            // (asserted above).
            unsafe { field_sums_avx2(e, g, w, h, terms, prefetch, out) };
            return;
        }
    }
    let _ = prefetch;
    for (i, o) in out.iter_mut().enumerate().take(g.len) {
        *o = field_sum_generic(e, g.at(i), w, h, terms, idx);
    }
}

/// # Safety
/// The CPU must support AVX2; `terms.len() == w·h + 1`; `g.len <= POSE_BLOCK`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn field_sums_avx2(
    e: &Endpoints,
    g: &GridPoses,
    w: u32,
    h: u32,
    terms: &[f32],
    prefetch: bool,
    out: &mut [f64],
) {
    use std::arch::x86_64::*;
    const OFF: i32 = 1 << 20;
    const HIGH: f64 = (1u32 << 30) as f64;
    let n = e.ex.len().min(e.ey.len());
    let sentinel = w * h;
    let zero = _mm256_setzero_pd();
    let high = _mm256_set1_pd(HIGH);
    // `OFF <= c < OFF + w` (c in [0, 2³⁰]) is `c > OFF − 1 && OFF + w > c`.
    let lo_bound = _mm256_set1_epi32(OFF - 1);
    let (col_hi, row_hi) = (_mm256_set1_epi32(OFF + w as i32), _mm256_set1_epi32(OFF + h as i32));
    let off = _mm256_set1_epi32(OFF);
    let wv = _mm256_set1_epi32(w as i32);
    let sent = _mm256_set1_epi32(sentinel as i32);
    let groups = g.len.div_ceil(8);
    let (pgx, pgy, pco, psi) = (g.gx.as_ptr(), g.gy.as_ptr(), g.co.as_ptr(), g.si.as_ptr());
    // The cell indices of beam j's end point from poses k..k + 8: as `cell_index`, operation
    // for operation (`(gx + co·x) − si·y`, `(gy + si·x) + co·y`, clamped to [0, 2³⁰] with NaN
    // → 0, truncated; the sentinel off the grid).
    let indices = |j: usize, k: usize| {
        let (x, y) = (_mm256_set1_pd(e.ex[j]), _mm256_set1_pd(e.ey[j]));
        let cells = |k: usize| {
            // SAFETY: k + 4 <= 8 · groups <= POSE_BLOCK, the arrays' length.
            let (gx, gy) = (_mm256_loadu_pd(pgx.add(k)), _mm256_loadu_pd(pgy.add(k)));
            let (co, si) = (_mm256_loadu_pd(pco.add(k)), _mm256_loadu_pd(psi.add(k)));
            let cx = _mm256_sub_pd(_mm256_add_pd(gx, _mm256_mul_pd(co, x)), _mm256_mul_pd(si, y));
            let cy = _mm256_add_pd(_mm256_add_pd(gy, _mm256_mul_pd(si, x)), _mm256_mul_pd(co, y));
            let cx = _mm256_min_pd(_mm256_max_pd(cx, zero), high);
            let cy = _mm256_min_pd(_mm256_max_pd(cy, zero), high);
            (_mm256_cvttpd_epi32(cx), _mm256_cvttpd_epi32(cy))
        };
        let (ax, ay) = cells(k);
        let (bx, by) = cells(k + 4);
        let cx = _mm256_set_m128i(bx, ax);
        let cy = _mm256_set_m128i(by, ay);
        let inside = _mm256_and_si256(
            _mm256_and_si256(_mm256_cmpgt_epi32(cx, lo_bound), _mm256_cmpgt_epi32(col_hi, cx)),
            _mm256_and_si256(_mm256_cmpgt_epi32(cy, lo_bound), _mm256_cmpgt_epi32(row_hi, cy)),
        );
        let index = _mm256_add_epi32(
            _mm256_mullo_epi32(_mm256_sub_epi32(cy, off), wv),
            _mm256_sub_epi32(cx, off),
        );
        _mm256_blendv_epi8(sent, index, inside)
    };
    // Per pose, the eight lanes of `sum_terms_generic` (beam j into lane j mod 8, in order).
    let mut acc = [[0.0f64; POSE_BLOCK]; 8];
    if !prefetch {
        for j in 0..n {
            let lane = acc[j & 7].as_mut_ptr();
            for q in 0..groups {
                let k = 8 * q;
                // SAFETY: every index is a cell of the grid (< w·h) or the sentinel w·h, and
                // `terms` has w·h + 1 entries; k + 8 <= POSE_BLOCK, the lanes' length.
                let v = _mm256_i32gather_ps::<4>(terms.as_ptr(), indices(j, k));
                add_terms(lane.add(k), v);
            }
        }
    } else {
        // One beam ahead: the indices of beam j are computed and their cells prefetched while
        // beam j − 1's are gathered, so that the misses of a table far larger than the cache
        // overlap (the prefetches retire at once; a gather waits for its eight loads).
        let mut ahead = [[0i32; POSE_BLOCK]; 2];
        for j in 0..=n {
            if j < n {
                let buf = ahead[j & 1].as_mut_ptr();
                for q in 0..groups {
                    let k = 8 * q;
                    _mm256_storeu_si256(buf.add(k) as *mut __m256i, indices(j, k));
                    for l in 0..8 {
                        // SAFETY: an index just computed, in bounds as above.
                        let cell = terms.as_ptr().add(*buf.add(k + l) as usize);
                        _mm_prefetch::<_MM_HINT_T0>(cell as *const i8);
                    }
                }
            }
            if j > 0 {
                let (lane, buf) = (acc[(j - 1) & 7].as_mut_ptr(), ahead[(j - 1) & 1].as_ptr());
                for q in 0..groups {
                    let k = 8 * q;
                    let index = _mm256_loadu_si256(buf.add(k) as *const __m256i);
                    // SAFETY: as above.
                    let v = _mm256_i32gather_ps::<4>(terms.as_ptr(), index);
                    add_terms(lane.add(k), v);
                }
            }
        }
    }
    for (i, o) in out.iter_mut().enumerate().take(g.len) {
        *o = reduce8(std::array::from_fn(|l| acc[l][i]));
    }
}

/// `lane[0..8] += v` in f64.
///
/// # Safety
/// AVX2; `lane` valid for eight f64.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn add_terms(lane: *mut f64, v: std::arch::x86_64::__m256) {
    use std::arch::x86_64::*;
    let (lo, hi) = (lane, lane.add(4));
    let vlo = _mm256_cvtps_pd(_mm256_castps256_ps128(v));
    let vhi = _mm256_cvtps_pd(_mm256_extractf128_ps::<1>(v));
    _mm256_storeu_pd(lo, _mm256_add_pd(_mm256_loadu_pd(lo), vlo));
    _mm256_storeu_pd(hi, _mm256_add_pd(_mm256_loadu_pd(hi), vhi));
}

/// The kernel prefetches the cells of one beam ahead when the term table is larger than this
/// many L2 caches (a core's, read from the OS; 1 MiB where it does not say). Measured on the
/// bench's walk (`sievemcl bench`, 5000 × 60, one core, this project's 2 MiB-L2 machine):
/// warehouse's 27 MB table took 0.89–0.92 ms per update without, 0.76 with; willow's 17 MB,
/// the same either way; turtlebot3_world's 2.4 MB, 0.81–0.84 without and 0.90–0.96 with (its
/// table stays in L2, and the prefetches cost instructions).
pub const PREFETCH_OVER_L2: usize = 4;

/// A term table of at most 1/`REPLICATE_MAX_L2` of a core's L2 cache is copied for each helper
/// thread of a filter, made and read by that thread only (`par::Replicated`): a table that small
/// stays in each core's cache, and no core reads lines another one brought in. Measured on
/// this project's 2-core VM (`update_lf_5000x60`, the paper's world, a 173 KiB table): the
/// model's loop on 2 threads took 77–79 ns a particle with copies, 84–98 ns reading one
/// table, at times when the host made sharing cost (at others both 77–80 ns); one thread
/// 74–78 ns. A 4.3 MB table (the same world at 0.01 m) gained nothing from copies.
pub const REPLICATE_MAX_L2: usize = 1;

/// Per-sample combination terms for one `z_max` and one band, cached between scans.
struct TermTable {
    z_max: f64,
    band: Band,
    terms: Arc<Replicated<Vec<f32>>>,
    off_map: f32,
}

/// `surface_band: auto`: end points within this many `sigma_hit` of a surface count towards the
/// measured band (the rest hit something the map lacks); the band is at most this wide.
pub const AUTO_BAND_WINDOW_SIGMAS: f64 = 2.0;
/// `surface_band: auto` keeps the term tables of a converged and of a not yet converged filter
/// both only while together they take at most this many bytes (a map of up to 16 M cells, e.g.
/// 200 × 80 m at 0.05 m); above, the one not in use is dropped and built again when needed
/// (0.1–0.5 s for such a map), so memory stays at one table.
pub const TWO_TABLES_MAX_BYTES: usize = 512 << 20;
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

/// The likelihood field p(z | x, m) (Probabilistic Robotics table 6.3, ROS amcl
/// `likelihood_field`): a valid beam's end point, projected from the laser pose, scores
/// `z_hit · exp(−d²/(2σ²)) + z_rand / z_max` with `d` its distance to the map's obstacles as
/// [`FieldDistance`] says (default: `|s|`, to the obstacle surface in front, the depth behind
/// it, less the band of [`SurfaceBand`]; `cell_centre`: amcl's), truncated at `max_dist` (off
/// the map: `max_dist`). Max-range and invalid readings are skipped, as in amcl and table 6.3.
/// No ray casting.
///
/// The per-sample term (`ln p`, or `p³` for [`Combine::AmclCubicSum`]) is precomputed as f32
/// for the scans' `range_max` and the band (rebuilt when either changes), so the per-(beam,
/// particle) work is one affine transform, one bounds check and one load, for both distances.
/// Memory per grid cell: `cell_centre` 8 bytes (f32 distance, f32 term); `surface` 24 bytes
/// (4 sub-cell samples of a u16 signed distance and an f32 term), 40 with `surface_band: auto`
/// on maps of up to 16 M cells (a second term table: the one for a filter that has not
/// converged, and the one for a filter that has; [`TWO_TABLES_MAX_BYTES`]). A term table that
/// fits in a core's L2 is also copied once for each helper thread that reads it
/// ([`REPLICATE_MAX_L2`]; at most 7 copies of at most the L2's size).
pub struct LikelihoodField {
    params: LikelihoodFieldParams,
    combine: Combine,
    field: Field,
    /// At most one table per `band.inside_free`, all for one `z_max`.
    tables: Mutex<Vec<TermTable>>,
    /// `surface_band: auto`: the measured band behind the face [m] and the band in use,
    /// `None` before the first converged scan.
    measured_band: Mutex<Option<MeasuredBand>>,
    /// [`TWO_TABLES_MAX_BYTES`] (a field so that the tests can lower it).
    two_tables_max_bytes: usize,
}

/// `surface_band: auto`'s state: the smoothed measurement and the band the tables use [m].
#[derive(Debug, Clone, Copy)]
struct MeasuredBand {
    smoothed: f64,
    in_use: f64,
}

impl std::fmt::Debug for LikelihoodField {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LikelihoodField")
            .field("params", &self.params)
            .field("combine", &self.combine)
            .finish_non_exhaustive()
    }
}

/// Locks `m`; a panic elsewhere while holding the lock leaves a value that is complete (the
/// tables and the band are replaced whole), so it is safe to reuse.
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    match m.lock() {
        Ok(g) => g,
        Err(poisoned) => poisoned.into_inner(),
    }
}

impl LikelihoodField {
    /// A validated model for `grid`, measuring distances as `params.distance` says (computes
    /// the distance transform: O(cells)). Errors: invalid parameters ([`Error::Config`]), a grid
    /// too large to index with u32 ([`Error::Map`]).
    pub fn new(
        grid: &OccupancyGrid,
        params: LikelihoodFieldParams,
        combine: Combine,
    ) -> Result<Self> {
        params.validate()?;
        combine.validate()?;
        let max_band = match params.surface_band {
            SurfaceBand::Fixed => params.surface_tolerance * grid.resolution(),
            SurfaceBand::Auto => AUTO_BAND_WINDOW_SIGMAS * params.sigma_hit,
        };
        let field = Field::new(
            grid,
            params.max_dist,
            params.unknown_is_obstacle,
            params.distance,
            max_band,
        )?;
        Ok(LikelihoodField {
            params,
            combine,
            field,
            tables: Mutex::new(Vec::new()),
            measured_band: Mutex::new(None),
            two_tables_max_bytes: TWO_TABLES_MAX_BYTES,
        })
    }

    /// [`new`](Self::new) with `params.distance` set to `distance`.
    pub fn with_distance(
        grid: &OccupancyGrid,
        params: LikelihoodFieldParams,
        distance: FieldDistance,
        combine: Combine,
    ) -> Result<Self> {
        Self::new(grid, LikelihoodFieldParams { distance, ..params }, combine)
    }

    /// How distances are measured.
    pub fn distance(&self) -> FieldDistance {
        self.params.distance
    }

    /// The parameters.
    pub fn params(&self) -> &LikelihoodFieldParams {
        &self.params
    }
    /// The combination rule.
    pub fn combine(&self) -> Combine {
        self.combine
    }

    /// `surface_band: auto`: the band behind the face measured so far [m] (smoothed, before
    /// rounding), `None` before the first converged scan or for another field.
    pub fn measured_band(&self) -> Option<f64> {
        lock(&self.measured_band).map(|b| b.smoothed)
    }

    /// `surface_band: auto`: the band behind the face [m] a converged filter weighs with (the
    /// measured one, within [`AUTO_BAND_HYSTERESIS_CELLS`]); `None` before the first converged
    /// scan (the band is then 0) or for another field.
    pub fn band_in_use(&self) -> Option<f64> {
        lock(&self.measured_band).map(|b| b.in_use)
    }

    /// [`ObservationModel::learnt`]: the band in use, once measured.
    fn learnt_band(&self) -> Vec<(&'static str, f64)> {
        self.band_in_use().map(|b| ("likelihood_field_surface_band_m", b)).into_iter().collect()
    }

    /// The band for a filter that has (`converged`) or has not converged.
    fn band(&self, converged: bool) -> Band {
        let h = self.field.cell;
        match (self.params.distance, self.params.surface_band) {
            (FieldDistance::CellCentre, _) => Band::NONE,
            (FieldDistance::Surface, SurfaceBand::Fixed) => {
                let behind = self.params.surface_tolerance * h;
                Band { behind, front: 0.5 * behind, inside_free: false }
            }
            (FieldDistance::Surface, SurfaceBand::Auto) if !converged => {
                Band { behind: 0.0, front: 0.0, inside_free: true }
            }
            (FieldDistance::Surface, SurfaceBand::Auto) => {
                Band { behind: self.band_in_use().unwrap_or(0.0), front: 0.0, inside_free: false }
            }
        }
    }

    /// The distance `d` [m] the model uses for an end point at the map-frame point `(x, y)`
    /// once the filter has converged, truncated at `max_dist` (`max_dist` off the grid): `|s|`
    /// at the nearest sub-cell sample less the band (`surface`), or from the point's cell
    /// centre to the nearest obstacle cell centre (`cell_centre`).
    pub fn distance_at(&self, x: f64, y: f64) -> f64 {
        self.field.dist_at(x, y, self.band(true))
    }

    /// The signed distance `s` [m] of the map-frame point `(x, y)` to the obstacle surface at
    /// the nearest sub-cell sample (negative inside an obstacle, no band, `|s|` truncated at
    /// `max_dist` plus the widest band); `None` off the grid or for `cell_centre`.
    pub fn signed_distance_at(&self, x: f64, y: f64) -> Option<f64> {
        self.field.cell_of(x, y).and_then(|i| self.field.signed(i))
    }

    /// `p(z_k | x, m)` for every beam of `scan` as a converged filter weighs it (NaN for
    /// max-range and invalid beams, which this model skips).
    pub fn beam_likelihoods(&self, scan: &LaserScan, map_from_base: Pose2) -> Vec<f64> {
        beam_likelihoods(&self.field, &self.params, self.band(true), scan, map_from_base)
    }

    /// `surface_band: auto`: takes the converged estimate's scan into the measured band (the
    /// median of `s` over the valid end points within [`AUTO_BAND_WINDOW_SIGMAS`] `sigma_hit`
    /// of a surface, negated and clamped to `[0, window]`, smoothed with [`AUTO_BAND_GAIN`]).
    fn observe(&self, scan: &LaserScan, map_from_base: Pose2) {
        if (self.params.distance, self.params.surface_band)
            != (FieldDistance::Surface, SurfaceBand::Auto)
        {
            return;
        }
        let window = AUTO_BAND_WINDOW_SIGMAS * self.params.sigma_hit;
        let laser = map_from_base * scan.base_from_laser();
        // Every look-up first, then the choice: a branch on each value looked up would wait
        // for its load, one cache miss after the other.
        // The laser's sine and cosine once, not per beam (the bits of `transform_point`), and
        // the end points as arrays.
        let (sin, cos) = laser.yaw.sin_cos();
        let (ex, ey) = scan.endpoints_in_laser();
        let mut s: Vec<f64> = Vec::with_capacity(scan.len());
        for ((&st, &ex), &ey) in scan.status().iter().zip(ex).zip(ey) {
            if st == BeamStatus::Valid {
                let (x, y) = (laser.x + cos * ex - sin * ey, laser.y + sin * ex + cos * ey);
                s.push(self.signed_distance_at(x, y).unwrap_or(f64::NAN));
            }
        }
        // NaN (off the grid) fails the test.
        s.retain(|v| v.abs() <= window);
        if s.len() < AUTO_BAND_MIN_POINTS {
            return;
        }
        let mid = s.len() / 2;
        let (_, median, _) = s.select_nth_unstable_by(mid, f64::total_cmp);
        let depth = (-*median).clamp(0.0, window);
        let hysteresis = AUTO_BAND_HYSTERESIS_CELLS * self.field.cell;
        let mut band = lock(&self.measured_band);
        *band = Some(match *band {
            None => MeasuredBand { smoothed: depth, in_use: depth },
            Some(b) => {
                let smoothed = b.smoothed + AUTO_BAND_GAIN * (depth - b.smoothed);
                let moved = (smoothed - b.in_use).abs() > hysteresis;
                MeasuredBand { smoothed, in_use: if moved { smoothed } else { b.in_use } }
            }
        });
    }

    /// The term tables held now (at most two).
    pub fn term_tables(&self) -> usize {
        lock(&self.tables).len()
    }

    fn terms(&self, z_max: f64, band: Band) -> (Arc<Replicated<Vec<f32>>>, f32) {
        let mut tables = lock(&self.tables);
        if let Some(t) = tables.iter().find(|t| t.z_max == z_max && t.band == band) {
            return (Arc::clone(&t.terms), t.off_map);
        }
        // Tables for another range_max, or the other table of this kind of band, go first:
        // two tables of a big map may not fit. The other kind's table stays only while both
        // fit in TWO_TABLES_MAX_BYTES.
        let bytes = (self.field.width * self.field.height + 1) * std::mem::size_of::<f32>();
        let keep_other = 2 * bytes <= self.two_tables_max_bytes;
        tables.retain(|t| t.z_max == z_max && t.band.inside_free != band.inside_free && keep_other);
        let term = |d: f64| self.combine.term(self.params.likelihood(d, z_max)) as f32;
        let off_map = term(self.params.max_dist);
        // One term per sample, then the off-map term as a sentinel read by off-grid end points.
        let replicate = bytes <= crate::mem::l2_cache_bytes() / REPLICATE_MAX_L2;
        let terms = Arc::new(Replicated::new(self.field.terms(term, band), replicate));
        tables.push(TermTable { z_max, band, terms: Arc::clone(&terms), off_map });
        (terms, off_map)
    }
}

fn beam_likelihoods(
    field: &Field,
    params: &LikelihoodFieldParams,
    band: Band,
    scan: &LaserScan,
    map_from_base: Pose2,
) -> Vec<f64> {
    let laser = map_from_base * scan.base_from_laser();
    (0..scan.len())
        .map(|k| {
            if scan.status()[k] != BeamStatus::Valid {
                return f64::NAN;
            }
            let (ex, ey) = scan.endpoint_in_laser(k);
            let (x, y) = laser.transform_point(ex, ey);
            params.likelihood(field.dist_at(x, y, band), scan.range_max())
        })
        .collect()
}

/// The likelihood field conditioned on one scan.
struct FieldConditioned<'a> {
    field: &'a Field,
    /// The term table; each helper thread reads its own copy of a small one.
    terms: Arc<Replicated<Vec<f32>>>,
    /// Whether the kernel prefetches: a table of more than [`PREFETCH_OVER_L2`] L2 caches.
    prefetch: bool,
    endpoints: Endpoints,
    used: Vec<usize>,
    base_from_laser: Pose2,
    combine: Combine,
}

impl ConditionedModel for FieldConditioned<'_> {
    fn log_likelihoods(&self, poses: PoseSlice<'_>, out: &mut [f64]) {
        let (field, combine) = (self.field, self.combine);
        let terms: &[f32] = self.terms.get();
        let (w, h) = (field.width as u32, field.height as u32);
        // One index buffer per call (a chunk of particles), none per particle.
        let mut idx = vec![0u32; self.endpoints.ex.len()];
        let to_grid = BaseToGrid::new(field, self.base_from_laser);
        let mut block = GridPoses::new();
        weigh_blocks(poses.yaw, out, combine, |b0, sin, cos, out| {
            for (k, (&s, &c)) in sin.iter().zip(cos).enumerate() {
                let (gx, gy, co, si) = to_grid.at_with(poses, b0 + k, s, c);
                block.set(k, GridPose { gx: gx + GRID_OFFSET, gy: gy + GRID_OFFSET, co, si });
            }
            block.len = out.len();
            field_sums(&self.endpoints, &block, w, h, terms, self.prefetch, &mut idx, out);
            // `start() + Σ` (addition commutes: the per-pose sum's bits).
            for o in out.iter_mut() {
                *o += combine.start();
            }
        });
    }
    fn beams(&self) -> &[usize] {
        &self.used
    }
    fn rays_per_pose(&self) -> u64 {
        0
    }
}

impl LikelihoodField {
    /// Conditions on the valid beams among `beams`, for a filter that has (`converged`) or
    /// has not converged (the band of `surface_band: auto`).
    fn condition_beams<'a>(
        &'a self,
        scan: &LaserScan,
        beams: &[usize],
        converged: bool,
    ) -> FieldConditioned<'a> {
        let (terms, _) = self.terms(scan.range_max(), self.band(converged));
        let status = scan.status();
        let used: Vec<usize> = beams
            .iter()
            .copied()
            .filter(|&k| k < scan.len() && status[k] == BeamStatus::Valid)
            .collect();
        let table_bytes = std::mem::size_of_val(terms.shared().as_slice());
        FieldConditioned {
            field: &self.field,
            prefetch: table_bytes > PREFETCH_OVER_L2 * crate::mem::l2_cache_bytes(),
            terms,
            endpoints: endpoints(scan, &used, self.field.resolution),
            used,
            base_from_laser: scan.base_from_laser(),
            combine: self.combine,
        }
    }
}

impl ObservationModel for LikelihoodField {
    fn condition_reads_poses(&self) -> bool {
        false
    }

    fn condition<'a>(
        &'a self,
        scan: &'a LaserScan,
        beams: &[usize],
        ctx: &UpdateContext<'_>,
    ) -> Box<dyn ConditionedModel + 'a> {
        Box::new(self.condition_beams(scan, beams, ctx.converged))
    }

    fn beam_likelihoods(&self, scan: &LaserScan, map_from_base: Pose2) -> (Vec<f64>, u64) {
        (LikelihoodField::beam_likelihoods(self, scan, map_from_base), 0)
    }

    fn observe_estimate(&self, scan: &LaserScan, map_from_base: Pose2) {
        self.observe(scan, map_from_base);
    }

    fn learnt(&self) -> Vec<(&'static str, f64)> {
        self.learnt_band()
    }
}

crate::params! {
    /// amcl's beam skipping (ROS keys and defaults), used by `likelihood_field_prob`.
    #[derive(Copy)]
    pub struct BeamSkipParams {
        check = crate::config::no_check;
        /// Whether to skip beams that most particles do not explain (only once the filter has
        /// converged, as amcl).
        do_beamskip: bool = false => crate::config::Key::new("do_beamskip").ros1("false"),
        /// An end point this close to an obstacle agrees with the map.
        beam_skip_distance: f64 = 0.5 => crate::config::Key::new("beam_skip_distance")
            .ros1("0.5").unit("m").above(0.0),
        /// Share of particles that must agree with the map to keep a beam.
        beam_skip_threshold: f64 = 0.3 => crate::config::Key::new("beam_skip_threshold")
            .ros1("0.3").closed(0.0, 1.0),
        /// Share of skipped beams at which every beam is used again (the filter has probably
        /// converged to a wrong pose).
        beam_skip_error_threshold: f64 = 0.9
            => crate::config::Key::new("beam_skip_error_threshold").ros1("0.9").closed(0.0, 1.0),
    }
}

/// Parameters of ROS amcl's `likelihood_field_prob` model: the likelihood field and beam
/// skipping.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LikelihoodFieldProbParams {
    /// The likelihood field itself (z_hit, z_rand, sigma_hit, max_dist, …).
    pub field: LikelihoodFieldParams,
    /// Beam skipping.
    pub skip: BeamSkipParams,
}

impl LikelihoodFieldProbParams {
    /// Checks every field (the likelihood field's too); errors name the ROS key.
    pub fn validate(&self) -> Result<()> {
        self.field.validate()?;
        crate::config::Section::validate(&self.skip)
    }
}

/// ROS amcl's `likelihood_field_prob` (`LikelihoodFieldModelProb` in `amcl_laser.cpp`): the
/// likelihood field combined as a product (Σ ln p) with optional beam skipping.
///
/// Beam skipping, when on and the filter has converged: for each selected beam, count the
/// particles whose end point lies on the map within `beam_skip_distance` of an obstacle; keep
/// the beams for which that count over N exceeds `beam_skip_threshold`; if the skipped beams
/// number at least `beam_skip_error_threshold` × (selected beams), keep them all. The kept beams
/// are the same for every particle. Differences from amcl, on purpose: invalid and max-range
/// readings in the selection are never integrated (amcl reads stale buffer entries for them
/// when it falls back to all beams); the selection is the caller's (amcl's own stride is
/// [`BeamSelection::StrideCeil`](super::BeamSelection::StrideCeil)).
pub struct LikelihoodFieldProb {
    params: LikelihoodFieldProbParams,
    lf: LikelihoodField,
}

impl std::fmt::Debug for LikelihoodFieldProb {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LikelihoodFieldProb").field("params", &self.params).finish_non_exhaustive()
    }
}

impl LikelihoodFieldProb {
    /// A validated model for `grid`; `combine` is normally [`Combine::PRODUCT`] (amcl).
    pub fn new(
        grid: &OccupancyGrid,
        params: LikelihoodFieldProbParams,
        combine: Combine,
    ) -> Result<Self> {
        params.validate()?;
        let lf = LikelihoodField::new(grid, params.field, combine)?;
        Ok(LikelihoodFieldProb { params, lf })
    }

    /// [`new`](Self::new) with the field's distance set to `distance` (beam skipping compares
    /// the same distance with `beam_skip_distance`).
    pub fn with_distance(
        grid: &OccupancyGrid,
        params: LikelihoodFieldProbParams,
        distance: FieldDistance,
        combine: Combine,
    ) -> Result<Self> {
        let field = LikelihoodFieldParams { distance, ..params.field };
        Self::new(grid, LikelihoodFieldProbParams { field, ..params }, combine)
    }

    /// The parameters.
    pub fn params(&self) -> &LikelihoodFieldProbParams {
        &self.params
    }

    /// `p(z_k | x, m)` for every beam (NaN for max-range and invalid beams).
    pub fn beam_likelihoods(&self, scan: &LaserScan, map_from_base: Pose2) -> Vec<f64> {
        self.lf.beam_likelihoods(scan, map_from_base)
    }

    /// The beams (a subset of the valid ones in `beams`) that beam skipping integrates for
    /// these particles; all valid beams when beam skipping is off or `converged` is false.
    pub fn integrated_beams(
        &self,
        scan: &LaserScan,
        beams: &[usize],
        poses: PoseSlice<'_>,
        converged: bool,
    ) -> Vec<usize> {
        let status = scan.status();
        let valid: Vec<usize> = beams
            .iter()
            .copied()
            .filter(|&k| k < scan.len() && status[k] == BeamStatus::Valid)
            .collect();
        if !(self.params.skip.do_beamskip && converged) || poses.is_empty() {
            return valid;
        }
        let field = &self.lf.field;
        // Beam skipping runs only in a converged filter: its band.
        let band = self.lf.band(true);
        let e = endpoints(scan, &valid, field.resolution);
        let skip = self.params.skip.beam_skip_distance;
        let to_grid = BaseToGrid::new(field, scan.base_from_laser());
        let n = poses.len();
        let counts: Vec<Vec<u32>> = par::collect((0..n.div_ceil(CHUNK)).into_par_iter().map(|c| {
            let mut cnt = vec![0u32; valid.len()];
            for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                let (gx, gy, co, si) = to_grid.at(poses, i);
                for (j, (&ex, &ey)) in e.ex.iter().zip(&e.ey).enumerate() {
                    let x = gx + co * ex - si * ey;
                    let y = gy + si * ex + co * ey;
                    if let Some(idx) = field.cell_of_grid(x, y) {
                        if field.closer_than(idx, skip, band) {
                            cnt[j] += 1;
                        }
                    }
                }
            }
            cnt
        }));
        let mut total = vec![0u64; valid.len()];
        for c in &counts {
            for (t, &v) in total.iter_mut().zip(c) {
                *t += v as u64;
            }
        }
        // amcl counts the stride slots, invalid ones included, as beams: they are never kept.
        let slots = beams.len();
        let kept: Vec<usize> = valid
            .iter()
            .zip(&total)
            .filter(|(_, &t)| t as f64 / n as f64 > self.params.skip.beam_skip_threshold)
            .map(|(&k, _)| k)
            .collect();
        let skipped = slots - kept.len();
        if skipped as f64 >= slots as f64 * self.params.skip.beam_skip_error_threshold {
            valid
        } else {
            kept
        }
    }

    /// As [`ObservationModel::log_likelihoods`], with amcl's convergence gate: beam skipping
    /// runs only when `do_beamskip` and `converged` (amcl's `set->converged`). Returns 0 (no
    /// ray casts).
    pub fn log_likelihoods_converged(
        &self,
        scan: &LaserScan,
        beams: &[usize],
        poses: PoseSlice<'_>,
        converged: bool,
        out: &mut [f64],
    ) -> u64 {
        let c = self.condition(scan, beams, &UpdateContext { poses, converged });
        weigh(c.as_ref(), poses, out)
    }
}

impl ObservationModel for LikelihoodFieldProb {
    /// Beam skipping reads the particles.
    fn condition_reads_poses(&self) -> bool {
        self.params.skip.do_beamskip
    }

    /// Beam skipping (when `do_beamskip` and `ctx.converged`) decides the beams over
    /// `ctx.poses`, the same beams for every particle.
    fn condition<'a>(
        &'a self,
        scan: &'a LaserScan,
        beams: &[usize],
        ctx: &UpdateContext<'_>,
    ) -> Box<dyn ConditionedModel + 'a> {
        let used = self.integrated_beams(scan, beams, ctx.poses, ctx.converged);
        Box::new(self.lf.condition_beams(scan, &used, ctx.converged))
    }

    fn beam_likelihoods(&self, scan: &LaserScan, map_from_base: Pose2) -> (Vec<f64>, u64) {
        (self.lf.beam_likelihoods(scan, map_from_base), 0)
    }

    fn observe_estimate(&self, scan: &LaserScan, map_from_base: Pose2) {
        self.lf.observe(scan, map_from_base);
    }

    fn learnt(&self) -> Vec<(&'static str, f64)> {
        self.lf.learnt_band()
    }
}

/// The registry entry of the likelihood field (`laser_model_type: likelihood_field`).
pub(crate) const MODEL: ModelEntry = ModelEntry {
    name: "likelihood_field",
    aliases: &[],
    summary: "the likelihood field (Probabilistic Robotics table 6.3), no ray casting",
    sections: &[keys_of::<LikelihoodFieldParams>],
    auto_combine: CombineRule::Amcl,
    stride: SelectorKind::Stride,
    needs_caster: false,
    check: |v| LikelihoodFieldParams::from_values(v).map(|_| ()),
    build: |ctx| {
        let params = LikelihoodFieldParams::from_values(ctx.values)?;
        Ok(Arc::new(LikelihoodField::new(ctx.grid, params, ctx.combine)?))
    },
};

/// The registry entry of amcl's `likelihood_field_prob` (product, beam skipping).
pub(crate) const PROB_MODEL: ModelEntry = ModelEntry {
    name: "likelihood_field_prob",
    aliases: &[],
    summary: "amcl's likelihood field as a product, with beam skipping",
    sections: &[keys_of::<LikelihoodFieldParams>, keys_of::<BeamSkipParams>],
    auto_combine: CombineRule::Product,
    stride: SelectorKind::StrideCeil,
    needs_caster: false,
    check: |v| {
        LikelihoodFieldParams::from_values(v)?;
        BeamSkipParams::from_values(v).map(|_| ())
    },
    build: |ctx| {
        let params = LikelihoodFieldProbParams {
            field: LikelihoodFieldParams::from_values(ctx.values)?,
            skip: BeamSkipParams::from_values(ctx.values)?,
        };
        Ok(Arc::new(LikelihoodFieldProb::new(ctx.grid, params, ctx.combine)?))
    },
};

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn surface_codes_decode_to_the_surface_field() {
        use super::surface::SurfaceDistanceField;
        let mut r = lcg(11);
        let (w, h) = (60, 45);
        let data: Vec<i8> = (0..w * h)
            .map(|_| match r() {
                u if u < 0.05 => 100,
                u if u < 0.07 => -1,
                _ => 0,
            })
            .collect();
        // The cap is max_dist plus the widest band. 0.05 m, fixed band: 2 m or 2.05 m is 160
        // or 164 lattice steps, 164² < 32766: exact codes. 0.004 m, or the auto band's 2.4 m:
        // quantised codes, within cap / 65534.
        let q = |cap: f64| cap / 65534.0 + 1e-6;
        for (res, mode, band, tol) in [
            (0.05, SurfaceBand::Fixed, 0.0, 1e-6),
            (0.004, SurfaceBand::Fixed, 0.0, q(2.0)),
            (0.05, SurfaceBand::Fixed, 1.0, 1e-6),
            (0.05, SurfaceBand::Auto, 0.0, q(2.4)),
        ] {
            let grid =
                OccupancyGrid::new(w, h, res, Pose2::new(-1.0, 0.5, 0.3), data.clone()).unwrap();
            let params = LikelihoodFieldParams {
                distance: FieldDistance::Surface,
                surface_band: mode,
                surface_tolerance: band,
                ..LikelihoodFieldParams::default()
            };
            let lf = LikelihoodField::new(&grid, params, Combine::PRODUCT).unwrap();
            let sdf = SurfaceDistanceField::new(&grid, false, params.max_dist + res).unwrap();
            let mut near = 0;
            for _ in 0..5000 {
                // Points over and around the map (rotated origin).
                let (gx, gy) = (r() * 1.2 - 0.1, r() * 1.2 - 0.1);
                let (x, y) = grid.grid_to_world(gx * w as f64, gy * h as f64);
                let got = lf.distance_at(x, y);
                // The band: `band` cells behind the face (s < 0), half as many in front.
                let want = sdf.at(x, y).map_or(params.max_dist, |s| {
                    let edge = if s < 0.0 { band * res } else { 0.5 * band * res };
                    (s.abs() as f64 - edge).max(0.0).min(params.max_dist)
                });
                assert!((got - want).abs() <= tol, "res {res} ({x}, {y}): {got} vs {want}");
                // The signed distance, no band, up to max_dist.
                match (lf.signed_distance_at(x, y), sdf.at(x, y)) {
                    (Some(got), Some(want)) if (want.abs() as f64) < params.max_dist => {
                        assert!((got - want as f64).abs() <= tol, "s at ({x}, {y}): {got} {want}")
                    }
                    (got, want) => assert_eq!(got.is_some(), want.is_some(), "({x}, {y})"),
                }
                near += usize::from(want < 0.5);
            }
            assert!(near > 100, "too few points near obstacles: {near}");
        }
    }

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
        let c = lf.condition(scan, &beams, &UpdateContext { poses, converged });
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

    /// Random terms for a `w × h` grid and its sentinel.
    fn random_terms(r: &mut impl FnMut() -> f64, w: u32, h: u32) -> Vec<f32> {
        (0..=w * h).map(|_| (r() * 20.0 - 10.0) as f32).collect()
    }

    /// `len` end points around and beyond a grid of up to 40 × 30 cells, with NaN, −0.5 (floor
    /// −1: off the grid, where truncation alone would say 0) and `far` among them; y on whole
    /// cells (exact cell edges) when `edges`.
    fn random_endpoints(
        r: &mut impl FnMut() -> f64,
        len: usize,
        edges: bool,
        far: f64,
    ) -> Endpoints {
        let mut ex: Vec<f64> = (0..len).map(|_| r() * 80.0 - 20.0).collect();
        let ey: Vec<f64> = (0..len)
            .map(|_| r() * 60.0 - 20.0)
            .map(|y| if edges { y.round() } else { y })
            .collect();
        if len > 3 {
            ex[1] = f64::NAN;
            ex[2] = -0.5;
            ex[3] = far;
        }
        Endpoints { ex, ey }
    }

    #[test]
    fn dispatched_kernels_match_portable_ones_bit_for_bit() {
        let mut r = lcg(5);
        let (w, h) = (37u32, 23u32);
        let sentinel = w * h;
        let terms = random_terms(&mut r, w, h);
        for len in [0usize, 1, 7, 8, 9, 360, 1081] {
            let e = random_endpoints(&mut r, len, true, 1e300);
            for trial in 0..40 {
                // Axis-aligned poses (against floor-based indexing below), then rotated ones.
                let (si, co) = if trial < 20 { (0.0, 1.0) } else { (r() * 7.0).sin_cos() };
                let g =
                    GridPose { gx: r() * 40.0 + GRID_OFFSET, gy: r() * 25.0 + GRID_OFFSET, co, si };
                let mut a = vec![0u32; len];
                cell_indices_generic(&e, g, w, h, sentinel, &mut a);
                let want = sum_terms_generic(&terms, &a).to_bits();
                // The dispatched block kernel on a block of this one pose.
                let mut block = GridPoses::new();
                block.set(0, g);
                block.len = 1;
                for prefetch in [false, true] {
                    let (mut out, mut scratch) = ([0.0], vec![0u32; len]);
                    field_sums(&e, &block, w, h, &terms, prefetch, &mut scratch, &mut out);
                    assert_eq!(out[0].to_bits(), want, "{len} end points, trial {trial}");
                }
                if trial >= 20 {
                    continue;
                }
                // Against floor-based indexing.
                for (j, &k) in a.iter().enumerate() {
                    let x = (g.gx - GRID_OFFSET) + e.ex[j];
                    let y = (g.gy - GRID_OFFSET) + e.ey[j];
                    let (c, rr) = (x.floor(), y.floor());
                    let want = if c >= 0.0 && rr >= 0.0 && c < w as f64 && rr < h as f64 {
                        rr as u32 * w + c as u32
                    } else {
                        sentinel
                    };
                    assert_eq!(k, want, "x {x} y {y}");
                }
            }
        }
    }

    #[test]
    fn block_kernel_matches_the_per_pose_sums_bit_for_bit() {
        let mut r = lcg(6);
        let (w, h) = (41u32, 29u32);
        let terms = random_terms(&mut r, w, h);
        for len in [0usize, 1, 7, 8, 9, 60, 361] {
            let e = random_endpoints(&mut r, len, false, -1e300);
            for poses in [0usize, 1, 3, 8, 13, 63, POSE_BLOCK] {
                let mut block = GridPoses::new();
                // Padding left by an earlier block: anything, NaN included, must be harmless.
                for v in block.gx.iter_mut() {
                    *v = if r() < 0.1 { f64::NAN } else { r() * 1e9 };
                }
                for i in 0..poses {
                    let (si, co) = if i % 4 == 0 { (0.0, 1.0) } else { (r() * 7.0).sin_cos() };
                    let g = GridPose {
                        gx: r() * 50.0 - 5.0 + GRID_OFFSET,
                        gy: if i == 5 { f64::INFINITY } else { r() * 35.0 - 5.0 + GRID_OFFSET },
                        co,
                        si,
                    };
                    block.set(i, g);
                }
                block.len = poses;
                let mut idx = vec![0u32; len];
                let want: Vec<u64> = (0..poses)
                    .map(|i| field_sum_generic(&e, block.at(i), w, h, &terms, &mut idx).to_bits())
                    .collect();
                for prefetch in [false, true] {
                    let mut out = vec![7.0; POSE_BLOCK];
                    field_sums(&e, &block, w, h, &terms, prefetch, &mut idx, &mut out);
                    let got: Vec<u64> = out[..poses].iter().map(|v| v.to_bits()).collect();
                    assert_eq!(got, want, "{len} end points, {poses} poses, {prefetch}");
                    assert!(out[poses..].iter().all(|&v| v == 7.0), "wrote past the block");
                    #[cfg(target_arch = "x86_64")]
                    if std::arch::is_x86_feature_detected!("avx2") {
                        let mut out = vec![7.0; POSE_BLOCK];
                        // SAFETY: AVX2 is available; `terms` has w·h + 1 entries; a block.
                        unsafe { field_sums_avx2(&e, &block, w, h, &terms, prefetch, &mut out) };
                        let got: Vec<u64> = out[..poses].iter().map(|v| v.to_bits()).collect();
                        assert_eq!(got, want, "AVX2, {len} end points, {poses} poses");
                    }
                }
            }
        }
    }
}
