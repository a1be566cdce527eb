use crate::error::{Error, Result};
use crate::geometry::Pose2;

/// How a cell value is interpreted. See [`OccupancyGrid::classify`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CellClass {
    /// Known free space.
    Free,
    /// Known obstacle.
    Occupied,
    /// Unknown (value −1, or an intermediate `scale`-mode value).
    Unknown,
}

/// A 2D occupancy grid in the layout of `nav_msgs/OccupancyGrid` (see the crate's Conventions).
///
/// Values are 0 (free) … 100 (occupied), −1 unknown. Maps loaded in map_server's default
/// `trinary` mode hold only 0, 100 and −1; `scale` mode gives intermediate values, which
/// [`classify`](Self::classify) sorts with the thresholds [`OCCUPIED_MIN`](Self::OCCUPIED_MIN)
/// and [`FREE_MAX`](Self::FREE_MAX) (map_server's default `occupied_thresh` 0.65 and
/// `free_thresh` 0.25 expressed in percent).
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    width: usize,
    height: usize,
    resolution: f64,
    origin: Pose2,
    data: Vec<i8>,
    // Cached trigonometry of the origin yaw: world↔cell conversions are on hot paths.
    cos_yaw: f64,
    sin_yaw: f64,
}

impl OccupancyGrid {
    /// Values at or above this are occupied [percent].
    pub const OCCUPIED_MIN: i8 = 65;
    /// Values at or below this (and ≥ 0) are free [percent].
    pub const FREE_MAX: i8 = 25;
    /// Largest |x| or |y| [m] of any corner of a grid: 10⁹ m (a million km), beyond any robot's
    /// world yet far inside f64's range, so that squared distances and particle covariances
    /// (≤ 10¹⁸ m² and a little more after motion noise) never overflow. A resolution of 10³⁰⁰
    /// m, or an origin at 10³⁰⁸ m, made the estimate's covariance infinite (issue 15).
    pub const MAX_COORDINATE: f64 = 1e9;
    /// Most cells [`filled`](Self::filled) allocates (2²⁷, 128 MiB of cells, as the map_server
    /// loader's limit): larger sizes are refused with the bytes they need, not a failed
    /// allocation.
    pub const MAX_FILLED_CELLS: usize = 1 << 27;

