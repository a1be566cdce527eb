//! Ray casting on occupancy grids: the hot path of the beam model.
//!
//! One trait, [`RayCaster`], several methods, each in its own file:
//!
//! | method | file | result |
//! |---|---|---|
//! | [`RayCastMethod::Exact`] | `exact.rs` | exact (Amanatides–Woo traversal): the reference |
//! | [`RayCastMethod::Bresenham`] | `bresenham.rs` | amcl's integer line, centre-to-centre distance |
//! | [`RayCastMethod::Raymarch`] | `raymarch.rs` | exact: sphere tracing on a distance field + traversal |
//! | [`RayCastMethod::Lut`] | `lut.rs` | lookup table (Walsh & Karaman 2017): cell centre, θ bins |
//! | [`RayCastMethod::Cddt`] | `cddt.rs` | compressed directional distance transform: lane centre, θ bins |
//! | [`RayCastMethod::Pcddt`] | `pcddt.rs` | the CDDT pruned to what free cells can see |
//! | [`RayCastMethod::Auto`] | `auto.rs` | picks one of the above for the map, range and budget |
//!
//! # Range semantics
//!
//! The range of a ray from the map-frame point `(x, y)` along the map-frame heading `θ` is the
//! distance [m] from `(x, y)` to the point where the ray **enters** the first obstacle cell.
//! Cells are half-open squares `[col, col + 1) × [row, row + 1)` in grid coordinates (grid
//! origin and yaw honoured). Consequences:
//!
//! - a ray that starts inside an obstacle cell returns 0;
//! - a ray that hits nothing within `max_range` returns `max_range` (the caster's, > 0);
//! - every result lies in `[0, max_range]`; non-finite input returns NaN.
//!
//! What counts as an obstacle is explicit ([`ObstaclePolicy`]): occupied cells always, unknown
//! cells when configured, and leaving the grid either counts as a hit at the grid boundary
//! (amcl's behaviour; a ray starting off the grid then returns 0) or not (the ray then passes
//! through off-grid space, which is free, and may enter the grid from outside). The discretised
//! methods (`lut`, `cddt`, `pcddt`) return the exact range of a nearby ray, stated in their docs.
//!
//! Batches of rays (N poses × M beam angles) are cast in parallel by [`cast_batch`].
//!
//! # Building
//!
//! [`Caster::build`] builds any method by name from a [`RayCastConfig`], resolving
//! [`RayCastMethod::Auto`] ([`choose`]); [`Caster::build_with`] adds a progress callback for
//! the table builds and the rule of `auto`. Every built [`Caster`] says what it is and why
//! ([`Caster::choice`]: method, bins, memory, build time, reason).
//!
//! The methods are the rows of one table, [`registry`]: each caster's file implements
//! [`Method`] (its name, heading bins, accuracy bound, memory estimate and builder), and its
//! row gives its [`RayCastMethod`] variant and its rank for `auto`. A new caster is one file
//! and one row there.

mod auto;
mod batch;
mod bresenham;
mod cddt;
mod exact;
mod lut;
mod mask;
mod params;
mod pcddt;
mod raymarch;
pub mod registry;

pub use auto::{choose, error_bound_cells, AutoRule, Plan};
pub use batch::cast_batch;
pub use bresenham::BresenhamCaster;
pub use cddt::CddtCaster;
pub use exact::ExactCaster;
pub use lut::LutCaster;
pub use params::RayCastParams;
pub use pcddt::PcddtCaster;
pub use raymarch::RaymarchCaster;
pub use registry::{CasterKind, RayCastMethod, RANKING};

use std::f64::consts::PI;
use std::fmt;
use std::sync::Arc;
use std::time::Instant;

use crate::config::ConfigValue;
use crate::error::{Error, Result};
use crate::map::OccupancyGrid;

/// A progress callback of the table builds: `progress(done, total)` in units of work the
/// builder names (rows, orientations). It is called from the build's rayon workers, possibly
/// from several threads at once and out of order, once per unit chunk (never per cell); the
/// last call has `done == total`. The core itself prints nothing.
pub type Progress<'a> = &'a (dyn Fn(u64, u64) + Sync);

/// Which cells stop a ray.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ObstaclePolicy {
    /// Unknown cells (−1 or intermediate values) are obstacles. amcl: true.
    pub unknown_is_obstacle: bool,
    /// Leaving the grid counts as a hit at the grid boundary. amcl: true.
    pub off_map_is_obstacle: bool,
}

