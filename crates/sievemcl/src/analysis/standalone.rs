//! Observation models outside the filter: a model chosen by its registry name with parameters,
//! built on demand for a map (and, for models that cast rays, a ray caster for the scan's
//! range) and cached between calls. Python's model classes (`sievemcl.BeamModel`, …) are this
//! type behind one generic binding.

use std::sync::{Arc, Mutex};

use super::peaks::{peak_ratio, PeakAnalysis};
use crate::config::{values_of, ConfigValue, KeyInfo, Values};
use crate::error::{Error, Result};
use crate::geometry::{Pose2, PoseSlice};
use crate::map::OccupancyGrid;
use crate::raycast::{
    Caster, ObstaclePolicy, RayCastConfig, RayCastMethod, RayCastParams, RayCaster,
};
use crate::sensor::registry;
use crate::sensor::{
    weigh, BeamSelection, Combine, CombineParams, CombineRule, ConditionedModel, LaserScan,
    ModelContext, ModelEntry, ObservationModel, SelectionParams, Selector, SelectorKind,
    UpdateContext,
};

/// The combination rule of a standalone model when none is given: the product of the paper's
/// equations (the filter's default `auto` follows nav2 instead, see [`CombineParams`]).
pub const STANDALONE_COMBINE: CombineRule = CombineRule::Product;

/// How a standalone model casts rays (when it or the distance filter needs to): method,
/// obstacle policy and heading bins; the range is the scan's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CasterSpec {
    /// The method.
    pub method: RayCastMethod,
    /// Which cells stop a ray.
    pub policy: ObstaclePolicy,
    /// Heading bins of the precomputed methods.
    pub theta_bins: usize,
    /// Memory budget of a precomputed table [bytes].
    pub memory_budget_bytes: u64,
}

/// What one evaluation of a standalone model reads ([`StandaloneModel::log_likelihoods`],
/// [`StandaloneModel::integrated_beams`]): the map, the scan, the particles' base poses (map
/// frame), the beam selector, how rays are cast, and the filter's state the model weighs for
/// (`converged` gates beam skipping, as in amcl).
#[derive(Debug, Clone, Copy)]
pub struct Evaluation<'a> {
    /// The map.
    pub grid: &'a Arc<OccupancyGrid>,
    /// The scan.
    pub scan: &'a LaserScan,
    /// The particles.
    pub poses: PoseSlice<'a>,
    /// Which beams to weigh.
    pub selector: &'a Selector,
    /// How to cast rays (for the model or the distance filter).
    pub spec: CasterSpec,
    /// Whether the filter has converged.
    pub converged: bool,
}

/// The ray casting method of a standalone model when none is given: `exact`, the reference.
/// Standalone models are for analysis (likelihood profiles, the peak ratio, EM), where the
/// expected ranges should be exact; the filter's default is `auto`, for speed
/// ([`RayCastParams`]).
pub const STANDALONE_RAYCAST: RayCastMethod = RayCastMethod::Exact;

impl Default for CasterSpec {
    /// [`STANDALONE_RAYCAST`], amcl's obstacle policy, the default bins and budget.
    fn default() -> Self {
        let d = RayCastParams::default();
        CasterSpec {
            method: STANDALONE_RAYCAST,
            policy: ObstaclePolicy::default(),
            theta_bins: d.raycast_theta_bins,
            memory_budget_bytes: d.config(1.0).memory_budget_bytes,
        }
    }
}

impl From<RayCastConfig> for CasterSpec {
    /// The spec of a caster's configuration (its range aside).
    fn from(c: RayCastConfig) -> Self {
        CasterSpec {
            method: c.method,
            policy: c.policy,
            theta_bins: c.theta_bins,
            memory_budget_bytes: c.memory_budget_bytes,
        }
    }
}

impl CasterSpec {
    /// The default spec with another method.
    pub fn of(method: RayCastMethod) -> Self {
        CasterSpec { method, ..CasterSpec::default() }
    }

    /// The caster configuration for a range [m].
    pub fn config(&self, max_range: f64) -> RayCastConfig {
        RayCastConfig {
            theta_bins: self.theta_bins,
            memory_budget_bytes: self.memory_budget_bytes,
            ..RayCastConfig::new(self.method, max_range, self.policy)
        }
    }

    /// The caster for `scans`: to the longest of their `range_max`.
    pub fn caster_for(&self, grid: &OccupancyGrid, scans: &[LaserScan]) -> Result<Caster> {
        Caster::build(grid, &self.config(longest_range(scans)))
    }
}

/// The longest `range_max` of `scans` [m] (0 for none).
fn longest_range(scans: &[LaserScan]) -> f64 {
    scans.iter().map(|s| s.range_max()).fold(0.0, f64::max)
}

/// A built model and the caster it was built with, if any.
pub type BuiltModel = (Arc<dyn ObservationModel>, Option<Arc<Caster>>);

struct Built {
    grid: Arc<OccupancyGrid>,
    caster: Option<(RayCastConfig, Arc<Caster>)>,
    model: Arc<dyn ObservationModel>,
}

