//! Signed distance to the obstacle surface, sampled at half the cell size (the likelihood
//! field's default distance, `likelihood_field_distance: surface`).
//!
//! # What is measured
//!
//! A cell is an *obstacle* if it is occupied, or unknown and `unknown_is_obstacle` (the policy of
//! [`DistanceField`](crate::map::DistanceField) and amcl: by default only occupied cells are
//! obstacles); it is *free* if it is known free. Obstacle space is the union of the closed squares
//! of the obstacle cells. The **surface** `S` is the set of cell edges between an obstacle cell
//! and a free cell: the faces of the obstacles that a laser in free space can see.
//!
//! - Unknown cells that are not obstacles (the default) are neither: an obstacle's edge against
//!   them is no face (the outer side of a wall, seen from nowhere the robot has been), and points
//!   in them are measured like points in free space (positive sign). So the depth of a point
//!   inside a thick wall with unknown space behind it grows from the wall's free side, all the
//!   way through; a point past the wall, in the unknown, is as far from the surface as it is
//!   from that free side. With `unknown_is_obstacle`, unknown cells are obstacles: points in
//!   them have negative sign, and their edges against free cells are faces.
//! - Edges on the grid's border are not surface (nothing is known beyond the grid).
//!
//! The **signed distance** of a point `p` (in the grid plane) is
//!
//! ```text
//! s(p) = +dist(p, S)   if p lies in a non-obstacle cell (in front of the surface),
//! s(p) = −dist(p, S)   if p lies in an obstacle cell (behind it: −depth),
//! ```
//!
//! with `dist` the exact Euclidean distance to the union of the surface's segments; `|s(p)| = ∞`
//! when `S` is empty (a grid without obstacles, or all obstacle). Values are truncated at the
//! `cap` given to the constructor: `s` is stored as `clamp(s, −cap, cap)`.
//!
//! The likelihood field ([`crate::sensor::LikelihoodField`], Probabilistic Robotics table 6.3)
//! scores a beam end point `p` with `d = min(|s(p)|, max_dist)`:
//!
//! ```text
//! p(z | x, m) = z_hit · exp(−d² / (2 σ_hit²)) + z_rand / z_max,
//! ```
//!
//! so an end point `δ` beyond the surface (inside the wall) costs what one `δ` short of it costs.
//! amcl's centre-to-centre field is 0 everywhere inside an obstacle, which makes end points
//! past the wall free and biases the pose towards the walls a scanner faces. End points off the
//! grid score `d = max_dist`, as in amcl.
//!
//! # Sampling and its error
//!
//! Each cell is split into [`SAMPLES_PER_CELL`]² = 4 square sub-cells of side `h/2` (`h` the
//! resolution); `s` is computed **exactly** (up to f32 rounding) at every sub-cell centre, and a
//! point takes the value of the sample of the sub-cell that contains it (nearest sample, one
//! table read, so the likelihood kernel stays one gather per beam). Because `s` is 1-Lipschitz,
//! the value read at `p` is within the distance from `p` to its sample centre:
//!
//! ```text
//! |ŝ(p) − s(p)| ≤ (h/2)/√2 = 0.354 h        (MAX_ERROR_CELLS · h; 1.77 cm at 0.05 m).
//! ```
//!
//! The bound is tight: it is reached next to an obstacle corner that touches the point's cell only
//! diagonally. In front of a straight face the error is at most `h/4` and has zero mean over the
//! sub-cell, so it biases no pose. Tested against a brute-force point-to-segment reference on
//! random grids and points (`matches_brute_force_at_samples_and_within_the_bound`).
//!
//! # Algorithm
//!
//! The nearest point of `S` to a sample is a segment's end (a grid node on `S`) or the foot of the
//! perpendicular on a segment. Samples sit at odd multiples of `h/4`, so the foot on a horizontal
//! edge lies in the sample's own column of cells, and on a vertical edge in its own row. Hence,
//! exactly:
//!
//! ```text
//! s²(q) = min( min over surface nodes n: |q − n|²,
//!              min over vertical surface edges at x = a spanning q's cell row: (q_x − a)²,
//!              min over horizontal surface edges at y = b spanning q's cell column: (q_y − b)² ).
//! ```
//!
//! That is a separable distance transform in integer arithmetic on the lattice of step `h/4`:
//! per node column, the nearest surface node below and above each sample row (two sweeps);
//! per sample row, the lower envelope of the parabolas `(x − a)² + g_a` over the node columns
//! (Felzenszwalb & Huttenlocher 2012, with exact integer comparisons instead of divisions),
//! evaluated at the samples, then the minimum with the horizontal-edge term. O(cells) time; the
//! cap limits each sweep to the rows within reach, so bands of rows are independent and run in
//! parallel (rayon). Results are integers until the final square root: identical bits at any
//! thread count. Bench `field` (48 M cells, 2 m cap): 0.93 s on 2 cores (1.6 s of CPU), against
//! 2.8 s for the cell-centre transform of [`DistanceField`](crate::map::DistanceField) on one; the
//! likelihood field's default band (2.4 m cap) takes 3.2 s of CPU.
//!
//! Grids up to 2²⁴ cells a side and 2³² − 1 samples (1 G cells) are accepted; larger ones are an
//! [`Error::Map`] naming `data`.