impl Default for ObstaclePolicy {
    fn default() -> Self {
        ObstaclePolicy { unknown_is_obstacle: true, off_map_is_obstacle: true }
    }
}

/// A ray casting method bound to one map.
///
/// Implementations are immutable after construction (all precomputation happens there) and safe
/// to share between threads. See the module docs for the range semantics.
pub trait RayCaster: Send + Sync {
    /// Range [m] from the map-frame point `(x, y)` [m] along the map-frame heading `theta` [rad]
    /// to the first obstacle, in `[0, max_range]`; `max_range` when nothing is hit; NaN when a
    /// coordinate is not finite.
    #[inline]
    fn cast(&self, x: f64, y: f64, theta: f64) -> f32 {
        if x.is_finite() && y.is_finite() && theta.is_finite() {
            self.cast_finite(x, y, theta)
        } else {
            f32::NAN
        }
    }

    /// [`cast`](Self::cast) from a finite point along a finite heading: what a method
    /// implements.
    fn cast_finite(&self, x: f64, y: f64, theta: f64) -> f32;

    /// The largest range this caster returns [m].
    fn max_range(&self) -> f64;

    /// Casts the rays of one pose: `out[k]` is the range [m] from `(x, y)` [m] along the
    /// map-frame heading `yaw + angles[k]` [rad]. `out.len()` must equal `angles.len()` (extra
    /// elements of either are ignored). Methods override it where one pose shares work between
    /// its beams (the lookup table locates the cell once).
    fn cast_pose(&self, x: f64, y: f64, yaw: f64, angles: &[f64], out: &mut [f32]) {
        cast_each(self, x, y, yaw, angles, out)
    }
}

/// [`RayCaster::cast_pose`] beam by beam, by [`RayCaster::cast`]: the default, and what the
/// methods that override it do where the pose is off the grid or not finite.
pub(crate) fn cast_each<C: RayCaster + ?Sized>(
    caster: &C,
    x: f64,
    y: f64,
    yaw: f64,
    angles: &[f64],
    out: &mut [f32],
) {
    for (o, a) in out.iter_mut().zip(angles) {
        *o = caster.cast(x, y, yaw + a);
    }
}

/// How a method uses heading bins ([`RayCastConfig::theta_bins`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bins {
    /// None: the method casts the ray itself (its [`RayCaster::cast`] counts as one ray).
    None,
    /// Any number: a precomputed table per heading bin (its cast is a query).
    Any,
    /// An even number: a precomputed table whose opposite bins share one orientation (the
    /// CDDTs' lanes).
    Even,
}

/// What a caster tells the registry ([`registry`]): its name, how it uses heading bins, its
/// accuracy bound and memory for `auto`, and how to build it from a [`RayCastConfig`].
pub trait Method: RayCaster + fmt::Debug + Clone + Sized {
    /// The `raycast_method` name.
    const NAME: &'static str;
    /// How it uses heading bins.
    const BINS: Bins;

    /// The documented worst-case displacement [cells] of the ray it casts from the true ray,
    /// with `theta_bins` bins, over ranges up to `range_cells` (`auto.rs` explains the rule).
    fn error_bound_cells(theta_bins: usize, range_cells: f64) -> f64;

    /// The bytes it would hold on `grid` with `policy` and `theta_bins` bins, exactly or as an
    /// upper bound (what `auto` checks against the budget); `None` on overflow.
    fn predicted_bytes(
        grid: &OccupancyGrid,
        policy: ObstaclePolicy,
        theta_bins: usize,
    ) -> Option<u64>;

    /// Why `auto` cannot take it at ranges up to `range_cells` whatever its bound and memory
    /// (the LUT's range quantum), or `None`.
    fn refuse_range(_range_cells: f64) -> Option<String> {
        None
    }

    /// Builds it on `grid` as `config` says (its `method` is not read), with `progress` for a
    /// table build. What it then holds, its tables and the obstacle mask, is its inherent
    /// `memory_bytes`.
    fn build(
        grid: &OccupancyGrid,
        config: &RayCastConfig,
        progress: Option<Progress<'_>>,
    ) -> Result<Self>;
}

/// `r·sin(π/bins)` [cells]: how far a ray of `range_cells` moves when its heading moves to the
/// centre of its bin, the heading part of a table method's bound.
pub(crate) fn heading_displacement_cells(theta_bins: usize, range_cells: f64) -> f64 {
    range_cells * (PI / theta_bins.max(1) as f64).sin()
}

