//! Occupancy grid maps and distance fields.

mod distance;
mod grid;

pub use distance::DistanceField;
pub use grid::{CellClass, OccupancyGrid};
