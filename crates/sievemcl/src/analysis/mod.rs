//! Observation models outside the filter: a model by name and parameters, built and cached per
//! map ([`StandaloneModel`], what Python's model classes wrap), EM learning of the beam model's
//! parameters ([`learn_beam_model`], Probabilistic Robotics table 6.2) and the peak analysis of
//! the paper's Fig. 3 ([`peak_ratio`]).

mod em;
mod peaks;
pub mod standalone;

pub use em::{learn_beam_model, EmOptions, EmResult};
pub use peaks::{peak_ratio, PeakAnalysis};
pub use standalone::{CasterSpec, Evaluation, StandaloneModel};