/// Everything needed to build a caster of any method ([`Caster::build`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayCastConfig {
    /// The method, or [`RayCastMethod::Auto`].
    pub method: RayCastMethod,
    /// Largest range returned [m], finite and > 0. amcl: `laser_max_range`.
    pub max_range: f64,
    /// Which cells stop a ray.
    pub policy: ObstaclePolicy,
    /// Heading bins of the precomputed methods over 2π, ≥ 1 (ignored by the others). With
    /// `Auto`, the least number of bins: the chooser raises it where its error rule needs more.
    pub theta_bins: usize,
    /// Memory budget of a precomputed table [bytes]; a larger table is refused with
    /// [`Error::TableTooLarge`] before it is allocated. `Auto` keeps every candidate's
    /// predicted memory under it.
    pub memory_budget_bytes: u64,
}

impl RayCastConfig {
    /// Default heading bins of the precomputed methods (1° bins).
    pub const DEFAULT_THETA_BINS: usize = 360;
    /// Default table memory budget [bytes] (1 GiB).
    pub const DEFAULT_MEMORY_BUDGET_BYTES: u64 = 1 << 30;

    /// A configuration with the default `theta_bins` and `memory_budget_bytes`.
    pub fn new(method: RayCastMethod, max_range: f64, policy: ObstaclePolicy) -> Self {
        RayCastConfig {
            method,
            max_range,
            policy,
            theta_bins: Self::DEFAULT_THETA_BINS,
            memory_budget_bytes: Self::DEFAULT_MEMORY_BUDGET_BYTES,
        }
    }

    /// The same configuration with `theta_bins` heading bins and a table budget of
    /// `memory_budget_bytes`.
    pub fn with_table(self, theta_bins: usize, memory_budget_bytes: u64) -> Self {
        RayCastConfig { theta_bins, memory_budget_bytes, ..self }
    }

    /// Checks `theta_bins` ≥ 1, as every table method needs.
    pub(crate) fn check_theta_bins(&self) -> Result<()> {
        if self.theta_bins == 0 {
            return Err(Error::config("theta_bins", "must be ≥ 1, got 0"));
        }
        Ok(())
    }

    /// Checks that a table of `needed` bytes fits `memory_budget_bytes`: else
    /// [`Error::TableTooLarge`] for `method`, before anything is allocated.
    pub(crate) fn check_budget(&self, method: &str, needed: u64) -> Result<()> {
        if needed > self.memory_budget_bytes {
            return Err(Error::TableTooLarge {
                method: method.into(),
                needed_bytes: needed,
                budget_bytes: self.memory_budget_bytes,
            });
        }
        Ok(())
    }
}

/// Options of [`Caster::build_with`] beyond the [`RayCastConfig`].
#[derive(Clone, Copy, Default)]
pub struct BuildOptions<'a> {
    /// Progress of the table builds (`lut`: rows; `cddt`, `pcddt`: orientations); `None`
    /// reports nothing.
    pub progress: Option<Progress<'a>>,
    /// The rule [`RayCastMethod::Auto`] applies.
    pub auto: AutoRule,
}

impl fmt::Debug for BuildOptions<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("BuildOptions")
            .field("progress", &self.progress.map(|_| "callback"))
            .field("auto", &self.auto)
            .finish()
    }
}

/// What a [`Caster`] is and why: the method it resolved to, its table and what the build cost.
#[derive(Debug, Clone, PartialEq)]
pub struct CasterChoice {
    /// The method built (never [`RayCastMethod::Auto`]).
    pub method: RayCastMethod,
    /// The method asked for: [`RayCastMethod::Auto`] or the same as `method`.
    pub requested: RayCastMethod,
    /// Heading bins of a precomputed method over 2π; 0 for the others.
    pub theta_bins: usize,
    /// Bytes the caster holds: its precomputed tables and the obstacle mask.
    pub table_bytes: u64,
    /// Wall-clock time of the build [s] (`std::time::Instant`).
    pub build_seconds: f64,
    /// Why this method: `auto`'s rule and the candidates it rejected, or "configured".
    pub reason: String,
}

impl CasterChoice {
    /// The fields as `(name, value)` pairs, in the order above (methods by name).
    pub fn entries(&self) -> Vec<(&'static str, ConfigValue)> {
        vec![
            ("method", self.method.name().into()),
            ("requested", self.requested.name().into()),
            ("theta_bins", self.theta_bins.into()),
            ("table_bytes", self.table_bytes.into()),
            ("build_seconds", self.build_seconds.into()),
            ("reason", self.reason.as_str().into()),
        ]
    }
}

