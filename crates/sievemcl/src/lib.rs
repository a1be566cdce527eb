//! # sievemcl
//!
//! Fast, accurate 2D Monte Carlo localization (MCL) for robots with laser scanners, built around
//! the *adaptive beam sieve*: a beam is kept only if its 2D end point lies farther than `d` from
//! the end point of the last kept beam (see `docs/` and the paper notes). This crate is the pure
//! Rust core: maps, ray casting, observation and motion models, the particle filter and a 2D
//! simulator. It does no file I/O beyond the bytes it is handed and knows nothing of Python or ROS.
//!
//! # Conventions
//!
//! - **Units**: SI everywhere — metres, radians, seconds. Only non-SI quantities carry a suffix
//!   (`_cells`, `_deg`; degrees appear in configuration parsing only).
//! - **Angles** are normalised to the half-open interval (−π, π] by
//!   [`geometry::normalize_angle`].
//! - **Axes** follow REP-103: x forward, y left, z up; yaw is counter-clockwise about z.
//! - **Frames** follow REP-105: `map → odom → base_link → laser`. Transforms are named after the
//!   frames they connect, target first: `map_from_base` maps points given in `base_link` into
//!   `map`, so `map_from_laser = map_from_base * base_from_laser` reads right.
//! - **Grids** are laid out as `nav_msgs/OccupancyGrid`: `data[row * width + col]`, row 0 at the
//!   bottom (the map-frame y-min side when the origin yaw is 0), cell values 0 free, 100 occupied,
//!   −1 unknown (1..99 appear only in map_server's `scale` mode). The grid `origin` is the map pose
//!   of the **lower-left corner** of cell (0, 0), so cell `(col, row)` has its centre at
//!   `origin ⊕ ((col + 0.5)·res, (row + 0.5)·res)`. Grid indices are always `(col, row)`.
//!   Beware: ROS amcl's `MAP_WXGX`/`MAP_GXWX` macros place the origin at the grid *centre* and
//!   round differently — a classic source of half-cell bugs when porting amcl code.
//! - **Ranges** returned by ray casting are the distance from the ray origin to the point where the
//!   ray *enters* the first obstacle cell, or the caster's `max_range` if nothing is hit within it.
//! - **Randomness** is always seeded. Random streams are split per fixed-size chunk of particles,
//!   never per thread, so a run is bit-identical at any thread count.
#![deny(missing_docs)]
// Units are written in brackets, `[m]`, `[rad/s]`: rustdoc would read them as links.
#![allow(rustdoc::broken_intra_doc_links)]
#![warn(clippy::unwrap_used, clippy::expect_used)]
#![cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used))]

pub mod analysis;
pub mod config;
pub mod error;
pub mod filter;
pub mod geometry;
pub mod map;
mod math;
mod mem;
pub mod motion;
mod par;
pub mod raycast;
pub mod sensor;
pub mod sim;
#[cfg(test)]
mod testing;

pub use error::{Error, Result};
pub use geometry::Pose2;
pub use map::OccupancyGrid;
