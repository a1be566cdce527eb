//! Laser scans, observation models and beam selectors (the adaptive beam sieve).
//!
//! Models are two-phase: everything that depends on the scan only (beam selection, end points,
//! per-beam constants) is computed once per update, then a cheap, allocation-free per-particle
//! function runs over the particle set.

mod scan;

pub use scan::{BeamStatus, LaserScan};