use std::sync::Mutex;

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::geometry::Pose2;
use crate::map::{CellClass, OccupancyGrid};
use crate::par;

/// Samples per cell side (sub-cells of side `resolution / SAMPLES_PER_CELL`).
pub const SAMPLES_PER_CELL: usize = 2;

/// The sample grid's step in units of the integer lattice used by the transform: samples sit at
/// the odd multiples of `h / FINE`, grid nodes at the multiples of `FINE`.
const FINE: i64 = 2 * SAMPLES_PER_CELL as i64;

/// Cell rows per band of the parallel transform (at least; bands grow with the cap's reach).
const BAND_ROWS: usize = 128;

/// The signed distance to the obstacle surface, sampled at the centres of sub-cells of side
/// `resolution / SAMPLES_PER_CELL`.
///
/// The surface `S` is the set of cell edges between an obstacle cell (occupied, or unknown with
/// `unknown_is_obstacle`) and a known-free cell; edges against unknown space that is not an
/// obstacle, and the grid's border, are not surface. `s(p) = +dist(p, S)` for points outside
/// obstacles (in front of the surface, or in unknown space) and `−dist(p, S)` inside them (the
/// depth); stored clamped to `[−cap, cap]`, `±∞` for a grid without surface. The likelihood
/// field scores an end point with `d = min(|s|, max_dist)`. A nearest-sample read is within
/// [`MAX_ERROR_CELLS`](Self::MAX_ERROR_CELLS)` · resolution` of the exact value. The source's
/// module docs (`map/surface.rs`) derive all this and the algorithm.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceDistanceField {
    width: usize,
    height: usize,
    resolution: f64,
    origin: Pose2,
    cap: f64,
    samples: Vec<f32>,
}

impl SurfaceDistanceField {
    /// Worst-case error of a nearest-sample read [cells]: `1 / (SAMPLES_PER_CELL · √2)`.
    pub const MAX_ERROR_CELLS: f64 = std::f64::consts::FRAC_1_SQRT_2 / SAMPLES_PER_CELL as f64;

    /// The field of `grid`; `cap` [m] (> 0, may be infinite) truncates the stored values to
    /// `[−cap, cap]`. A finite cap also bounds the work: only surface within `cap` of a sample
    /// is looked at.
    ///
    /// Memory: 4 bytes per sample, `4 · SAMPLES_PER_CELL²` = 16 bytes per cell.
    pub fn new(grid: &OccupancyGrid, unknown_is_obstacle: bool, cap: f64) -> Result<Self> {
        let n = sample_count(grid)?;
        check_cap(cap)?;
        let mut samples = vec![0f32; n];
        let scale = lattice_step(grid.resolution());
        let capf = cap as f32;
        fill(grid, unknown_is_obstacle, cap, &mut samples, |d2, obstacle| {
            let mag = if d2 == BEYOND_CAP {
                capf
            } else {
                (((d2 as f64).sqrt() * scale) as f32).min(capf)
            };
            if obstacle {
                -mag
            } else {
                mag
            }
        });
        Ok(SurfaceDistanceField {
            width: grid.width(),
            height: grid.height(),
            resolution: grid.resolution(),
            origin: grid.origin(),
            cap,
            samples,
        })
    }

