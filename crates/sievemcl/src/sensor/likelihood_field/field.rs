//! The likelihood field's samples and the truncated distance of each: a grid cell's for
//! `cell_centre` (amcl's field), a sub-cell's signed distance to the obstacle surface for
//! `surface` (`surface.rs`), stored as a u16 code to which the band is applied when the terms
//! are made.

use rayon::prelude::*;

use super::band::Band;
use super::surface::{
    fill as fill_surface_samples, lattice_step as surface_lattice_step,
    sample_count as surface_sample_count, BEYOND_CAP as SURFACE_BEYOND_CAP, SAMPLES_PER_CELL,
};
use crate::error::{Error, Result};
use crate::geometry::Pose2;
use crate::map::{DistanceField, OccupancyGrid};
use crate::par;

/// How the likelihood field measures the distance `d` of a beam end point to the map's
/// obstacles (config key `likelihood_field_distance`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum FieldDistance {
    /// `surface` (default): `d = |s|` less the surface band ([`SurfaceBand`]), the distance
    /// to the obstacle surface in front of it and the depth behind it, sampled at half the
    /// cell size ([`SurfaceDistanceField`](super::SurfaceDistanceField): worst-case error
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

/// The truncated distances of a [`Field`], one per sample.
#[derive(Debug, Clone)]
enum Distances {
    /// `min(EDT, max_dist)` per cell [m] (amcl's field), 4 bytes per cell.
    CellCentre(Vec<f32>),
    /// The signed distance `s` per sub-cell sample as a u16 code: `min(|s|, cap)` in the low
    /// 15 bits ([`FAR_CODE`]: the cap), [`INSIDE_BIT`] for `s < 0`; 2 bytes per sample. The
    /// band is applied when a code becomes a term ([`Terms::PerCode`]), so one field serves
    /// every band. Two more entries follow the samples: the off-grid sentinel ([`FAR_CODE`],
    /// whose term is `term(max_dist)` under every band) at `width · height`, and a zero that
    /// lets the AVX2 kernel read the sentinel as the low half of a 32-bit word.
    Surface { codes: Vec<u16>, code: SurfaceCode },
}

/// The entries of a code term table: one per u16 code.
pub(super) const CODES: usize = 1 << 16;

/// What the kernel sums per end point, for one band and one range.
#[derive(Debug, Clone)]
pub(super) enum Terms {
    /// `cell_centre`: one f32 term per sample, then `term(max_dist)` for off-grid end points
    /// (the sentinel index `width · height`); 4 bytes per sample.
    PerSample(Vec<f32>),
    /// `surface`: one f32 term per code ([`CODES`] of them, 256 KiB): the kernel reads the
    /// end point's code from the field, then its term. No table the size of the map: a field
    /// costs its 2 bytes of code per sample and nothing more per band, and a new band or range
    /// costs 65 536 terms instead of one per sample (bench `field`: `first_scan_table`).
    PerCode(Vec<f32>),
}

/// The tables the kernel reads for one end point: [`Terms`] with the field's codes.
#[derive(Clone, Copy)]
pub(super) enum TermSource<'a> {
    /// `terms[index]` (`width · height + 1` entries).
    PerSample(&'a [f32]),
    /// `terms[codes[index]]` (`codes`: `width · height + 2` entries, [`CODES`] terms).
    PerCode { codes: &'a [u16], terms: &'a [f32] },
}

/// Sample geometry and the truncated distances shared by the likelihood field models. A sample
/// is a grid cell (`cell_centre`) or a sub-cell (`surface`); `width`, `height`, `resolution`
/// are the sample grid's, so the kernel is the same for both.
#[derive(Debug, Clone)]
pub(super) struct Field {
    pub(super) width: usize,
    pub(super) height: usize,
    /// Sample spacing [m].
    pub(super) resolution: f64,
    /// The map's cell size [m].
    pub(super) cell: f64,
    pub(super) origin: Pose2,
    /// sin and cos of the origin's yaw (once: the band and the diagnostics look up every beam).
    origin_sin_cos: (f64, f64),
    dist: Distances,
    pub(super) max_dist: f64,
    /// The largest `|s|` coded [m] (`surface`): `max_dist` plus the widest band, so that a
    /// band never brings a sample beyond the cap below `max_dist`.
    cap: f64,
}

