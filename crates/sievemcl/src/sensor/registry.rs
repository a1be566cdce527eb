//! The registry of observation models: how the filter and the bindings build a model from a
//! configuration by its `laser_model_type` name.
//!
//! Adding a model: write `sensor/<name>.rs` with its parameter section (`params!`), the model
//! (implementing [`ObservationModel`]) and a `pub(crate) const MODEL: ModelEntry`, declare the
//! module in `sensor/mod.rs`, and list the entry in [`MODELS`]. Its keys then appear in the
//! configuration, in Python's `Config` and in `docs/config.md`; its Python class is one line in
//! `python/sievemcl/models.py`.

use super::entry::ModelEntry;
use crate::error::Result;

/// Every registered observation model. The first is not the default: `laser_model_type`'s
/// default is in `filter::FilterParams`.
pub static MODELS: &[ModelEntry] =
    &[super::beam::MODEL, super::likelihood_field::MODEL, super::likelihood_field::PROB_MODEL];

/// The model registered under `name` (or an alias); an error naming `laser_model_type` and
/// listing the models otherwise.
pub fn find(name: &str) -> Result<&'static ModelEntry> {
    let names = |m: &ModelEntry| (m.name, m.aliases);
    crate::config::find_registered(MODELS, names, name, "laser_model_type", "model")
}