    /// Sample columns (`SAMPLES_PER_CELL ×` the grid's columns).
    pub fn sample_width(&self) -> usize {
        self.width * SAMPLES_PER_CELL
    }
    /// Sample rows (`SAMPLES_PER_CELL ×` the grid's rows).
    pub fn sample_height(&self) -> usize {
        self.height * SAMPLES_PER_CELL
    }
    /// Distance between neighbouring samples [m]: `resolution / SAMPLES_PER_CELL`.
    pub fn sample_spacing(&self) -> f64 {
        self.resolution / SAMPLES_PER_CELL as f64
    }
    /// The truncation [m] given to the constructor.
    pub fn cap(&self) -> f64 {
        self.cap
    }
    /// Row-major signed distances [m], row 0 at the bottom; sample `(i, j)` sits at the grid
    /// coordinates `((i + ½) / SAMPLES_PER_CELL, (j + ½) / SAMPLES_PER_CELL)` [cells].
    pub fn samples(&self) -> &[f32] {
        &self.samples
    }
    /// The signed distance [m] of sample `(i, j)`, `None` off the sample grid.
    pub fn sample(&self, i: i64, j: i64) -> Option<f32> {
        let (w, h) = (self.sample_width(), self.sample_height());
        if i >= 0 && j >= 0 && (i as usize) < w && (j as usize) < h {
            Some(self.samples[j as usize * w + i as usize])
        } else {
            None
        }
    }
    /// The nearest sample's signed distance [m] at continuous grid coordinates `(gx, gy)`
    /// [cells] (see [`OccupancyGrid::world_to_grid`]), within
    /// [`MAX_ERROR_CELLS`](Self::MAX_ERROR_CELLS)` · resolution` of the exact value; `None` off
    /// the grid or for non-finite coordinates.
    pub fn at_grid(&self, gx: f64, gy: f64) -> Option<f32> {
        let k = SAMPLES_PER_CELL as f64;
        let (i, j) = ((gx * k).floor(), (gy * k).floor());
        if i.is_finite() && j.is_finite() && i >= 0.0 && j >= 0.0 {
            self.sample(i as i64, j as i64)
        } else {
            None
        }
    }
    /// As [`at_grid`](Self::at_grid) for a map-frame point [m].
    pub fn at(&self, x: f64, y: f64) -> Option<f32> {
        let (s, c) = self.origin.yaw.sin_cos();
        let (dx, dy) = (x - self.origin.x, y - self.origin.y);
        self.at_grid((c * dx + s * dy) / self.resolution, (-s * dx + c * dy) / self.resolution)
    }
}

/// Number of samples of `grid`'s field, or an error when it does not fit a u32 index with a
/// spare value (the likelihood field's off-grid sentinel).
pub(crate) fn sample_count(grid: &OccupancyGrid) -> Result<usize> {
    let k = SAMPLES_PER_CELL;
    grid.width()
        .checked_mul(k)
        .and_then(|w| grid.height().checked_mul(k).and_then(|h| w.checked_mul(h)))
        .filter(|&n| n < u32::MAX as usize && grid.width() <= MAX_SIDE && grid.height() <= MAX_SIDE)
        .ok_or_else(|| {
            Error::map(
                "data",
                format!(
                    "a {}×{} grid is too large for the surface distance field: at most {} \
                     sub-cell samples ({k}² per cell) and {MAX_SIDE} cells a side",
                    grid.width(),
                    grid.height(),
                    u32::MAX - 1
                ),
            )
        })
}

fn check_cap(cap: f64) -> Result<()> {
    if cap > 0.0 {
        Ok(())
    } else {
        Err(Error::arg("cap", format!("must be > 0 [m] (may be infinite), got {cap}")))
    }
}

/// Node-row sentinels for "no surface below / above": lattice distances from them exceed
/// 2³², beyond any cap and any grid (at most 2²⁴ cells a side).
const NONE_LO: i32 = i32::MIN;
const NONE_HI: i32 = i32::MAX;

/// Largest grid side [cells] the transform takes: its lattice coordinates then stay below 2²⁷
/// and the envelope's products fit i128.
const MAX_SIDE: usize = 1 << 24;

/// A cell under the unknown policy: free space (known free), an obstacle, or unknown space that
/// is not an obstacle (`unknown_is_obstacle` false).
const FREE: u8 = 1;
const OBSTACLE: u8 = 2;
const NEITHER: u8 = 0;

/// The class of every cell under the unknown policy, row-major.
fn cell_classes(grid: &OccupancyGrid, unknown_is_obstacle: bool) -> Vec<u8> {
    par::collect(grid.data().par_iter().map(|&v| match OccupancyGrid::classify(v) {
        CellClass::Occupied => OBSTACLE,
        CellClass::Unknown if unknown_is_obstacle => OBSTACLE,
        CellClass::Unknown => NEITHER,
        CellClass::Free => FREE,
    }))
}

/// Whether the edge between cells of classes `x` and `y` is surface: obstacle against free.
#[inline(always)]
fn is_face(x: u8, y: u8) -> bool {
    x | y == FREE | OBSTACLE
}

/// Vertical surface edges of cell row `r`: `out[a]` (0 or 1) for node columns `a` in `0..=w`.
fn vertical_row(cls: &[u8], w: usize, r: usize, out: &mut [u8]) {
    let row = &cls[r * w..(r + 1) * w];
    out[0] = 0;
    out[w] = 0;
    for ((o, &x), &y) in out[1..w].iter_mut().zip(row).zip(&row[1..]) {
        *o = u8::from(is_face(x, y));
    }
}

/// Horizontal surface edges at node row `b`: `out[c]` (0 or 1) for cell columns `c` in `0..w`.
fn horizontal_row(cls: &[u8], w: usize, h: usize, b: usize, out: &mut [u8]) {
    if b == 0 || b >= h {
        out.fill(0);
        return;
    }
    let (lo, hi) = (&cls[(b - 1) * w..b * w], &cls[b * w..(b + 1) * w]);
    for ((o, &x), &y) in out.iter_mut().zip(lo).zip(hi) {
        *o = u8::from(is_face(x, y));
    }
}

