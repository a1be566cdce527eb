//! The likelihood field model (Probabilistic Robotics section 6.4, table 6.3; ROS amcl
//! `likelihood_field` and `likelihood_field_prob` with beam skipping).
//!
//! The distance of an end point to the map's obstacles is measured one of two ways
//! ([`FieldDistance`], config key `likelihood_field_distance`): to the obstacle *surface*,
//! signed, sub-cell ([`SurfaceDistanceField`](crate::map::SurfaceDistanceField), ours), or
//! amcl's and beluga's *cell-centre* distance ([`DistanceField`]), 0 inside obstacles (the
//! default). Neither suits every map: on the simulator's rasterised rooms amcl's field tracks
//! 0.18–0.24 m off, 0.08–0.12 m ahead of the truth, and the surface field 0.012–0.020 m, within
//! 0.005 m of it along the heading; on the Wean Hall
//! map, built from range data, the surface field settles 24 m off on `robotdata3` in every
//! seed (band of one cell) where amcl's field agrees across seeds (`docs/config.md`,
//! deviation 8).
//!
//! The surface distance can carry a band (`likelihood_field_surface_tolerance`, `t` cells of
//! size `h`, default 0): with `s` the signed distance to the face (negative inside an obstacle),
//! `d = max(0, −s − t·h)` behind the face and `d = max(0, s − t·h/2)` in front of it. A grid
//! places a surface only to within a cell: a map built from range data marks the cell a beam
//! ended in, so the surface lies anywhere up to a cell behind the face; a rasterised plan marks
//! the cells whose centres are inside, so it lies within half a cell of the face. On the Wean
//! Hall map (built from range data; 83 % of the end points at the reference poses of
//! `robotdata1` lie in occupied cells, median depth 1.3 cells) a band of one cell takes global
//! localization on `robotdata1` with the sieve from 0 to 0.96–1.00 of the scans right, but
//! `robotdata3` still goes wrong; on the simulator's rooms it shifts the estimate about a quarter cell
//! ahead.

use std::sync::{Arc, Mutex};

use rayon::prelude::*;

use super::combine::CombineRule;
use super::entry::ModelEntry;
use super::model::{weigh, ConditionedModel, ObservationModel, UpdateContext};
use super::select::SelectorKind;
use super::{BeamStatus, Combine, LaserScan, CHUNK};
use crate::config::keys_of;
use crate::config::Section;
use crate::error::{Error, Result};
use crate::geometry::{Pose2, PoseSlice};
use crate::map::{
    fill_surface_samples, surface_lattice_step, surface_sample_count, DistanceField, OccupancyGrid,
    SAMPLES_PER_CELL, SURFACE_BEYOND_CAP,
};

/// How the likelihood field measures the distance `d` of a beam end point to the map's
/// obstacles (config key `likelihood_field_distance`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum FieldDistance {
    /// `surface`: `d = |s|` less the surface band, the distance to the obstacle surface in
    /// front of it and the depth behind it, sampled at half the cell size
    /// ([`SurfaceDistanceField`](crate::map::SurfaceDistanceField): worst-case error
    /// 0.354 × resolution). End points past a wall cost what end points short of it cost. For
    /// maps rasterised from geometry (plans, the simulator's worlds), where amcl's field pulls
    /// the pose towards the walls the scanner faces.
    Surface,
    /// `cell_centre` (default): amcl's and beluga's field, from the end point's cell centre to
    /// the nearest obstacle cell centre ([`DistanceField`]); 0 anywhere inside an obstacle, so
    /// end points past a wall surface cost nothing. Maps built from range data hold most end
    /// points inside their occupied cells, where this costs nothing and `surface` costs the
    /// depth.
    #[default]
    CellCentre,
}