    /// A grid of `width × height` cells of side `resolution` [m] (> 0), whose cell (0, 0)
    /// lower-left corner sits at the map pose `origin`. `data` is row-major, row 0 at the bottom,
    /// `data.len() == width * height`, values in −1..=100.
    pub fn new(
        width: usize,
        height: usize,
        resolution: f64,
        origin: Pose2,
        data: Vec<i8>,
    ) -> Result<Self> {
        if width == 0 || height == 0 {
            return Err(Error::map(
                "data",
                format!("grid must not be empty, got {width}×{height}"),
            ));
        }
        let expected = width
            .checked_mul(height)
            .ok_or_else(|| Error::map("data", format!("grid size {width}×{height} overflows")))?;
        if data.len() != expected {
            return Err(Error::map(
                "data",
                format!("expected {expected} cells ({width}×{height}), got {}", data.len()),
            ));
        }
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(Error::map(
                "resolution",
                format!("must be finite and > 0, got {resolution}"),
            ));
        }
        if !origin.is_finite() {
            return Err(Error::map("origin", format!("must be finite, got {origin:?}")));
        }
        let origin = Pose2::new(origin.x, origin.y, origin.yaw);
        let (sin_yaw, cos_yaw) = origin.yaw.sin_cos();
        let (sx, sy) = (width as f64 * resolution, height as f64 * resolution);
        let far = [(0.0, 0.0), (sx, 0.0), (0.0, sy), (sx, sy)]
            .iter()
            .map(|&(gx, gy)| {
                let x = origin.x + cos_yaw * gx - sin_yaw * gy;
                let y = origin.y + sin_yaw * gx + cos_yaw * gy;
                // `max` drops NaN (an inf − inf corner): count it as infinitely far.
                if x.is_nan() || y.is_nan() {
                    f64::INFINITY
                } else {
                    x.abs().max(y.abs())
                }
            })
            .fold(0.0_f64, f64::max);
        if far > Self::MAX_COORDINATE {
            let field = if origin.x.abs().max(origin.y.abs()) > Self::MAX_COORDINATE {
                "origin"
            } else {
                "resolution"
            };
            return Err(Error::map(
                field,
                format!(
                    "a {width}×{height}-cell grid of {resolution} m at origin ({}, {}) reaches {far:e} m from (0, 0); every corner must lie within {:e} m",
                    origin.x,
                    origin.y,
                    Self::MAX_COORDINATE
                ),
            ));
        }
        if let Some((i, v)) = data.iter().enumerate().find(|(_, v)| !(-1..=100).contains(*v)) {
            return Err(Error::map(
                "data",
                format!(
                    "cell {i} (col {}, row {}) has value {v}, outside -1..=100",
                    i % width,
                    i / width
                ),
            ));
        }
        Ok(OccupancyGrid { width, height, resolution, origin, data, cos_yaw, sin_yaw })
    }

    /// A grid of the given size with every cell set to `value`.
    pub fn filled(
        width: usize,
        height: usize,
        resolution: f64,
        origin: Pose2,
        value: i8,
    ) -> Result<Self> {
        let n = width.checked_mul(height).filter(|&n| n <= Self::MAX_FILLED_CELLS).ok_or_else(
            || {
                Error::map(
                    "data",
                    format!(
                        "a {width}×{height}-cell grid would need {} bytes; at most {} cells",
                        (width as u128) * (height as u128),
                        Self::MAX_FILLED_CELLS
                    ),
                )
            },
        )?;
        Self::new(width, height, resolution, origin, vec![value; n])
    }

    /// Number of columns.
    #[inline]
    pub fn width(&self) -> usize {
        self.width
    }
    /// Number of rows.
    #[inline]
    pub fn height(&self) -> usize {
        self.height
    }
    /// Cell side [m], > 0.
    #[inline]
    pub fn resolution(&self) -> f64 {
        self.resolution
    }
    /// Map pose of the lower-left corner of cell (0, 0).
    #[inline]
    pub fn origin(&self) -> Pose2 {
        self.origin
    }
    /// Row-major cell values, row 0 at the bottom.
    #[inline]
    pub fn data(&self) -> &[i8] {
        &self.data
    }
    /// Whether the origin has zero yaw (grid axes aligned with the map axes).
    #[inline]
    pub fn is_axis_aligned(&self) -> bool {
        self.origin.yaw == 0.0
    }

    /// Whether `(col, row)` lies on the grid.
    #[inline]
    pub fn contains(&self, col: i64, row: i64) -> bool {
        col >= 0
            && row >= 0
            && (col as u64) < self.width as u64
            && (row as u64) < self.height as u64
    }

    /// Linear index of an on-grid cell.
    #[inline]
    pub fn index(&self, col: usize, row: usize) -> usize {
        row * self.width + col
    }

    /// The value of `(col, row)`, or `None` off the grid.
    #[inline]
    pub fn get(&self, col: i64, row: i64) -> Option<i8> {
        if self.contains(col, row) {
            Some(self.data[self.index(col as usize, row as usize)])
        } else {
            None
        }
    }

    /// Sets the value of an on-grid cell (values must be in −1..=100).
    pub fn set(&mut self, col: usize, row: usize, value: i8) -> Result<()> {
        if col >= self.width || row >= self.height {
            return Err(Error::arg(
                "cell",
                format!("({col}, {row}) is off the {}×{} grid", self.width, self.height),
            ));
        }
        if !(-1..=100).contains(&value) {
            return Err(Error::arg("value", format!("{value} is outside -1..=100")));
        }
        let i = self.index(col, row);
        self.data[i] = value;
        Ok(())
    }

    /// The class of a cell value.
    #[inline]
    pub fn classify(value: i8) -> CellClass {
        if value < 0 {
            CellClass::Unknown
        } else if value >= Self::OCCUPIED_MIN {
            CellClass::Occupied
        } else if value <= Self::FREE_MAX {
            CellClass::Free
        } else {
            CellClass::Unknown
        }
    }

    /// The class of `(col, row)`; off-grid cells are [`CellClass::Unknown`].
    #[inline]
    pub fn class_at(&self, col: i64, row: i64) -> CellClass {
        self.get(col, row).map_or(CellClass::Unknown, Self::classify)
    }

    /// Counts of (free, occupied, unknown) cells.
    pub fn class_counts(&self) -> (usize, usize, usize) {
        let mut counts = (0, 0, 0);
        for &v in &self.data {
            match Self::classify(v) {
                CellClass::Free => counts.0 += 1,
                CellClass::Occupied => counts.1 += 1,
                CellClass::Unknown => counts.2 += 1,
            }
        }
        counts
    }

    /// Linear indices of all free cells, ascending.
    pub fn free_cells(&self) -> Vec<usize> {
        self.data
            .iter()
            .enumerate()
            .filter(|(_, &v)| Self::classify(v) == CellClass::Free)
            .map(|(i, _)| i)
            .collect()
    }

    /// Converts a map-frame point [m] to continuous grid coordinates [cells]: (0, 0) is the
    /// lower-left corner of cell (0, 0), (0.5, 0.5) its centre.
    #[inline]
    pub fn world_to_grid(&self, x: f64, y: f64) -> (f64, f64) {
        let dx = x - self.origin.x;
        let dy = y - self.origin.y;
        let gx = self.cos_yaw * dx + self.sin_yaw * dy;
        let gy = -self.sin_yaw * dx + self.cos_yaw * dy;
        (gx / self.resolution, gy / self.resolution)
    }

    /// Converts continuous grid coordinates [cells] to a map-frame point [m].
    #[inline]
    pub fn grid_to_world(&self, gx: f64, gy: f64) -> (f64, f64) {
        let px = gx * self.resolution;
        let py = gy * self.resolution;
        (
            self.origin.x + self.cos_yaw * px - self.sin_yaw * py,
            self.origin.y + self.sin_yaw * px + self.cos_yaw * py,
        )
    }

    /// The cell `(col, row)` containing a map-frame point [m] (may be off the grid). For a
    /// non-finite point the result is meaningless (the conversion saturates, NaN gives 0): check
    /// first, or use [`cell_of`](Self::cell_of).
    #[inline]
    pub fn world_to_cell(&self, x: f64, y: f64) -> (i64, i64) {
        let (gx, gy) = self.world_to_grid(x, y);
        (gx.floor() as i64, gy.floor() as i64)
    }

    /// [`world_to_cell`](Self::world_to_cell) of a finite point; a non-finite one is an
    /// [`Error::InvalidArgument`] on `x`.
    pub fn checked_world_to_cell(&self, x: f64, y: f64) -> Result<(i64, i64)> {
        if !(x.is_finite() && y.is_finite()) {
            return Err(Error::arg("x", format!("point ({x}, {y}) is not finite")));
        }
        Ok(self.world_to_cell(x, y))
    }

    /// The cell `(col, row)` on the grid containing a map-frame point [m]; `None` for a point
    /// off the grid or not finite.
    pub fn cell_of(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        if !(x.is_finite() && y.is_finite()) {
            return None;
        }
        let (c, r) = self.world_to_cell(x, y);
        self.contains(c, r).then_some((c as usize, r as usize))
    }

    /// The map-frame centre [m] of cell `(col, row)`.
    #[inline]
    pub fn cell_center(&self, col: i64, row: i64) -> (f64, f64) {
        self.grid_to_world(col as f64 + 0.5, row as f64 + 0.5)
    }

    /// Map-frame heading [rad] converted to the grid frame (subtracts the origin yaw).
    #[inline]
    pub fn world_to_grid_angle(&self, theta: f64) -> f64 {
        crate::geometry::normalize_angle(theta - self.origin.yaw)
    }
}