/// Scratch rows for a band's sweeps, as 0/1 bytes (branch-free, vectorisable updates; bench
/// `field`: `record` took an eighth of the build with branches on bools).
struct RowScratch {
    v_low: Vec<u8>,
    v_high: Vec<u8>,
    /// The horizontal edges at indices `1..=w`, zero at `0` and `w + 1`, so that node `a` reads
    /// its two neighbours at `a` and `a + 1`.
    horiz: Vec<u8>,
}

impl RowScratch {
    fn new(w: usize) -> Self {
        RowScratch { v_low: vec![0; w + 1], v_high: vec![0; w + 1], horiz: vec![0; w + 2] }
    }

    /// Loads node row `b`: the vertical edges of cell rows `b − 1` and `b`, the horizontal edges
    /// at `b`.
    fn load(&mut self, cls: &[u8], w: usize, h: usize, b: usize) {
        if b >= 1 {
            vertical_row(cls, w, b - 1, &mut self.v_low);
        } else {
            self.v_low.fill(0);
        }
        if b < h {
            vertical_row(cls, w, b, &mut self.v_high);
        } else {
            self.v_high.fill(0);
        }
        horizontal_row(cls, w, h, b, &mut self.horiz[1..=w]);
    }

    /// The horizontal edges of the loaded row, per cell column.
    fn horizontal(&self) -> &[u8] {
        &self.horiz[1..self.horiz.len() - 1]
    }

    /// Records node row `b` in `last_node` (per node column) and `last_edge` (per cell column)
    /// where it is on the surface.
    fn record(&self, b: usize, last_node: &mut [i32], last_edge: &mut [i32]) {
        let b = b as i32;
        let lanes =
            self.v_low.iter().zip(&self.v_high).zip(self.horiz.iter().zip(&self.horiz[1..]));
        for (l, ((&lo, &hi), (&left, &right))) in last_node.iter_mut().zip(lanes) {
            *l = if lo | hi | left | right != 0 { b } else { *l };
        }
        for (l, &e) in last_edge.iter_mut().zip(self.horizontal()) {
            *l = if e != 0 { b } else { *l };
        }
    }
}

/// Scratch of the lower envelope of one sample row.
struct Envelope {
    /// Site positions and values of the envelope's parabolas, left to right.
    x: Vec<i64>,
    f: Vec<i64>,
    /// `num[k] / den[k]` (den > 0): where parabola `k` starts to beat parabola `k − 1`.
    num: Vec<i64>,
    den: Vec<i64>,
}

impl Envelope {
    fn new(n: usize) -> Self {
        Envelope {
            x: Vec::with_capacity(n),
            f: Vec::with_capacity(n),
            num: Vec::with_capacity(n),
            den: Vec::with_capacity(n),
        }
    }

    fn clear(&mut self) {
        self.x.clear();
        self.f.clear();
        self.num.clear();
        self.den.clear();
    }

    /// Adds the parabola `(t − xq)² + fq`; sites must come in increasing `xq`.
    #[inline]
    fn push(&mut self, xq: i64, fq: i64) {
        let fq_full = fq + xq * xq;
        while let (Some(&xp), Some(&fp)) = (self.x.last(), self.f.last()) {
            // Intersection with the last parabola at s = num / den.
            let num = fq_full - (fp + xp * xp);
            let den = 2 * (xq - xp);
            let k = self.x.len() - 1;
            // The last parabola starts at num[k]/den[k]; if the new one beats it before that,
            // the last one is nowhere lowest.
            if k > 0
                && (num as i128) * (self.den[k] as i128) <= (self.num[k] as i128) * (den as i128)
            {
                self.x.pop();
                self.f.pop();
                self.num.pop();
                self.den.pop();
                continue;
            }
            self.x.push(xq);
            self.f.push(fq);
            self.num.push(num);
            self.den.push(den);
            return;
        }
        self.x.push(xq);
        self.f.push(fq);
        self.num.push(0);
        self.den.push(1);
    }
}

/// The step of the transform's integer lattice [m] for a grid of resolution `resolution` [m]:
/// a sample's distance to the surface is `√d2 · lattice_step` for the `d2` that [`fill`] passes.
pub(crate) fn lattice_step(resolution: f64) -> f64 {
    resolution / FINE as f64
}

/// [`fill`]'s `d2` for a sample at or beyond the cap.
pub(crate) const BEYOND_CAP: u64 = u64::MAX;

