//! The registry of motion models: how the filter builds one from a configuration by its
//! `robot_model_type` name.
//!
//! Adding a model: write `motion/<name>.rs` with the model (implementing [`MotionModel`] and
//! [`MotionStep`](super::MotionStep)), its parameter section (`params!`) and a
//! `pub(crate) const MODEL: MotionEntry`; declare the module in `motion/mod.rs` and list the entry
//! in [`MODELS`].
//!
//! [`MotionModel`]: super::MotionModel

use super::entry::MotionEntry;
use crate::error::Result;

/// Every registered motion model.
pub static MODELS: &[MotionEntry] = &[
    super::differential::DIFF,
    super::differential::DIFF_CORRECTED,
    super::omni::OMNI,
    super::omni::OMNI_CORRECTED,
    super::omni::OMNI_NAV2,
    super::stationary::MODEL,
];

/// The model registered under `name` (or an alias); an error naming `robot_model_type`
/// otherwise.
pub fn find(name: &str) -> Result<&'static MotionEntry> {
    let names = |m: &MotionEntry| (m.name, m.aliases);
    crate::config::find_registered(MODELS, names, name, "robot_model_type", "motion model")
}