impl std::fmt::Display for OccupancyGrid {
    /// `OccupancyGrid(width=…, height=…, resolution=…, origin=(x, y, yaw))`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let o = self.origin;
        write!(
            f,
            "OccupancyGrid(width={}, height={}, resolution={}, origin=({}, {}, {}))",
            self.width, self.height, self.resolution, o.x, o.y, o.yaw
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn validation_names_fields() {
        let e = OccupancyGrid::new(2, 2, 0.0, Pose2::IDENTITY, vec![0; 4]).unwrap_err();
        assert!(matches!(e, Error::Map { ref field, .. } if field == "resolution"));
        let e = OccupancyGrid::new(2, 2, 0.1, Pose2::IDENTITY, vec![0; 3]).unwrap_err();
        assert!(matches!(e, Error::Map { ref field, .. } if field == "data"));
        let e = OccupancyGrid::new(2, 2, 0.1, Pose2::IDENTITY, vec![0, 0, 101, 0]).unwrap_err();
        assert!(e.to_string().contains("col 0, row 1"), "{e}");
        let e =
            OccupancyGrid::new(2, 2, 0.1, Pose2::new(f64::NAN, 0.0, 0.0), vec![0; 4]).unwrap_err();
        assert!(matches!(e, Error::Map { ref field, .. } if field == "origin"));
    }

    #[test]
    fn cell_centres_and_lookup() {
        let g = OccupancyGrid::filled(10, 5, 0.5, Pose2::new(-1.0, 2.0, 0.0), 0).unwrap();
        assert_eq!(g.cell_center(0, 0), (-0.75, 2.25));
        assert_eq!(g.world_to_cell(-0.75, 2.25), (0, 0));
        assert_eq!(g.world_to_cell(-1.01, 2.0), (-1, 0));
        assert_eq!(g.world_to_cell(3.99, 4.49), (9, 4));
        assert!(!g.contains(10, 0) && !g.contains(0, 5) && !g.contains(-1, 0));
    }

    #[test]
    fn rotated_origin_is_honoured() {
        // Origin at (1, 1) rotated by +90°: the grid's +x axis is the map's +y axis.
        let g = OccupancyGrid::filled(4, 4, 1.0, Pose2::new(1.0, 1.0, FRAC_PI_2), 0).unwrap();
        let (x, y) = g.cell_center(0, 0);
        assert!((x - 0.5).abs() < 1e-12 && (y - 1.5).abs() < 1e-12, "({x}, {y})");
        let (x, y) = g.cell_center(2, 0); // 2.5 cells along the map's +y.
        assert!((x - 0.5).abs() < 1e-12 && (y - 3.5).abs() < 1e-12);
        assert_eq!(g.world_to_cell(0.5, 3.5), (2, 0));
        assert_eq!(g.world_to_cell(-1.5, 1.5), (0, 2));
    }

    #[test]
    fn classification() {
        assert_eq!(OccupancyGrid::classify(-1), CellClass::Unknown);
        assert_eq!(OccupancyGrid::classify(0), CellClass::Free);
        assert_eq!(OccupancyGrid::classify(25), CellClass::Free);
        assert_eq!(OccupancyGrid::classify(50), CellClass::Unknown);
        assert_eq!(OccupancyGrid::classify(65), CellClass::Occupied);
        assert_eq!(OccupancyGrid::classify(100), CellClass::Occupied);
        let g = OccupancyGrid::new(3, 1, 1.0, Pose2::IDENTITY, vec![0, 100, -1]).unwrap();
        assert_eq!(g.class_counts(), (1, 1, 1));
        assert_eq!(g.free_cells(), vec![0]);
        assert_eq!(g.class_at(-1, 0), CellClass::Unknown);
    }

    #[test]
    fn display_and_checked_cells() {
        let g = OccupancyGrid::new(4, 3, 0.05, Pose2::new(1.0, -2.5, 0.5), vec![0; 12]).unwrap();
        let text = "OccupancyGrid(width=4, height=3, resolution=0.05, origin=(1, -2.5, 0.5))";
        assert_eq!(g.to_string(), text);
        assert_eq!(g.checked_world_to_cell(1.0, -2.5), Ok(g.world_to_cell(1.0, -2.5)));
        let e = g.checked_world_to_cell(f64::NAN, 1.0).unwrap_err();
        assert_eq!(e, Error::arg("x", "point (NaN, 1) is not finite"));
    }
}