impl crate::config::NamedEnum for FieldDistance {
    const VARIANTS: &'static [(Self, &'static [&'static str])] =
        &[(FieldDistance::Surface, &["surface"]), (FieldDistance::CellCentre, &["cell_centre"])];
}
crate::impl_config_enum!(FieldDistance);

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
        /// How an end point's distance to the obstacles is measured: `cell_centre` (default)
        /// amcl's cell-centre to obstacle-centre distance, 0 inside obstacles, right for maps
        /// built from range data but biased towards the walls the scanner faces on rasterised
        /// ones; `surface` (ours) to the obstacle surface, sub-cell, the depth behind it
        /// penalised as the gap in front, for maps rasterised from geometry (plans, the
        /// simulator's worlds).
        distance: FieldDistance = FieldDistance::CellCentre
            => crate::config::Key::new("likelihood_field_distance").aliases(&["distance"])
                .choices(<FieldDistance as crate::config::NamedEnum>::choices),
        /// The surface band [cells] (ours; `surface` only): end points up to this many cells
        /// behind an obstacle face, or half as many in front of it, count as on the surface
        /// (distance 0), the rest are measured from the band's edges. A map places a surface
        /// only to within its cells: a map built from range data marks the cell a beam ended
        /// in (the surface anywhere in it, behind the face), a rasterised plan marks the cells
        /// whose centres are inside (the surface within half a cell of the face). 0 (default)
        /// is the exact distance to the face, unbiased on rasterised maps; 1 shifts the
        /// estimate there by about a quarter cell.
        surface_tolerance: f64 = 0.0 => crate::config::Key::new("likelihood_field_surface_tolerance")
            .aliases(&["surface_tolerance"]).unit("cells").closed(0.0, 16.0),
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

/// The code of a surface sample at or beyond `max_dist`.
const FAR_CODE: u16 = u16::MAX;

/// How a surface sample's u16 code encodes its distance.
#[derive(Debug, Clone, Copy)]
enum SurfaceCode {
    /// `d = √code · lattice_step` exactly (the transform's integer squared distance), used
    /// when every squared distance below `max_dist` fits below [`FAR_CODE`]: `max_dist` under
    /// 64 cells (3.2 m at 0.05 m).
    Exact { lattice_step: f64 },
    /// `d = code · max_dist / 65535`, rounded: error ≤ `max_dist / 131070` (15 µm at 2 m).
    Quantised,
}

/// The truncated distances of a [`Field`], one per sample.
#[derive(Debug, Clone)]
enum Distances {
    /// `min(EDT, max_dist)` per cell [m] (amcl's field), 4 bytes per cell.
    CellCentre(Vec<f32>),
    /// `min(|s|, max_dist)` per sub-cell sample as a u16 code ([`FAR_CODE`]: `max_dist`),
    /// 2 bytes per sample.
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
    origin: Pose2,
    dist: Distances,
    max_dist: f64,
}

impl Field {
    fn new(
        grid: &OccupancyGrid,
        max_dist: f64,
        unknown_is_obstacle: bool,
        distance: FieldDistance,
        surface_tolerance: f64,
    ) -> Result<Self> {
        let (width, height, resolution, dist) = match distance {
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
                (grid.width(), grid.height(), grid.resolution(), Distances::CellCentre(dist))
            }
            FieldDistance::Surface => {
                let n = surface_sample_count(grid)?;
                let k = SAMPLES_PER_CELL;
                let lattice_step = surface_lattice_step(grid.resolution());
                let far = FAR_CODE as f64;
                // The band around the obstacle face in which the map cannot place the surface
                // (module doc): `t` cells behind the face, `t/2` in front of it.
                let behind = surface_tolerance * grid.resolution();
                let front = 0.5 * behind;
                // Squared lattice distances below the cap are integers below (cap / step)²; a
                // margin of one keeps them off FAR_CODE whatever the rounding of that bound.
                let code = if behind == 0.0 && (max_dist / lattice_step).powi(2) < far - 1.0 {
                    SurfaceCode::Exact { lattice_step }
                } else {
                    SurfaceCode::Quantised
                };
                let mut codes = vec![0u16; n];
                let cap = max_dist + behind;
                fill_surface_samples(grid, unknown_is_obstacle, cap, &mut codes, |d2, inside| {
                    match (d2, code) {
                        (SURFACE_BEYOND_CAP, _) => FAR_CODE,
                        // d2 < (max_dist / lattice_step)² < 65534: fits, below FAR_CODE.
                        (_, SurfaceCode::Exact { .. }) => d2 as u16,
                        (_, SurfaceCode::Quantised) => {
                            let band = if inside { behind } else { front };
                            let d = ((d2 as f64).sqrt() * lattice_step - band).max(0.0);
                            (d / max_dist * far).round().min(far) as u16
                        }
                    }
                });
                (
                    grid.width() * k,
                    grid.height() * k,
                    grid.resolution() / k as f64,
                    Distances::Surface { codes, code },
                )
            }
        };
        Ok(Field { width, height, resolution, origin: grid.origin(), dist, max_dist })
    }