/// The cap in the lattice: the largest squared distance `d2max` below `cap2 = (cap / step)²`
/// and the largest distance `dmax` with `dmax² ≤ d2max`.
fn lattice_cap(cap: f64, resolution: f64) -> (i64, i64) {
    let lim = cap / lattice_step(resolution);
    let cap2 = lim * lim;
    let d2max = if cap2 < (1u64 << 60) as f64 { cap2.ceil() as i64 - 1 } else { i64::MAX - 1 };
    let mut dmax = ((d2max as f64).sqrt() as i64).min(1 << 31);
    while dmax > 0 && dmax * dmax > d2max {
        dmax -= 1;
    }
    while dmax < (1 << 31) && (dmax + 1) * (dmax + 1) <= d2max {
        dmax += 1;
    }
    (d2max, dmax)
}

/// One sample row's inputs: per node column the nearest surface node rows below and above and
/// the vertical face flags of the cell row; per cell column the nearest horizontal faces.
struct RowInputs<'a> {
    node_below: &'a [i32],
    node_above: &'a [i32],
    vertical: &'a [u8],
    edge_below: &'a [i32],
    edge_above: &'a [i32],
    classes: &'a [u8],
}

/// Writes the samples of sample row `j` (lattice y = 2j + 1) to `out`.
#[inline]
fn emit_row<T>(
    j: usize,
    rin: &RowInputs<'_>,
    (d2max, dmax): (i64, i64),
    env: &mut Envelope,
    out: &mut [T],
    conv: &impl Fn(u64, bool) -> T,
) {
    let k = SAMPLES_PER_CELL;
    let fy = 2 * j as i64 + 1;
    let nearer = |below: i32, above: i32| -> i64 {
        (fy - FINE * below as i64).min(FINE * above as i64 - fy)
    };
    env.clear();
    for (a, ((&nb, &na), &v)) in
        rin.node_below.iter().zip(rin.node_above).zip(rin.vertical).enumerate()
    {
        let d = if v != 0 { 0 } else { nearer(nb, na) };
        if d <= dmax {
            env.push(FINE * a as i64, d * d);
        }
    }
    let mut p = 0usize;
    // The envelope as slices: their lengths and pointers stay in registers over the row.
    let (ex, ef, en, ed) = (&env.x[..], &env.f[..], &env.num[..], &env.den[..]);
    let sites = ex.len().min(ef.len()).min(en.len()).min(ed.len());
    for (c, ((cell_out, (&eb, &ea)), &cls)) in out
        .chunks_exact_mut(k)
        .zip(rin.edge_below.iter().zip(rin.edge_above))
        .zip(rin.classes)
        .enumerate()
    {
        let dh = nearer(eb, ea);
        let h2 = if dh <= dmax { dh * dh } else { i64::MAX };
        for (i, o) in cell_out.iter_mut().enumerate() {
            let q = FINE * c as i64 + 2 * i as i64 + 1;
            let mut d2 = h2;
            if sites > 0 {
                // |num| < 2⁵⁴ and q · den < 2⁵⁴ (lattice coordinates below 2²⁷): no overflow.
                while p + 1 < sites && en[p + 1] < q * ed[p + 1] {
                    p += 1;
                }
                let dx = q - ex[p];
                d2 = d2.min(dx * dx + ef[p]);
            }
            let d2 = if d2 <= d2max { d2 as u64 } else { BEYOND_CAP };
            *o = conv(d2, cls == OBSTACLE);
        }
    }
}

