//! The likelihood field model (Probabilistic Robotics section 6.4, table 6.3; ROS amcl
//! `likelihood_field` and `likelihood_field_prob` with beam skipping).
//!
//! The distance of an end point to the map's obstacles is measured one of two ways
//! ([`FieldDistance`], config key `likelihood_field_distance`): to the obstacle *surface*,
//! signed, sub-cell ([`SurfaceDistanceField`], `surface.rs`, ours, the default), or amcl's and
//! beluga's *cell-centre* distance ([`DistanceField`](crate::map::DistanceField)), 0 inside
//! obstacles, for parity.
//!
//! **The surface band**, how far behind a face the surface lies (measured from the scans by
//! default) or how far around it an end point still counts as on it, is explained in `band.rs`
//! ([`SurfaceBand`]). The
//! samples and their distances are `field.rs`, the per-particle kernel `kernels.rs`, amcl's
//! `likelihood_field_prob` (beam skipping) `prob.rs`.
//!
//! Measured (`docs/config.md`, deviation 8): on the simulator's rooms the default tracks
//! 0.013–0.025 m off, within 0.007 m of the truth along the heading, where amcl's field is
//! 0.18–0.24 m off and 0.08–0.12 m ahead; on Wean Hall it is right on all of `robotdata1`'s
//! scored scans in 10 of 10 seeds (in 8 of 10, with 0.994 and 0.974 in the others, before the
//! random streams changed), median error 0.065–0.074 m (amcl's field: 0.09–0.13 m), 95th
//! percentile 0.24–0.28 m (amcl's field: 0.16–0.23 m).

mod band;
mod field;
mod kernels;
mod prob;
mod surface;

use std::sync::{Arc, Mutex};

use band::{Band, MeasuredBand};
pub use band::{
    SurfaceBand, AUTO_BAND_GAIN, AUTO_BAND_HYSTERESIS_CELLS, AUTO_BAND_MIN_POINTS,
    AUTO_BAND_WINDOW_SIGMAS,
};
pub use field::FieldDistance;
use field::{Field, Terms};
pub use kernels::PREFETCH_OVER_L2;
use kernels::{endpoints, field_sums, BaseToGrid, Endpoints, GridPose, GridPoses, GRID_OFFSET};
pub(crate) use prob::PROB_MODEL;
pub use prob::{BeamSkipParams, LikelihoodFieldProb, LikelihoodFieldProbParams};
pub use surface::{SurfaceDistanceField, SAMPLES_PER_CELL};

use super::combine::{weigh_blocks, CombineRule};
use super::entry::ModelEntry;
use super::model::{ConditionedModel, ObservationModel, UpdateContext};
use super::select::SelectorKind;
use super::{BeamStatus, Combine, LaserScan};
use crate::config::keys_of;
use crate::config::Section;
use crate::error::{Error, Result};
use crate::geometry::{Pose2, PoseSlice};
use crate::map::OccupancyGrid;
use crate::par::Replicated;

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
        /// behind the face is the depth of the end points at the converged estimate (those
        /// within 2 `sigma_hit` of a surface, fitted with the estimate's own shift and turn),
        /// smoothed over the scans: about 0 on a rasterised map, about a cell on a map built
        /// from range data. See the module doc.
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
    terms: Arc<Replicated<Terms>>,
    off_map: f32,
}

/// `surface_band: auto` keeps the term tables of a converged and of a not yet converged filter
/// both only while together they take at most this many bytes; above, the one not in use is
/// dropped and built again when needed, so memory stays at one table. The surface field's
/// tables are 256 KiB each (one entry per code); `cell_centre`'s, 4 bytes a cell, never come in
/// pairs (it has no band).
pub const TWO_TABLES_MAX_BYTES: usize = 512 << 20;

/// The surface field's terms are tabulated per sample (one read per end point) while that table
/// takes at most this many bytes (maps of up to 16 M cells), and per code above (two reads: the
/// sample's code, then its term; `field::Terms`), so that a field costs 8 bytes a cell
/// in all. Both give the same bits. Measured (`sievemcl bench`, LF 5000 × 60, one thread, AMD
/// EPYC, 2026-12-25): per code is 19–24 % slower on room, willow and warehouse (1.62–1.71 against
/// 1.34–1.41 ms on willow); on the 73 M-cell campus (`--map big`) tracking costs the same either
/// way (0.91–0.98 against 0.87–1.05 ms) and a global update of 500 000 particles 25 % more
/// (0.73–0.86 against 0.56–0.68 s), where the per-sample table would add 1.17 GB and 4 s to the
/// first scan.
pub const PER_SAMPLE_TERMS_MAX_BYTES: usize = 256 << 20;