    /// The distance [m] a surface code stands for.
    #[inline]
    fn decode(&self, c: u16, code: SurfaceCode) -> f64 {
        match code {
            _ if c == FAR_CODE => self.max_dist,
            SurfaceCode::Exact { lattice_step } => {
                ((c as f64).sqrt() * lattice_step).min(self.max_dist)
            }
            SurfaceCode::Quantised => c as f64 * (self.max_dist / FAR_CODE as f64),
        }
    }

    /// The truncated distance [m] of sample `i`.
    #[inline]
    fn dist(&self, i: usize) -> f64 {
        match &self.dist {
            Distances::CellCentre(d) => d[i] as f64,
            Distances::Surface { codes, code } => self.decode(codes[i], *code),
        }
    }

    /// Whether sample `i` is closer than `limit` [m] to an obstacle (compared in f32 for
    /// `cell_centre`, as before the surface field existed).
    #[inline]
    fn closer_than(&self, i: usize, limit: f64) -> bool {
        match &self.dist {
            Distances::CellCentre(d) => d[i] < limit as f32,
            Distances::Surface { codes, code } => self.decode(codes[i], *code) < limit,
        }
    }

    /// One f32 term per sample, `term(distance)`, then `term(max_dist)` for off-grid end
    /// points (the sentinel index `width · height`).
    fn terms(&self, term: impl Fn(f64) -> f32 + Sync) -> Vec<f32> {
        // Sized up front: pushing the sentinel onto a full Vec would double a table that can
        // take most of a gigabyte.
        let mut out = Vec::with_capacity(self.width * self.height + 1);
        match &self.dist {
            Distances::CellCentre(d) => out.par_extend(d.par_iter().map(|&d| term(d as f64))),
            Distances::Surface { codes, code } => {
                // 65536 distinct distances: tabulate the term once, then look it up.
                let lut: Vec<f32> = (0..=FAR_CODE).map(|c| term(self.decode(c, *code))).collect();
                out.par_extend(codes.par_iter().map(|&c| lut[c as usize]));
            }
        }
        out.push(term(self.max_dist));
        out
    }

    /// Linear sample index of a map-frame point, `None` off the grid.
    #[inline]
    fn cell_of(&self, x: f64, y: f64) -> Option<usize> {
        let (s, c) = self.origin.yaw.sin_cos();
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

    fn dist_at(&self, x: f64, y: f64) -> f64 {
        self.cell_of(x, y).map_or(self.max_dist, |i| self.dist(i))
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
        let (s, c) = poses.yaw[i].sin_cos();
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
/// `sentinel` for end points off the grid. Branch-free so that it vectorises; on x86_64 an AVX2
/// build of the same code is picked at run time (bench `likelihood_field`: the kernel is
/// compute-bound, clustered and spread particles run at the same speed). No FMA contraction:
/// both builds give the same indices.
#[inline]
fn cell_indices(e: &Endpoints, g: GridPose, w: u32, h: u32, sentinel: u32, idx: &mut [u32]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            unsafe { cell_indices_avx2(e, g, w, h, sentinel, idx) };
            return;
        }
    }
    cell_indices_generic(e, g, w, h, sentinel, idx);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn cell_indices_avx2(
    e: &Endpoints,
    g: GridPose,
    w: u32,
    h: u32,
    sentinel: u32,
    idx: &mut [u32],
) {
    cell_indices_generic(e, g, w, h, sentinel, idx)
}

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
    const OFF: i32 = 1 << 20;
    const HIGH: f64 = (1u32 << 30) as f64;
    for ((o, &x), &y) in idx.iter_mut().zip(&e.ex).zip(&e.ey) {
        // Clamped to [0, 2³⁰] (NaN → 0), both far off the grid after the shift back, so the
        // truncating conversion below is in range; the plain saturating `as` does not vectorise.
        let cx = (g.gx + g.co * x - g.si * y).max(0.0).min(HIGH);
        let cy = (g.gy + g.si * x + g.co * y).max(0.0).min(HIGH);
        // SAFETY: cx, cy are finite and in [0, 2³⁰], inside i32's range.
        let (cx, cy): (i32, i32) = unsafe { (cx.to_int_unchecked(), cy.to_int_unchecked()) };
        // The unsigned compare also rejects negative cells.
        let col = cx.wrapping_sub(OFF) as u32;
        let row = cy.wrapping_sub(OFF) as u32;
        *o = if col < w && row < h { row * w + col } else { sentinel };
    }
}

/// `Σ_j terms[idx[j]]` in f64, accumulated in eight lanes (`j mod 8`) reduced in a fixed order,
/// so the AVX2 gather path and the portable path give identical bits. Eight partial sums also
/// break the add latency chain (bench `likelihood_field`). Every index must be in bounds.
#[inline]
fn sum_terms(terms: &[f32], idx: &[u32]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            if let Some(&max) = idx.iter().max() {
                assert!((max as usize) < terms.len(), "cell index out of bounds");
            }
            // SAFETY: AVX2 is available and every index is in bounds (asserted above; the
            // indices come from `cell_indices`, which only writes on-grid cells or the sentinel).
            return unsafe { sum_terms_avx2(terms, idx) };
        }
    }
    sum_terms_generic(terms, idx)
}