/// Fills `out` (row-major samples, `SAMPLES_PER_CELL² · cells` of them) with `conv(d2, obstacle)`
/// for every sample: `d2` the exact squared distance to the surface in units of
/// [`lattice_step`]², or [`BEYOND_CAP`] when the distance is `cap` [m] (> 0) or more; `obstacle`
/// whether the sample lies in an obstacle cell (negative sign).
///
/// Bands of cell rows run in parallel. Each sweeps its node rows from the top down, storing the
/// nearest surface above every cell row, then from the bottom up, tracking the nearest surface
/// below and emitting each cell row's samples as it passes. A sweep starts `reach` rows beyond
/// its band: surface farther than that is beyond the cap.
pub(crate) fn fill<T, F>(
    grid: &OccupancyGrid,
    unknown_is_obstacle: bool,
    cap: f64,
    out: &mut [T],
    conv: F,
) where
    T: Send,
    F: Fn(u64, bool) -> T + Sync,
{
    let (w, h) = (grid.width(), grid.height());
    let k = SAMPLES_PER_CELL;
    let sw = w * k;
    debug_assert_eq!(out.len(), sw * h * k);
    let res = grid.resolution();
    let cls = cell_classes(grid, unknown_is_obstacle);
    let lcap = lattice_cap(cap, res);
    let reach_rows = cap / res + 2.0;
    let (reach, band_rows) = if reach_rows < h as f64 {
        let reach = reach_rows.ceil() as usize;
        (reach, BAND_ROWS.max(reach))
    } else {
        // Uncapped: every sweep spans the grid; a few bands keep the cores busy.
        (h + 1, BAND_ROWS.max(h.div_ceil(8)))
    };
    // Scratch of finished bands, taken by the next ones: a band's rows of nearest surface above
    // are 10 MB on a 10 000-column map, and fresh ones for each of its 60 bands made the kernel
    // zero 0.6 GB of pages. Every value read is written first in the band that reads it.
    let spare: Mutex<Vec<BandScratch>> = Mutex::new(Vec::new());
    par::for_each(out.par_chunks_mut(band_rows * k * sw).enumerate(), |(bi, band_out)| {
        let r0 = bi * band_rows;
        let r1 = (r0 + band_rows).min(h);
        let rows = r1 - r0;
        let taken = spare.lock().unwrap_or_else(|e| e.into_inner()).pop();
        let mut scratch = taken.unwrap_or_else(|| BandScratch::new(w));
        let BandScratch { s, env, node_above, edge_above, last_node, last_edge } = &mut scratch;
        node_above.resize(rows * (w + 1), NONE_HI);
        edge_above.resize(rows * w, NONE_HI);
        // Downward sweep: node row b is the upper edge of cell row b − 1.
        last_node.fill(NONE_HI);
        last_edge.fill(NONE_HI);
        for b in (r0 + 1..=(r1 + reach).min(h)).rev() {
            s.load(&cls, w, h, b);
            s.record(b, last_node, last_edge);
            if b - 1 < r1 {
                let i = b - 1 - r0;
                node_above[i * (w + 1)..(i + 1) * (w + 1)].copy_from_slice(last_node);
                edge_above[i * w..(i + 1) * w].copy_from_slice(last_edge);
            }
        }
        // Upward sweep: node row b is the lower edge of cell row b.
        last_node.fill(NONE_LO);
        last_edge.fill(NONE_LO);
        for b in r0.saturating_sub(reach)..r1 {
            s.load(&cls, w, h, b);
            s.record(b, last_node, last_edge);
            if b < r0 {
                continue;
            }
            let i = b - r0;
            let rin = RowInputs {
                node_below: last_node,
                node_above: &node_above[i * (w + 1)..(i + 1) * (w + 1)],
                vertical: &s.v_high,
                edge_below: last_edge,
                edge_above: &edge_above[i * w..(i + 1) * w],
                classes: &cls[b * w..(b + 1) * w],
            };
            for sub in 0..k {
                let jl = i * k + sub;
                let row_out = &mut band_out[jl * sw..(jl + 1) * sw];
                emit_row(b * k + sub, &rin, lcap, env, row_out, &conv);
            }
        }
        spare.lock().unwrap_or_else(|e| e.into_inner()).push(scratch);
    });
}

/// One band's scratch in [`fill`].
struct BandScratch {
    s: RowScratch,
    env: Envelope,
    /// Per cell row of the band, the nearest surface node row above every node column and the
    /// nearest horizontal face above every cell column.
    node_above: Vec<i32>,
    edge_above: Vec<i32>,
    last_node: Vec<i32>,
    last_edge: Vec<i32>,
}