impl Field {
    pub(super) fn new(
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
                // The magnitude code of a squared lattice distance below the cap. Tabulated for
                // the d2 below (cap / lattice_step)² that the transform passes, when that is at
                // most a megabyte: a square root and a rounding per sample were a third of the
                // build of a 73 M-cell map.
                let code_of = |d2: u64| match code {
                    // d2 < (cap / lattice_step)² < 32766: fits, below FAR_CODE.
                    SurfaceCode::Exact { .. } => d2 as u16,
                    SurfaceCode::Quantised => {
                        let d = (d2 as f64).sqrt() * lattice_step;
                        (d / cap * far).round().min(far) as u16
                    }
                };
                let below_cap = (cap / lattice_step).powi(2).ceil();
                let mut codes: Vec<u16> = crate::mem::zeroed_for_huge_pages(n + 2);
                let samples = &mut codes[..n];
                if below_cap <= (1u64 << 19) as f64 {
                    // The d2 passed are below `below_cap`; BEYOND_CAP reads the entry after.
                    let last = below_cap as usize;
                    let mut table: Vec<u16> = (0..last as u64).map(code_of).collect();
                    table.push(FAR_CODE);
                    fill_surface_samples(grid, unknown_is_obstacle, cap, samples, |d2, inside| {
                        let sign = if inside { INSIDE_BIT } else { 0 };
                        sign | table[(d2.min(last as u64)) as usize]
                    });
                } else {
                    fill_surface_samples(grid, unknown_is_obstacle, cap, samples, |d2, inside| {
                        let sign = if inside { INSIDE_BIT } else { 0 };
                        sign | if d2 == SURFACE_BEYOND_CAP { FAR_CODE } else { code_of(d2) }
                    });
                }
                codes[n] = FAR_CODE;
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
    pub(super) fn signed(&self, i: usize) -> Option<f64> {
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
    pub(super) fn closer_than(&self, i: usize, limit: f64, band: Band) -> bool {
        match &self.dist {
            Distances::CellCentre(d) => d[i] < limit as f32,
            Distances::Surface { codes, code } => self.decode(codes[i], *code, band) < limit,
        }
    }

    /// The terms of `term(distance)` under `band`: per sample for `cell_centre`, then
    /// `term(max_dist)` for off-grid end points (the sentinel index `width · height`); for
    /// `surface` per sample too (its codes looked up once) when that table takes at most
    /// `per_sample_max_bytes`, per code otherwise ([`Terms`]).
    pub(super) fn terms(
        &self,
        term: impl Fn(f64) -> f32 + Sync,
        band: Band,
        per_sample_max_bytes: usize,
    ) -> Terms {
        let per_sample = |values: &mut dyn FnMut(&mut Vec<f32>)| {
            // Sized up front: pushing the sentinel onto a full Vec would double the table.
            let mut out = Vec::with_capacity(self.width * self.height + 1);
            crate::mem::advise_huge_pages(&mut out);
            values(&mut out);
            out.push(term(self.max_dist));
            Terms::PerSample(out)
        };
        match &self.dist {
            Distances::CellCentre(d) => {
                per_sample(&mut |out| par::extend(out, d.par_iter().map(|&d| term(d as f64))))
            }
            Distances::Surface { codes, code } => {
                let lut: Vec<f32> =
                    (0..CODES).map(|c| term(self.decode(c as u16, *code, band))).collect();
                if self.per_code(per_sample_max_bytes) {
                    return Terms::PerCode(lut);
                }
                let n = self.width * self.height;
                per_sample(&mut |out| {
                    par::extend(out, codes[..n].par_iter().map(|&c| lut[c as usize]))
                })
            }
        }
    }

    /// What the kernel reads for `terms` (made by [`Self::terms`] of this field).
    pub(super) fn source<'a>(&'a self, terms: &'a Terms) -> TermSource<'a> {
        match (&self.dist, terms) {
            (Distances::Surface { codes, .. }, Terms::PerCode(t)) => {
                TermSource::PerCode { codes, terms: t }
            }
            // A table of codes for a field without them is not made (`terms`).
            (_, Terms::PerSample(t) | Terms::PerCode(t)) => TermSource::PerSample(t),
        }
    }

    /// Whether [`Self::terms`] tabulates per code under `per_sample_max_bytes`: a surface field
    /// whose table per sample would be larger.
    fn per_code(&self, per_sample_max_bytes: usize) -> bool {
        let per_sample = (self.width * self.height + 1) * std::mem::size_of::<f32>();
        matches!(self.dist, Distances::Surface { .. }) && per_sample > per_sample_max_bytes
    }

    /// Bytes of one [`Terms`] of this field made under `per_sample_max_bytes`.
    pub(super) fn term_bytes(&self, per_sample_max_bytes: usize) -> usize {
        let entries =
            if self.per_code(per_sample_max_bytes) { CODES } else { self.width * self.height + 1 };
        entries * std::mem::size_of::<f32>()
    }

    /// Bytes of the samples' codes or distances that the kernel reads per end point.
    pub(super) fn sample_bytes(&self) -> usize {
        match &self.dist {
            Distances::CellCentre(d) => std::mem::size_of_val(d.as_slice()),
            Distances::Surface { codes, .. } => std::mem::size_of_val(codes.as_slice()),
        }
    }

    /// Linear sample index of a map-frame point, `None` off the grid.
    #[inline]
    pub(super) fn cell_of(&self, x: f64, y: f64) -> Option<usize> {
        let (s, c) = self.origin_sin_cos;
        let (dx, dy) = (x - self.origin.x, y - self.origin.y);
        let gx = (c * dx + s * dy) / self.resolution;
        let gy = (-s * dx + c * dy) / self.resolution;
        self.cell_of_grid(gx, gy)
    }

    #[inline(always)]
    pub(super) fn cell_of_grid(&self, gx: f64, gy: f64) -> Option<usize> {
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

    /// The signed distance `s` [m] at the map-frame point `(x, y)` and its gradient (map
    /// frame, per metre), bilinear between the centres of the four nearest samples; `None` off
    /// the grid, where a neighbour is, or for `cell_centre`.
    pub(super) fn signed_with_gradient(&self, x: f64, y: f64) -> Option<(f64, f64, f64)> {
        let (sin, cos) = self.origin_sin_cos;
        let (dx, dy) = (x - self.origin.x, y - self.origin.y);
        let gx = (cos * dx + sin * dy) / self.resolution - 0.5;
        let gy = (-sin * dx + cos * dy) / self.resolution - 0.5;
        let (x0, y0) = (gx.floor(), gy.floor());
        let (fx, fy) = (gx - x0, gy - y0);
        let at =
            |cx: f64, cy: f64| self.cell_of_grid(cx + 0.5, cy + 0.5).and_then(|i| self.signed(i));
        let (a, b) = (at(x0, y0)?, at(x0 + 1.0, y0)?);
        let (c, d) = (at(x0, y0 + 1.0)?, at(x0 + 1.0, y0 + 1.0)?);
        let value = (a * (1.0 - fx) + b * fx) * (1.0 - fy) + (c * (1.0 - fx) + d * fx) * fy;
        // Along the grid's axes, per metre, then into the map frame.
        let along_x = ((b - a) * (1.0 - fy) + (d - c) * fy) / self.resolution;
        let along_y = ((c - a) * (1.0 - fx) + (d - b) * fx) / self.resolution;
        Some((value, cos * along_x - sin * along_y, sin * along_x + cos * along_y))
    }

    pub(super) fn dist_at(&self, x: f64, y: f64, band: Band) -> f64 {
        self.cell_of(x, y).map_or(self.max_dist, |i| self.dist(i, band))
    }
}