/// An observation model by name and parameters, for evaluation outside the filter.
pub struct StandaloneModel {
    entry: &'static ModelEntry,
    values: Values,
    combine: Combine,
    cache: Mutex<Option<Built>>,
}

impl std::fmt::Debug for StandaloneModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StandaloneModel")
            .field("model", &self.entry.name)
            .field("values", &self.values)
            .finish_non_exhaustive()
    }
}

/// The rows a standalone model of `entry` accepts: its sections' and `combine`, `temper`.
fn rows(entry: &ModelEntry) -> Vec<&'static KeyInfo> {
    let mut out: Vec<&'static KeyInfo> = entry.sections.iter().flat_map(|f| f().iter()).collect();
    out.extend(<CombineParams as crate::config::Section>::keys().iter());
    out
}

impl StandaloneModel {
    /// The model registered as `name` with the parameters `pairs` (the model's keys, any
    /// spelling, and `combine` / `temper`); unset keys take the model's defaults, `combine`
    /// defaults to [`STANDALONE_COMBINE`]. An unknown key is an error naming the nearest one.
    pub fn new<I, K>(name: &str, pairs: I) -> Result<Self>
    where
        I: IntoIterator<Item = (K, ConfigValue)>,
        K: AsRef<str>,
    {
        let entry = registry::find(name)?;
        let of = format!("the {} model", entry.name);
        let (values, given) = values_of(&rows(entry), pairs, &of)?;
        // Cross-field errors name the key as the user spelled it.
        entry.validate(&values).map_err(|e| e.respelled(&given))?;
        let mut c = <CombineParams as crate::config::Section>::from_values(&values)?;
        if values.get("combine").is_none() {
            c.combine = STANDALONE_COMBINE;
        }
        let combine = c.resolve(entry.auto_combine);
        combine.validate()?;
        Ok(StandaloneModel { entry, values, combine, cache: Mutex::new(None) })
    }