impl fmt::Display for CasterChoice {
    /// One line, e.g. `pcddt (826 θ bins, 190.2 MiB, built in 0.84 s): auto: …`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.method)?;
        if self.theta_bins > 0 {
            write!(f, " ({} θ bins,", self.theta_bins)?;
        } else {
            write!(f, " (")?;
        }
        write!(
            f,
            " {:.1} MiB, built in {:.2} s): {}",
            self.table_bytes as f64 / (1u64 << 20) as f64,
            self.build_seconds,
            self.reason
        )
    }
}

/// A caster of any method, dispatched statically (one `match` per call, or per pose in
/// [`RayCaster::cast_pose`]), with the record of its choice. Build it by name with
/// [`Caster::build`].
#[derive(Debug, Clone)]
pub struct Caster {
    kind: CasterKind,
    choice: CasterChoice,
}

impl Caster {
    /// Builds the caster `config` describes on `grid`, resolving [`RayCastMethod::Auto`] with
    /// the default [`AutoRule`]. Errors: [`Error::Config`] naming `max_range`, `theta_bins`,
    /// ...; [`Error::TableTooLarge`] for a precomputed table over `memory_budget_bytes`.
    pub fn build(grid: &OccupancyGrid, config: &RayCastConfig) -> Result<Caster> {
        Self::build_with(grid, config, &BuildOptions::default())
    }

    /// [`Caster::build`] with a progress callback and the rule of `auto` ([`BuildOptions`]).
    pub fn build_with(
        grid: &OccupancyGrid,
        config: &RayCastConfig,
        options: &BuildOptions<'_>,
    ) -> Result<Caster> {
        let t0 = Instant::now();
        let requested = config.method;
        let (config, reason) = if config.method == RayCastMethod::Auto {
            let plan = choose(grid, config, &options.auto)?;
            let c = RayCastConfig { method: plan.method, theta_bins: plan.theta_bins, ..*config };
            (c, plan.reason)
        } else {
            (*config, "configured".to_string())
        };
        let entry = registry::entry(config.method)
            .ok_or_else(|| Error::config("method", "auto resolved to auto (a bug)"))?;
        let kind = (entry.build)(grid, &config, options.progress)?;
        let c = &config;
        let choice = CasterChoice {
            method: c.method,
            requested,
            theta_bins: if c.method.is_precomputed() { c.theta_bins } else { 0 },
            table_bytes: kind.memory_bytes(),
            build_seconds: t0.elapsed().as_secs_f64(),
            reason,
        };
        Ok(Caster { kind, choice })
    }

    /// The method of this caster (never [`RayCastMethod::Auto`]).
    pub fn method(&self) -> RayCastMethod {
        self.choice.method
    }

    /// What this caster is and why (method, bins, memory, build time, reason).
    pub fn choice(&self) -> &CasterChoice {
        &self.choice
    }

    /// The concrete caster.
    pub fn kind(&self) -> &CasterKind {
        &self.kind
    }

    /// Bytes the caster holds (tables and mask), as in [`CasterChoice::table_bytes`].
    pub fn memory_bytes(&self) -> u64 {
        self.choice.table_bytes
    }
}

impl RayCaster for Caster {
    #[inline]
    fn cast_finite(&self, x: f64, y: f64, theta: f64) -> f32 {
        self.kind.cast_finite(x, y, theta)
    }

    fn max_range(&self) -> f64 {
        self.kind.max_range()
    }

    fn cast_pose(&self, x: f64, y: f64, yaw: f64, angles: &[f64], out: &mut [f32]) {
        self.kind.cast_pose(x, y, yaw, angles, out)
    }
}

/// Builds a caster of `method` on `grid` with the default `theta_bins`, as a shareable trait
/// object. `max_range` [m] finite and > 0; `memory_budget_bytes` bounds a precomputed table.
pub fn build_caster(
    grid: &OccupancyGrid,
    method: RayCastMethod,
    max_range: f64,
    policy: ObstaclePolicy,
    memory_budget_bytes: u64,
) -> Result<Arc<dyn RayCaster>> {
    let config =
        RayCastConfig { memory_budget_bytes, ..RayCastConfig::new(method, max_range, policy) };
    Ok(Arc::new(Caster::build(grid, &config)?))
}