#[inline(always)]
fn reduce8(s: [f64; 8]) -> f64 {
    ((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7]))
}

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

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn sum_terms_avx2(terms: &[f32], idx: &[u32]) -> f64 {
    use std::arch::x86_64::*;
    let mut lo = _mm256_setzero_pd();
    let mut hi = _mm256_setzero_pd();
    let mut blocks = idx.chunks_exact(8);
    for b in &mut blocks {
        let vi = _mm256_loadu_si256(b.as_ptr() as *const __m256i);
        // Gathers eight f32 terms; the caller guarantees every index is in bounds.
        let v = _mm256_i32gather_ps::<4>(terms.as_ptr(), vi);
        lo = _mm256_add_pd(lo, _mm256_cvtps_pd(_mm256_castps256_ps128(v)));
        hi = _mm256_add_pd(hi, _mm256_cvtps_pd(_mm256_extractf128_ps::<1>(v)));
    }
    let mut acc = [0.0f64; 8];
    _mm256_storeu_pd(acc.as_mut_ptr(), lo);
    _mm256_storeu_pd(acc.as_mut_ptr().add(4), hi);
    for (a, &k) in acc.iter_mut().zip(blocks.remainder()) {
        *a += terms[k as usize] as f64;
    }
    reduce8(acc)
}

/// Per-cell combination terms for one `z_max`, cached between scans of the same sensor.
struct TermTable {
    z_max: f64,
    terms: Arc<Vec<f32>>,
    off_map: f32,
}

/// The likelihood field p(z | x, m) (Probabilistic Robotics table 6.3, ROS amcl
/// `likelihood_field`): a valid beam's end point, projected from the laser pose, scores
/// `z_hit · exp(−d²/(2σ²)) + z_rand / z_max` with `d` its distance to the map's obstacles as
/// [`FieldDistance`] says (default: `|s|`, to the obstacle surface in front, the depth behind
/// it; `cell_centre`: amcl's), truncated at `max_dist` (off the map: `max_dist`). Max-range and
/// invalid readings are skipped, as in amcl and table 6.3. No ray casting.
///
/// The per-sample term (`ln p`, or `p³` for [`Combine::AmclCubicSum`]) is precomputed as f32
/// for the scans' `range_max` (rebuilt when it changes), so the per-(beam, particle) work is
/// one affine transform, one bounds check and one load, for both distances. Memory per grid
/// cell: `cell_centre` 8 bytes (f32 distance, f32 term); `surface` 24 bytes (4 sub-cell samples
/// of a u16 distance and an f32 term).
pub struct LikelihoodField {
    params: LikelihoodFieldParams,
    combine: Combine,
    field: Field,
    table: Mutex<Option<TermTable>>,
}

impl std::fmt::Debug for LikelihoodField {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LikelihoodField")
            .field("params", &self.params)
            .field("combine", &self.combine)
            .finish_non_exhaustive()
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
        let field = Field::new(
            grid,
            params.max_dist,
            params.unknown_is_obstacle,
            params.distance,
            params.surface_tolerance,
        )?;
        Ok(LikelihoodField { params, combine, field, table: Mutex::new(None) })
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