impl BandScratch {
    fn new(w: usize) -> Self {
        BandScratch {
            s: RowScratch::new(w),
            env: Envelope::new(w + 1),
            node_above: Vec::new(),
            edge_above: Vec::new(),
            last_node: vec![NONE_HI; w + 1],
            last_edge: vec![NONE_HI; w],
        }
    }
}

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

    /// Distance from `(px, py)` to the segment `(ax, ay)–(bx, by)`.
    fn point_segment(px: f64, py: f64, ax: f64, ay: f64, bx: f64, by: f64) -> f64 {
        let (dx, dy) = (bx - ax, by - ay);
        let t = (((px - ax) * dx + (py - ay) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
        (px - ax - t * dx).hypot(py - ay - t * dy)
    }

    /// The exact signed distance [cells] by brute force over every surface edge.
    fn brute(grid: &OccupancyGrid, unknown: bool, px: f64, py: f64) -> f64 {
        let (w, h) = (grid.width() as i64, grid.height() as i64);
        // 1 free, 2 obstacle, 0 unknown that is not an obstacle.
        let class = |c: i64, r: i64| match grid.class_at(c, r) {
            CellClass::Occupied => 2,
            CellClass::Unknown if unknown => 2,
            CellClass::Unknown => 0,
            CellClass::Free => 1,
        };
        let face = |a: i32, b: i32| (a == 1 && b == 2) || (a == 2 && b == 1);
        let mut best = f64::INFINITY;
        for r in 0..h {
            for c in 0..w {
                // Edge between (c − 1, r) and (c, r): x = c, y in [r, r + 1].
                if c > 0 && face(class(c - 1, r), class(c, r)) {
                    let (x, y) = (c as f64, r as f64);
                    best = best.min(point_segment(px, py, x, y, x, y + 1.0));
                }
                // Edge between (c, r − 1) and (c, r): y = r, x in [c, c + 1].
                if r > 0 && face(class(c, r - 1), class(c, r)) {
                    let (x, y) = (c as f64, r as f64);
                    best = best.min(point_segment(px, py, x, y, x + 1.0, y));
                }
            }
        }
        if class(px.floor() as i64, py.floor() as i64) == 2 {
            -best
        } else {
            best
        }
    }

    fn random_grid(next: &mut impl FnMut() -> f64) -> OccupancyGrid {
        let w = 1 + (next() * 17.0) as usize;
        let h = 1 + (next() * 13.0) as usize;
        let density = next() * 0.6;
        let data: Vec<i8> = (0..w * h)
            .map(|_| {
                let u = next();
                if u < density {
                    100
                } else if u < density + 0.1 {
                    -1
                } else {
                    0
                }
            })
            .collect();
        OccupancyGrid::new(w, h, 1.0, Pose2::IDENTITY, data).unwrap()
    }

    #[test]
    fn matches_brute_force_at_samples_and_within_the_bound() {
        let mut next = lcg(2026);
        let mut worst: f64 = 0.0;
        for trial in 0..60 {
            let grid = random_grid(&mut next);
            for unknown in [false, true] {
                let f = SurfaceDistanceField::new(&grid, unknown, f64::INFINITY).unwrap();
                let k = SAMPLES_PER_CELL as f64;
                // Exact at every sample (f32 rounding of values below ~20 cells: < 1e-5).
                for j in 0..f.sample_height() {
                    for i in 0..f.sample_width() {
                        let (px, py) = ((i as f64 + 0.5) / k, (j as f64 + 0.5) / k);
                        let want = brute(&grid, unknown, px, py);
                        let got = f.sample(i as i64, j as i64).unwrap() as f64;
                        assert!(
                            (got == want) || (got - want).abs() < 1e-5,
                            "trial {trial} unknown {unknown} sample ({i}, {j}): {got} vs {want}"
                        );
                    }
                }
                // Within the stated bound at random points.
                for _ in 0..200 {
                    let px = next() * grid.width() as f64;
                    let py = next() * grid.height() as f64;
                    let want = brute(&grid, unknown, px, py);
                    let got = f.at_grid(px, py).unwrap() as f64;
                    if want.is_infinite() {
                        assert_eq!(got, want);
                        continue;
                    }
                    let err = (got - want).abs();
                    assert!(
                        err <= SurfaceDistanceField::MAX_ERROR_CELLS + 1e-5,
                        "trial {trial} ({px}, {py}): {got} vs {want}"
                    );
                    // Same side of the surface: the sample's cell is the point's cell.
                    assert!(got * want >= 0.0, "({px}, {py}): {got} vs {want}");
                    worst = worst.max(err);
                }
            }
        }
        // The random points come close to the bound: it is not loose (0.343 of 0.354 seen).
        assert!(worst > 0.9 * SurfaceDistanceField::MAX_ERROR_CELLS, "worst {worst}");
    }

    #[test]
    fn the_error_bound_is_reached_at_a_diagonal_corner() {
        // Cell (0, 0) occupied, the rest free: point (1 + ε, 1 + ε) is ε√2 from the corner
        // node (1, 1); its sample (1.25, 1.25) is 0.354 from it.
        let mut data = vec![0i8; 9];
        data[0] = 100;
        let g = OccupancyGrid::new(3, 3, 1.0, Pose2::IDENTITY, data).unwrap();
        let f = SurfaceDistanceField::new(&g, false, 10.0).unwrap();
        let got = f.at_grid(1.0001, 1.0001).unwrap() as f64;
        assert!((got - 0.25 * 2f64.sqrt()).abs() < 1e-6, "{got}");
        let err = got - brute(&g, false, 1.0001, 1.0001);
        assert!(err > SurfaceDistanceField::MAX_ERROR_CELLS - 2e-4, "{err}");
    }

    #[test]
    fn signs_depth_cap_units_and_unknown_policy() {
        // 0.1 m cells; columns 4..8 occupied (a wall 0.4 m thick, faces at x = 0.4 and 0.8),
        // column 9 unknown.
        let (w, h) = (10, 4);
        let mut data = vec![0i8; w * h];
        for r in 0..h {
            for c in 4..8 {
                data[r * w + c] = 100;
            }
            data[r * w + 9] = -1;
        }
        let g = OccupancyGrid::new(w, h, 0.1, Pose2::new(1.0, 0.0, 0.0), data).unwrap();
        let f = SurfaceDistanceField::new(&g, false, 0.15).unwrap();
        let at = |x: f64| f.at(1.0 + x, 0.2).unwrap() as f64;
        // In front of the face x = 0.4: +0.025 at the sample 0.375 (sub-cell [0.35, 0.4)).
        assert!((at(0.36) - 0.025).abs() < 1e-6, "{}", at(0.36));
        assert!((at(0.26) - 0.125).abs() < 1e-6, "{}", at(0.26));
        // Inside the wall: −depth, to the nearer face; capped at 0.15.
        assert!((at(0.41) + 0.025).abs() < 1e-6, "{}", at(0.41));
        assert!((at(0.56) + 0.175_f64.min(0.15)).abs() < 1e-6, "{}", at(0.56));
        assert!((at(0.51) + 0.125).abs() < 1e-6, "{}", at(0.51));
        // Far in front: the cap.
        assert!((at(0.01) - 0.15).abs() < 1e-6);
        // Unknown column 9 is free space by default: the wall's face at x = 0.8 faces column 8
        // (free), and column 9 is free too, 0.125..0.175 from that face.
        assert!((at(0.96) - 0.15).abs() < 1e-6 && (at(0.91) - 0.125).abs() < 1e-6);
        // Unknown as obstacle: column 9 is behind a face at x = 0.9.
        let fu = SurfaceDistanceField::new(&g, true, 0.15).unwrap();
        assert!((fu.at(1.91, 0.2).unwrap() as f64 + 0.025).abs() < 1e-6);
        // The grid border is no surface: column 9's outer edge (x = 1.0) is not a face.
        assert!((fu.at(1.99, 0.2).unwrap() as f64 + 0.075).abs() < 1e-6);
        // Off the grid: None.
        assert_eq!(f.at(0.99, 0.2), None);
        assert_eq!(f.at(1.5, f64::NAN), None);
        // No obstacle at all: every sample at the cap.
        let free = OccupancyGrid::filled(3, 2, 0.1, Pose2::IDENTITY, 0).unwrap();
        let ff = SurfaceDistanceField::new(&free, false, 2.0).unwrap();
        assert!(ff.samples().iter().all(|&s| s == 2.0));
        let inf = SurfaceDistanceField::new(&free, false, f64::INFINITY).unwrap();
        assert!(inf.samples().iter().all(|&s| s == f32::INFINITY));
        assert!(SurfaceDistanceField::new(&free, false, 0.0).is_err());
        assert!(SurfaceDistanceField::new(&free, false, f64::NAN).is_err());
    }

    #[test]
    fn a_thick_wall_before_unknown_space_has_one_face() {
        // 1 m cells: free columns 0..2, wall columns 2..5, unknown columns 5..8.
        let mut data = vec![0i8; 8];
        data[2..5].fill(100);
        data[5..].fill(-1);
        let g = OccupancyGrid::new(8, 1, 1.0, Pose2::IDENTITY, data).unwrap();
        let f = SurfaceDistanceField::new(&g, false, f64::INFINITY).unwrap();
        // Depth from the face at x = 2 only: 2.75 at x = 4.75, not 0.25 to the unknown side.
        assert_eq!(f.at_grid(4.9, 0.5), Some(-2.75));
        // Past the wall, in the unknown: 4.75 from the face, positive.
        assert_eq!(f.at_grid(6.9, 0.5), Some(4.75));
        // Unknown as obstacle: one obstacle from x = 2 to the border, depth from x = 2.
        let fu = SurfaceDistanceField::new(&g, true, f64::INFINITY).unwrap();
        assert_eq!(fu.at_grid(6.9, 0.5), Some(-4.75));
        assert_eq!(fu.at_grid(1.9, 0.5), Some(0.25));
    }

    #[test]
    fn capped_bands_equal_the_uncapped_field_and_any_thread_count() {
        // A grid taller than a band, so that several bands and their overlaps are exercised.
        let mut next = lcg(7);
        let (w, h) = (37, 3 * BAND_ROWS + 11);
        let data: Vec<i8> = (0..w * h)
            .map(|_| match next() {
                u if u < 0.04 => 100,
                u if u < 0.05 => -1,
                _ => 0,
            })
            .collect();
        let g = OccupancyGrid::new(w, h, 0.05, Pose2::IDENTITY, data).unwrap();
        let full = SurfaceDistanceField::new(&g, false, f64::INFINITY).unwrap();
        for cap in [0.07, 0.5, 3.0] {
            let capped = SurfaceDistanceField::new(&g, false, cap).unwrap();
            for (a, b) in capped.samples().iter().zip(full.samples()) {
                assert_eq!(*a, b.clamp(-cap as f32, cap as f32));
            }
        }
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let a = one.install(|| SurfaceDistanceField::new(&g, false, 2.0).unwrap());
        let b = two.install(|| SurfaceDistanceField::new(&g, false, 2.0).unwrap());
        assert!(a.samples().iter().zip(b.samples()).all(|(x, y)| x.to_bits() == y.to_bits()));
    }
}
