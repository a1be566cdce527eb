//! The ray-casting keys of the configuration, and the rule `auto` follows in the filter.

use std::f64::consts::SQRT_2;

use super::{AutoRule, ObstaclePolicy, RayCastConfig, RayCastMethod};
use crate::config::{ConfigType, ConfigValue, Key};
use crate::error::{Error, Result};

/// Every name `raycast_method` accepts (the concrete methods and `auto`).
fn raycast_choices() -> Vec<(&'static str, &'static [&'static str])> {
    RayCastMethod::NAMES.iter().map(|&m| (m, &[][..])).collect()
}

impl ConfigType for RayCastMethod {
    fn from_value(key: &Key, v: &ConfigValue) -> Result<Self> {
        let name = match v {
            ConfigValue::Str(s) => key.canonical_choice(s)?,
            other => {
                return Err(Error::config_value(
                    key.name,
                    format!("expected one of {}", key.valid_text()),
                    other.to_string(),
                ))
            }
        };
        name.parse().map_err(|e: Error| e.with_key(key.name))
    }
    fn to_value(&self) -> ConfigValue {
        ConfigValue::Str(self.name().to_string())
    }
}

crate::params! {
    /// How the beam model and the distance filter cast rays (ours).
    #[derive(Copy)]
    pub struct RayCastParams {
        check = crate::config::no_check;
        /// Ray casting for the beam model and the distance filter. `auto` picks the fastest
        /// method whose table fits `raycast_memory_budget` and whose worst-case ray error at
        /// the scan's range stays within `raycast_max_error` (`crates/sievemcl/src/raycast/
        /// auto.rs` states the rule); the choice and its reason are reported
        /// (`Localizer.raycaster`, `sievemcl localize`).
        raycast_method: RayCastMethod = RayCastMethod::Auto
            => Key::new("raycast_method").choices(raycast_choices),
        /// Memory budget of a ray-casting table; a larger table is refused (`auto` picks
        /// another method).
        raycast_memory_budget: f64 = 1024.0
            => Key::new("raycast_memory_budget").unit("MiB").above(0.0),
        /// Heading bins of the table methods over a turn, at least; `auto` uses more where its
        /// error rule needs them.
        raycast_theta_bins: usize = RayCastConfig::DEFAULT_THETA_BINS
            => Key::new("raycast_theta_bins").unit("bins").closed(1.0, 1e5),
        /// The largest worst-case displacement of a cast ray from the true one that `auto`
        /// accepts; 0 (the default): the observation model's `sigma_hit`, the range noise the
        /// beam model already assumes, and never less than √2 cells (amcl's own Bresenham
        /// error).
        raycast_max_error: f64 = 0.0 => Key::new("raycast_max_error").unit("m").at_least(0.0),
    }
}

impl RayCastParams {
    /// The defaults with the method, the heading bins and the memory budget [MiB] given in
    /// place of theirs; a budget that is not finite and > 0 is an error on `budget_key` (the
    /// name the caller knows it by).
    pub fn with(
        method: Option<&str>,
        theta_bins: Option<usize>,
        memory_budget: Option<f64>,
        budget_key: &str,
    ) -> Result<Self> {
        let d = RayCastParams::default();
        let raycast_memory_budget = memory_budget.unwrap_or(d.raycast_memory_budget);
        if !(raycast_memory_budget.is_finite() && raycast_memory_budget > 0.0) {
            let reason = format!("must be finite and > 0, got {raycast_memory_budget}");
            return Err(Error::config(budget_key, reason));
        }
        Ok(RayCastParams {
            raycast_method: method.map_or(Ok(d.raycast_method), str::parse)?,
            raycast_theta_bins: theta_bins.unwrap_or(d.raycast_theta_bins),
            raycast_memory_budget,
            ..d
        })
    }

    /// The caster configuration for a range [m] (amcl's obstacle policy).
    pub fn config(&self, max_range: f64) -> RayCastConfig {
        RayCastConfig {
            theta_bins: self.raycast_theta_bins,
            memory_budget_bytes: (self.raycast_memory_budget * (1u64 << 20) as f64)
                .min(u64::MAX as f64) as u64,
            ..RayCastConfig::new(self.raycast_method, max_range, ObstaclePolicy::default())
        }
    }

    /// The rule of `auto` on a map of `resolution` [m], for a model with range noise
    /// `sigma_hit` [m]: `raycast_max_error` (or `sigma_hit`) in cells, at least √2.
    pub fn auto_rule(&self, resolution: f64, sigma_hit: f64) -> AutoRule {
        let tol = if self.raycast_max_error > 0.0 { self.raycast_max_error } else { sigma_hit };
        AutoRule { max_error_cells: (tol / resolution).max(SQRT_2) }
    }
}