/// The likelihood field p(z | x, m) (Probabilistic Robotics table 6.3, ROS amcl
/// `likelihood_field`): a valid beam's end point, projected from the laser pose, scores
/// `z_hit · exp(−d²/(2σ²)) + z_rand / z_max` with `d` its distance to the map's obstacles as
/// [`FieldDistance`] says (default: `|s|`, to the obstacle surface in front, the depth behind
/// it, less the band of [`SurfaceBand`]; `cell_centre`: amcl's), truncated at `max_dist` (off
/// the map: `max_dist`). Max-range and invalid readings are skipped, as in amcl and table 6.3.
/// No ray casting.
///
/// The term (`ln p`, or `p³` for [`Combine::AmclCubicSum`]) is precomputed as f32 for the
/// scans' `range_max` and the band (rebuilt when either changes), so the per-(beam, particle)
/// work is one affine transform, one bounds check and one or two loads: `cell_centre` reads a
/// term per cell; `surface` reads the end point's u16 code, then its term in a table of 65 536
/// (256 KiB, per band and range, `field::Terms`). Memory per grid cell: `cell_centre`
/// 8 bytes (f32 distance, f32 term; it has no band); `surface` 8 bytes (4 sub-cell samples of a
/// u16 signed distance: 584 MB for a 73 M-cell campus), with `surface_band: auto`'s two
/// tables (converged or not, [`TWO_TABLES_MAX_BYTES`]) of 256 KiB each. A term table that
/// fits in a core's L2 is also copied once for each helper thread that reads it
/// ([`REPLICATE_MAX_L2`]; at most 7 copies of at most the L2's size).
pub struct LikelihoodField {
    params: LikelihoodFieldParams,
    combine: Combine,
    field: Field,
    /// At most one table per `band.inside_free()`, all for one `z_max`.
    tables: Mutex<Vec<TermTable>>,
    /// `surface_band: auto`: the measured band behind the face [m] and the band in use,
    /// `None` before the first converged scan.
    measured_band: Mutex<Option<MeasuredBand>>,
    /// [`TWO_TABLES_MAX_BYTES`] (a field so that the tests can lower it).
    two_tables_max_bytes: usize,
    /// [`PER_SAMPLE_TERMS_MAX_BYTES`] (a field, so that tests can take either path).
    per_sample_max_bytes: usize,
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
            per_sample_max_bytes: PER_SAMPLE_TERMS_MAX_BYTES,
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
        match self.params.distance {
            FieldDistance::CellCentre => Band::NONE,
            FieldDistance::Surface => {
                let behind = self.params.surface_tolerance * self.field.cell;
                Band::of(self.params.surface_band, behind, converged, || self.band_in_use())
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

    /// `surface_band: auto`: takes the converged estimate's scan into the measured band
    /// ([`LikelihoodField::scan_depth`], smoothed with [`AUTO_BAND_GAIN`] from the faces).
    fn observe(&self, scan: &LaserScan, map_from_base: Pose2) {
        if (self.params.distance, self.params.surface_band)
            != (FieldDistance::Surface, SurfaceBand::Auto)
        {
            return;
        }
        let Some(depth) = self.scan_depth(scan, map_from_base) else { return };
        let hysteresis = AUTO_BAND_HYSTERESIS_CELLS * self.field.cell;
        let mut band = lock(&self.measured_band);
        *band = Some(MeasuredBand::next(*band, depth, hysteresis));
    }

    /// The depth [m] behind the faces that one scan at `map_from_base` measures
    /// ([`band::fitted_depth`] over its valid end points); `None` when too few end points are
    /// near a surface, when the surfaces in view cannot tell a depth from a shift of the
    /// estimate, or for `cell_centre`.
    pub(crate) fn scan_depth(&self, scan: &LaserScan, map_from_base: Pose2) -> Option<f64> {
        let window = AUTO_BAND_WINDOW_SIGMAS * self.params.sigma_hit;
        let laser = map_from_base * scan.base_from_laser();
        // The laser's sine and cosine once, not per beam (the bits of `transform_point`), and
        // the end points as arrays.
        let (sin, cos) = laser.yaw.sin_cos();
        let (ex, ey) = scan.endpoints_in_laser();
        let mut samples = Vec::with_capacity(scan.len());
        for ((&st, &ex), &ey) in scan.status().iter().zip(ex).zip(ey) {
            if st == BeamStatus::Valid {
                let (rx, ry) = (cos * ex - sin * ey, sin * ex + cos * ey);
                let (x, y) = (laser.x + rx, laser.y + ry);
                if let Some((s, gx, gy)) = self.field.signed_with_gradient(x, y) {
                    samples.push(band::DepthSample { s, gx, gy, h: gy * rx - gx * ry });
                }
            }
        }
        band::fitted_depth(&samples, window)
    }

    /// The term tables held now (at most two).
    pub fn term_tables(&self) -> usize {
        lock(&self.tables).len()
    }

    fn terms(&self, z_max: f64, band: Band) -> (Arc<Replicated<Terms>>, f32) {
        let mut tables = lock(&self.tables);
        if let Some(t) = tables.iter().find(|t| t.z_max == z_max && t.band == band) {
            return (Arc::clone(&t.terms), t.off_map);
        }
        // Tables for another range_max, or the other table of this kind of band, go first:
        // two tables of a big map may not fit. The other kind's table stays only while both
        // fit in TWO_TABLES_MAX_BYTES (always, for the surface field's tables per code).
        let bytes = self.field.term_bytes(self.per_sample_max_bytes);
        let keep_other = 2 * bytes <= self.two_tables_max_bytes;
        tables.retain(|t| {
            t.z_max == z_max && t.band.inside_free() != band.inside_free() && keep_other
        });
        let term = |d: f64| self.combine.term(self.params.likelihood(d, z_max)) as f32;
        let off_map = term(self.params.max_dist);
        let replicate = bytes <= crate::mem::l2_cache_bytes() / REPLICATE_MAX_L2;
        let terms = self.field.terms(term, band, self.per_sample_max_bytes);
        let terms = Arc::new(Replicated::new(terms, replicate));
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
    terms: Arc<Replicated<Terms>>,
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
        let terms = field.source(self.terms.get());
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
        let used = scan.valid_beams(beams);
        // The table that an end point's first read goes to: the per-sample terms, or the codes.
        let table_bytes = match terms.shared() {
            Terms::PerSample(t) => std::mem::size_of_val(t.as_slice()),
            Terms::PerCode(_) => self.field.sample_bytes(),
        };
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
        ctx: &UpdateContext<'_>,
    ) -> Box<dyn ConditionedModel + 'a> {
        Box::new(self.condition_beams(scan, ctx.beams, ctx.converged))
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::lcg;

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

    #[test]
    fn terms_per_code_give_the_bits_of_terms_per_sample() {
        let mut r = lcg(12);
        let (w, h) = (80, 50);
        let data: Vec<i8> = (0..w * h).map(|_| if r() < 0.06 { 100 } else { 0 }).collect();
        let grid = OccupancyGrid::new(w, h, 0.05, Pose2::new(0.3, -0.2, 0.1), data).unwrap();
        let ranges: Vec<f32> = (0..90).map(|_| (r() * 4.5) as f32).collect();
        let scan =
            LaserScan::new(ranges, -1.5, 0.035, 0.05, 4.0, Pose2::new(0.1, 0.0, 0.0)).unwrap();
        let n = 700;
        let x: Vec<f64> = (0..n).map(|_| r() * 4.0 - 0.5).collect();
        let y: Vec<f64> = (0..n).map(|_| r() * 2.5 - 0.3).collect();
        let yaw: Vec<f64> = (0..n).map(|_| r() * 7.0 - 3.5).collect();
        let poses = PoseSlice { x: &x, y: &y, yaw: &yaw };
        let beams: Vec<usize> = (0..scan.len()).collect();
        let mut out = Vec::new();
        for per_sample_max_bytes in [usize::MAX, 0] {
            for distance in [FieldDistance::Surface, FieldDistance::CellCentre] {
                let params = LikelihoodFieldParams { distance, ..LikelihoodFieldParams::default() };
                let mut lf = LikelihoodField::new(&grid, params, Combine::AmclCubicSum).unwrap();
                lf.per_sample_max_bytes = per_sample_max_bytes;
                for converged in [false, true] {
                    let c = lf.condition_beams(&scan, &beams, converged);
                    let per_code = matches!(c.terms.shared(), Terms::PerCode(_));
                    let coded = per_sample_max_bytes == 0 && distance == FieldDistance::Surface;
                    assert_eq!(per_code, coded, "{distance:?}, at most {per_sample_max_bytes}");
                    let mut ll = vec![0.0; n];
                    c.log_likelihoods(poses, &mut ll);
                    out.push(ll.iter().map(|v| v.to_bits()).collect::<Vec<u64>>());
                }
            }
        }
        // The same bits with either table, for both fields and both bands.
        assert_eq!(out[..4], out[4..]);
        assert_ne!(out[0], out[2], "the two fields should differ on this map");
    }
}