    /// The distance `d` [m] the model uses for an end point at the map-frame point `(x, y)`,
    /// truncated at `max_dist` (`max_dist` off the grid): `|s|` at the nearest sub-cell sample
    /// (`surface`), or from the point's cell centre to the nearest obstacle cell centre
    /// (`cell_centre`).
    pub fn distance_at(&self, x: f64, y: f64) -> f64 {
        self.field.dist_at(x, y)
    }

    /// `p(z_k | x, m)` for every beam of `scan` (NaN for max-range and invalid beams, which
    /// this model skips).
    pub fn beam_likelihoods(&self, scan: &LaserScan, map_from_base: Pose2) -> Vec<f64> {
        beam_likelihoods(&self.field, &self.params, scan, map_from_base)
    }

    fn terms(&self, z_max: f64) -> (Arc<Vec<f32>>, f32) {
        let mut guard = match self.table.lock() {
            Ok(g) => g,
            // A panic elsewhere while holding the lock leaves a table that is either complete
            // or absent: both are safe to reuse.
            Err(poisoned) => poisoned.into_inner(),
        };
        if let Some(t) = guard.as_ref() {
            if t.z_max == z_max {
                return (Arc::clone(&t.terms), t.off_map);
            }
        }
        // A table for another range_max goes first: two tables of a big map may not fit.
        *guard = None;
        let term = |d: f64| self.combine.term(self.params.likelihood(d, z_max)) as f32;
        let off_map = term(self.params.max_dist);
        // One term per sample, then the off-map term as a sentinel read by off-grid end points.
        let terms: Arc<Vec<f32>> = Arc::new(self.field.terms(term));
        *guard = Some(TermTable { z_max, terms: Arc::clone(&terms), off_map });
        (terms, off_map)
    }
}

fn beam_likelihoods(
    field: &Field,
    params: &LikelihoodFieldParams,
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
            params.likelihood(field.dist_at(x, y), scan.range_max())
        })
        .collect()
}

/// The likelihood field conditioned on one scan.
struct FieldConditioned<'a> {
    field: &'a Field,
    terms: Arc<Vec<f32>>,
    endpoints: Endpoints,
    used: Vec<usize>,
    base_from_laser: Pose2,
    combine: Combine,
}

impl ConditionedModel for FieldConditioned<'_> {
    fn log_likelihoods(&self, poses: PoseSlice<'_>, out: &mut [f64]) {
        let (field, combine) = (self.field, self.combine);
        let terms: &[f32] = &self.terms;
        let (w, h) = (field.width as u32, field.height as u32);
        let sentinel = (terms.len() - 1) as u32;
        // One index buffer per call (a chunk of particles), none per particle.
        let mut idx = vec![0u32; self.endpoints.ex.len()];
        let to_grid = BaseToGrid::new(field, self.base_from_laser);
        for (i, o) in out.iter_mut().enumerate().take(poses.len()) {
            let (gx, gy, co, si) = to_grid.at(poses, i);
            let g = GridPose { gx: gx + GRID_OFFSET, gy: gy + GRID_OFFSET, co, si };
            cell_indices(&self.endpoints, g, w, h, sentinel, &mut idx);
            let sum = sum_terms(terms, &idx);
            *o = combine.finish(combine.start() + sum);
        }
    }
    fn beams(&self) -> &[usize] {
        &self.used
    }
    fn rays_per_pose(&self) -> u64 {
        0
    }
}

impl LikelihoodField {
    /// Conditions on the valid beams among `beams` (no belief dependence).
    fn condition_beams<'a>(&'a self, scan: &LaserScan, beams: &[usize]) -> FieldConditioned<'a> {
        let (terms, _) = self.terms(scan.range_max());
        let status = scan.status();
        let used: Vec<usize> = beams
            .iter()
            .copied()
            .filter(|&k| k < scan.len() && status[k] == BeamStatus::Valid)
            .collect();
        FieldConditioned {
            field: &self.field,
            terms,
            endpoints: endpoints(scan, &used, self.field.resolution),
            used,
            base_from_laser: scan.base_from_laser(),
            combine: self.combine,
        }
    }
}