    /// The registry entry.
    pub fn entry(&self) -> &'static ModelEntry {
        self.entry
    }

    /// The combination rule in effect.
    pub fn combine(&self) -> Combine {
        self.combine
    }

    /// Every parameter with its value in effect: the model's keys, then `combine` (the rule in
    /// effect, `product` or `amcl`) and `temper`.
    pub fn entries(&self) -> Vec<(&'static str, ConfigValue)> {
        let mut out = self.entry.entries(&self.values);
        out.push(("combine", ConfigValue::Str(self.combine.name().to_string())));
        out.push(("temper", ConfigValue::Float(self.combine.temper())));
        out
    }

    /// The value in effect for a key (any spelling), `None` if the model has no such key.
    pub fn get(&self, key: &str) -> Option<ConfigValue> {
        let row = rows(self.entry).into_iter().find(|r| r.key.matches(key))?;
        self.entries().into_iter().find(|(k, _)| *k == row.key.name).map(|(_, v)| v)
    }

    /// The model built for `grid` with rays cast as `spec` describes to `max_range` [m] (the
    /// scan's `range_max`), and the caster when `with_caster` or the model needs one; cached
    /// while the grid, the spec and the range stay the same.
    pub fn model_for(
        &self,
        grid: &Arc<OccupancyGrid>,
        spec: &CasterSpec,
        max_range: f64,
        with_caster: bool,
    ) -> Result<BuiltModel> {
        let need = with_caster || self.entry.needs_caster;
        let want = spec.config(max_range);
        let mut guard = self.cache.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(b) = guard.as_ref() {
            let caster_ok = match (&b.caster, need) {
                (Some((cfg, _)), _) => *cfg == want || !need,
                (None, need) => !need,
            };
            if Arc::ptr_eq(&b.grid, grid) && caster_ok {
                let c = if need { b.caster.as_ref().map(|(_, c)| Arc::clone(c)) } else { None };
                return Ok((Arc::clone(&b.model), c));
            }
        }
        let caster = if need { Some(Arc::new(Caster::build(grid, &want)?)) } else { None };
        let ctx = ModelContext {
            values: &self.values,
            grid,
            combine: self.combine,
            caster: caster.as_ref(),
        };
        let model = (self.entry.build)(&ctx)?;
        *guard = Some(Built {
            grid: Arc::clone(grid),
            caster: caster.as_ref().map(|c| (want, Arc::clone(c))),
            model: Arc::clone(&model),
        });
        Ok((model, caster))
    }

    /// The paper's Fig. 3 analysis ([`peak_ratio`]) of `scans` at the candidate `poses` with
    /// the sieve at each distance of `d` [m], [stacked](PeakAnalysis::stacked) in that order
    /// (rows (d, scan)): the model built for `grid` with rays cast as `spec` says, to the
    /// scans' longest range.
    pub fn peak_ratios(
        &self,
        grid: &Arc<OccupancyGrid>,
        scans: &[LaserScan],
        poses: &[Pose2],
        d: &[f64],
        min_separation: f64,
        spec: &CasterSpec,
    ) -> Result<PeakAnalysis> {
        let (model, _) = self.model_for(grid, spec, longest_range(scans), false)?;
        let runs = d.iter().map(|&d| {
            let sieve = BeamSelection::sieve(d)?;
            peak_ratio(model.as_ref(), scans, poses, &sieve, min_separation)
        });
        Ok(PeakAnalysis::stacked(runs.collect::<Result<_>>()?))
    }

    /// The beam selector named `name` (`all`, `stride`, `stride_ceil`, `sieve`, `stride_sieve`,
    /// `sieve_cap`, `distance_filter`) with its parameters, for this model (the distance filter's
    /// σ is the model's `sigma_hit`; `max_beams` defaults to the key table's).
    pub fn selector(
        &self,
        name: &str,
        d: f64,
        max_beams: Option<usize>,
        gamma: f64,
    ) -> Result<Selector> {
        let max_beams = max_beams.unwrap_or(SelectionParams::default().max_beams);
        let key = <SelectionParams as crate::config::Section>::keys()[0].key;
        let kind: SelectorKind =
            crate::config::ConfigType::from_value(&key, &ConfigValue::from(name))?;
        let params = SelectionParams {
            beam_selection: kind,
            sieve_distance: d,
            max_beams,
            distance_filter_gamma: gamma,
        };
        crate::config::Section::validate(&params)?;
        let sigma = self.entry.f64_value(&self.values, "sigma_hit").unwrap_or(0.2);
        Selector::new(&params, SelectorKind::Stride, sigma)
    }

    /// The beams that `selector` picks for this model from `scan` (the distance filter over the
    /// belief `poses`/`weights`), and the ray casts made to pick them.
    pub fn select(
        &self,
        grid: &Arc<OccupancyGrid>,
        scan: &LaserScan,
        selector: &Selector,
        poses: PoseSlice<'_>,
        weights: &[f64],
        spec: &CasterSpec,
    ) -> Result<(Vec<usize>, u64)> {
        let (model, caster) =
            self.model_for(grid, spec, scan.range_max(), selector.needs_caster())?;
        let caster = caster.map(|c| c as Arc<dyn RayCaster>);
        selector.select(scan, model.evaluates_max_range(), poses, weights, caster.as_ref())
    }

    /// Log weights of `at.scan` at every pose with the beams `at.selector` picks, and the ray
    /// casts made (the distance filter's included). `weights`: the belief's, one per pose, or
    /// empty (uniform).
    pub fn log_likelihoods(&self, at: Evaluation<'_>, weights: &[f64]) -> Result<(Vec<f64>, u64)> {
        if !weights.is_empty() && weights.len() != at.poses.len() {
            let (n, got) = (at.poses.len(), weights.len());
            return Err(Error::arg("weights", format!("expected {n} weights, got {got}")));
        }
        let mut out = vec![0.0; at.poses.len()];
        let (rays, select_rays) =
            self.conditioned(at, weights, |c| weigh(c, at.poses, &mut out))?;
        Ok((out, rays + select_rays))
    }

    /// The beams the model integrates for the particles `at.poses`: the selection, less what
    /// beam skipping drops (when on and `at.converged`).
    pub fn integrated_beams(&self, at: Evaluation<'_>) -> Result<Vec<usize>> {
        let beams = |c: &dyn ConditionedModel| c.beams().to_vec();
        Ok(self.conditioned(at, &[], beams)?.0)
    }

    /// `f` of the model conditioned on `at.scan` with the beams `at.selector` picks for the
    /// particles `at.poses` (weighted by `weights`, or uniform), and the ray casts made to pick
    /// them.
    fn conditioned<T>(
        &self,
        at: Evaluation<'_>,
        weights: &[f64],
        f: impl FnOnce(&dyn ConditionedModel) -> T,
    ) -> Result<(T, u64)> {
        let Evaluation { grid, scan, poses, selector, spec, converged } = at;
        check_poses(poses)?;
        let (beams, rays) = self.select(grid, scan, selector, poses, weights, &spec)?;
        let (model, _) = self.model_for(grid, &spec, scan.range_max(), selector.needs_caster())?;
        let c = model.condition(scan, &UpdateContext { beams: &beams, poses, converged });
        Ok((f(c.as_ref()), rays))
    }

    /// `p(z_k | x, m)` for every beam at one base pose (NaN for beams the model skips), exact
    /// normalisers, and the ray casts made.
    pub fn beam_likelihoods(
        &self,
        grid: &Arc<OccupancyGrid>,
        scan: &LaserScan,
        map_from_base: Pose2,
        spec: &CasterSpec,
    ) -> Result<(Vec<f64>, u64)> {
        if !map_from_base.is_finite() {
            return Err(Error::arg("pose", format!("must be finite, got {map_from_base:?}")));
        }
        let (model, _) = self.model_for(grid, spec, scan.range_max(), false)?;
        Ok(model.beam_likelihoods(scan, map_from_base))
    }
}

fn check_poses(poses: PoseSlice<'_>) -> Result<()> {
    if !poses.is_consistent() {
        return Err(Error::arg("poses", "x, y and yaw must have the same length"));
    }
    if let Some(i) = (0..poses.len()).find(|&i| !poses.get(i).is_finite()) {
        return Err(Error::arg("poses", format!("row {i} is not finite")));
    }
    Ok(())
}