impl ObservationModel for LikelihoodField {
    fn condition<'a>(
        &'a self,
        scan: &'a LaserScan,
        beams: &[usize],
        _ctx: &UpdateContext<'_>,
    ) -> Box<dyn ConditionedModel + 'a> {
        Box::new(self.condition_beams(scan, beams))
    }

    fn beam_likelihoods(&self, scan: &LaserScan, map_from_base: Pose2) -> (Vec<f64>, u64) {
        (LikelihoodField::beam_likelihoods(self, scan, map_from_base), 0)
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
        let e = endpoints(scan, &valid, field.resolution);
        let skip = self.params.skip.beam_skip_distance;
        let to_grid = BaseToGrid::new(field, scan.base_from_laser());
        let n = poses.len();
        let counts: Vec<Vec<u32>> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let mut cnt = vec![0u32; valid.len()];
                for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                    let (gx, gy, co, si) = to_grid.at(poses, i);
                    for (j, (&ex, &ey)) in e.ex.iter().zip(&e.ey).enumerate() {
                        let x = gx + co * ex - si * ey;
                        let y = gy + si * ex + co * ey;
                        if let Some(idx) = field.cell_of_grid(x, y) {
                            if field.closer_than(idx, skip) {
                                cnt[j] += 1;
                            }
                        }
                    }
                }
                cnt
            })
            .collect();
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
    /// Beam skipping (when `do_beamskip` and `ctx.converged`) decides the beams over
    /// `ctx.poses`, the same beams for every particle.
    fn condition<'a>(
        &'a self,
        scan: &'a LaserScan,
        beams: &[usize],
        ctx: &UpdateContext<'_>,
    ) -> Box<dyn ConditionedModel + 'a> {
        let used = self.integrated_beams(scan, beams, ctx.poses, ctx.converged);
        Box::new(self.lf.condition_beams(scan, &used))
    }

    fn beam_likelihoods(&self, scan: &LaserScan, map_from_base: Pose2) -> (Vec<f64>, u64) {
        (self.lf.beam_likelihoods(scan, map_from_base), 0)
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
        use crate::map::SurfaceDistanceField;
        let mut r = lcg(11);
        let (w, h) = (60, 45);
        let data: Vec<i8> = (0..w * h)
            .map(|_| match r() {
                u if u < 0.05 => 100,
                u if u < 0.07 => -1,
                _ => 0,
            })
            .collect();
        // 0.05 m: max_dist 2 m is 160 lattice steps, 160² < 65534: exact codes without a
        // surface band. 0.004 m, or a band: quantised codes, within max_dist / 131070.
        let quantised = 2.0 / 131070.0 + 1e-6;
        for (res, band, tol) in [(0.05, 0.0, 1e-6), (0.004, 0.0, quantised), (0.05, 1.0, quantised)]
        {
            let grid =
                OccupancyGrid::new(w, h, res, Pose2::new(-1.0, 0.5, 0.3), data.clone()).unwrap();
            let params = LikelihoodFieldParams {
                distance: FieldDistance::Surface,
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
                near += usize::from(want < 0.5);
            }
            assert!(near > 100, "too few points near obstacles: {near}");
        }
    }

    #[test]
    fn dispatched_kernels_match_portable_ones_bit_for_bit() {
        let mut r = lcg(5);
        let (w, h) = (37u32, 23u32);
        let sentinel = w * h;
        let terms: Vec<f32> = (0..=sentinel).map(|_| (r() * 20.0 - 10.0) as f32).collect();
        for len in [0usize, 1, 7, 8, 9, 360, 1081] {
            // End points around and beyond the grid, including exact cell edges and NaN.
            let mut ex: Vec<f64> = (0..len).map(|_| r() * 80.0 - 20.0).collect();
            let ey: Vec<f64> = (0..len).map(|_| (r() * 60.0 - 20.0).round()).collect();
            if len > 3 {
                ex[1] = f64::NAN;
                ex[2] = -0.5; // floor −1: off the grid, truncation alone would say 0
                ex[3] = 1e300;
            }
            let e = Endpoints { ex, ey };
            for _ in 0..20 {
                let g = GridPose {
                    gx: r() * 40.0 + GRID_OFFSET,
                    gy: r() * 25.0 + GRID_OFFSET,
                    co: 1.0,
                    si: 0.0,
                };
                let (mut a, mut b) = (vec![0u32; len], vec![0u32; len]);
                cell_indices(&e, g, w, h, sentinel, &mut a);
                cell_indices_generic(&e, g, w, h, sentinel, &mut b);
                assert_eq!(a, b);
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
                assert_eq!(
                    sum_terms(&terms, &a).to_bits(),
                    sum_terms_generic(&terms, &a).to_bits()
                );
            }
        }
    }
}
