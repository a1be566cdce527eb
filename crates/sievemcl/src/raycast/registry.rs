//! The registry of ray casters: the one table of the methods, from which [`RayCastMethod`] (the
//! names `raycast_method` accepts), [`CasterKind`] (a built caster, dispatched statically),
//! [`Caster::build`](super::Caster::build) and `auto`'s [`RANKING`] all come.
//!
//! Adding a caster: write `raycast/<name>.rs` with the caster (implementing [`RayCaster`], and
//! a `memory_bytes(&self) -> u64` of what it holds) and its [`Method`]: name, heading bins,
//! accuracy bound, memory estimate and builder. Declare the
//! module in `raycast/mod.rs`, and add its row to the table at the end of this file: the
//! [`RayCastMethod`] variant, the type, and its rank for `auto` (lower ranks are tried first,
//! ties in the table's order; spaced by ten so that a new method goes between two; measure it
//! with `benches/raycast.rs`, whose ranking `auto.rs` records). `raycast_method`'s choices, the
//! Python `RayCaster`, `docs/config.md` and `auto` then know it; add it to the cross-checks
//! against `exact` (`tests/raycast_reference.rs`) with its bound.

use super::{Bins, Method, ObstaclePolicy, Progress, RayCastConfig, RayCaster};
use crate::error::{Error, Result};
use crate::map::OccupancyGrid;

/// What the registry knows of one method: its row and its [`Method`].
pub struct CasterEntry {
    /// The method.
    pub method: RayCastMethod,
    /// Its `raycast_method` name.
    pub name: &'static str,
    /// How it uses heading bins.
    pub bins: Bins,
    /// Its place in `auto`'s ranking: lower ranks are tried first.
    pub rank: u32,
    /// [`Method::error_bound_cells`].
    pub error_bound_cells: fn(usize, f64) -> f64,
    /// [`Method::predicted_bytes`].
    pub predicted_bytes: fn(&OccupancyGrid, ObstaclePolicy, usize) -> Option<u64>,
    /// [`Method::refuse_range`].
    pub refuse_range: fn(f64) -> Option<String>,
    /// [`Method::build`], as a [`CasterKind`].
    pub build: fn(&OccupancyGrid, &RayCastConfig, Option<Progress<'_>>) -> Result<CasterKind>,
}

impl std::fmt::Debug for CasterEntry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CasterEntry").field("name", &self.name).finish_non_exhaustive()
    }
}

/// The entry of `method`; `None` for [`RayCastMethod::Auto`].
pub fn entry(method: RayCastMethod) -> Option<&'static CasterEntry> {
    CASTERS.iter().find(|e| e.method == method)
}

/// The methods of `rows` in the order of their ranks, ties in the rows' order (a stable
/// selection sort, at compile time).
const fn ranked<const N: usize>(rows: [(u32, RayCastMethod); N]) -> [RayCastMethod; N] {
    let mut out = [RayCastMethod::Auto; N];
    let mut taken = [false; N];
    let mut k = 0;
    while k < N {
        let mut best = N;
        let mut i = 0;
        while i < N {
            if !taken[i] && (best == N || rows[i].0 < rows[best].0) {
                best = i;
            }
            i += 1;
        }
        taken[best] = true;
        out[k] = rows[best].1;
        k += 1;
    }
    out
}

/// The table: each row's doc, `RayCastMethod` variant, type and rank for `auto`.
macro_rules! casters {
    ($( $(#[$doc:meta])* $variant:ident => $ty:ty, rank $rank:literal; )*) => {
        /// The ray casting methods, by name (`"exact"`, ...; see [`FromStr`](std::str::FromStr)):
        /// the rows of the registry's table, and `auto`.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        #[non_exhaustive]
        pub enum RayCastMethod {
            $( $(#[$doc])* $variant, )*
            /// Not a method: [`Caster::build`](super::Caster::build) picks the fastest one that
            /// fits the memory budget and whose error bound holds
            /// ([`choose`](super::choose), the rule in `auto.rs`), `"auto"`.
            Auto,
        }

        impl RayCastMethod {
            /// Every concrete method (not [`RayCastMethod::Auto`]), in the table's order: what
            /// a built [`Caster`](super::Caster) can be.
            pub const ALL: &'static [RayCastMethod] = &[$( RayCastMethod::$variant, )*];

            /// Every name [`FromStr`](std::str::FromStr) accepts: the concrete methods, then
            /// `"auto"`.
            pub const NAMES: &'static [&'static str] = &[$( <$ty as Method>::NAME, )* "auto"];

            /// The method's name as accepted by [`FromStr`](std::str::FromStr).
            pub fn name(self) -> &'static str {
                match self {
                    $( RayCastMethod::$variant => <$ty as Method>::NAME, )*
                    RayCastMethod::Auto => "auto",
                }
            }
        }

        /// The concrete caster inside a [`Caster`](super::Caster).
        #[derive(Debug, Clone)]
        #[non_exhaustive]
        pub enum CasterKind {
            $( #[doc = concat!("See [`", stringify!($ty), "`].")] $variant($ty), )*
        }

        impl CasterKind {
            /// [`RayCaster::cast_finite`] of the concrete caster.
            #[inline]
            pub(crate) fn cast_finite(&self, x: f64, y: f64, theta: f64) -> f32 {
                match self {
                    $( CasterKind::$variant(c) => c.cast_finite(x, y, theta), )*
                }
            }

            /// [`RayCaster::max_range`] of the concrete caster.
            pub(crate) fn max_range(&self) -> f64 {
                match self {
                    $( CasterKind::$variant(c) => c.max_range(), )*
                }
            }

            /// [`RayCaster::cast_pose`] of the concrete caster.
            pub(crate) fn cast_pose(
                &self,
                x: f64,
                y: f64,
                yaw: f64,
                angles: &[f64],
                out: &mut [f32],
            ) {
                match self {
                    $( CasterKind::$variant(c) => c.cast_pose(x, y, yaw, angles, out), )*
                }
            }

            /// The bytes the concrete caster holds (its `memory_bytes`).
            pub fn memory_bytes(&self) -> u64 {
                match self {
                    $( CasterKind::$variant(c) => c.memory_bytes(), )*
                }
            }
        }

        /// Every method's entry, in the table's order.
        pub static CASTERS: &[CasterEntry] = &[$(
            CasterEntry {
                method: RayCastMethod::$variant,
                name: <$ty as Method>::NAME,
                bins: <$ty as Method>::BINS,
                rank: $rank,
                error_bound_cells: <$ty as Method>::error_bound_cells,
                predicted_bytes: <$ty as Method>::predicted_bytes,
                refuse_range: <$ty as Method>::refuse_range,
                build: |grid, config, progress| {
                    Ok(CasterKind::$variant(<$ty as Method>::build(grid, config, progress)?))
                },
            },
        )*];

        /// The concrete methods in the order `auto` tries them, fastest first (per ray,
        /// particle-major, from `benches/raycast.rs`; `auto.rs`): the table's ranks. The last
        /// is the last resort, taken whatever its memory.
        pub const RANKING: &[RayCastMethod] = &ranked([$( ($rank, RayCastMethod::$variant), )*]);
    };
}

impl std::str::FromStr for RayCastMethod {
    type Err = Error;

    /// Parses a method name (case-sensitive, one of [`RayCastMethod::NAMES`]); an unknown name
    /// is an [`Error::Config`] on `method` listing the valid names.
    fn from_str(s: &str) -> Result<Self> {
        RayCastMethod::ALL
            .iter()
            .copied()
            .chain([RayCastMethod::Auto])
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                Error::config(
                    "method",
                    format!(
                        "unknown ray casting method {s:?}; expected one of {}",
                        RayCastMethod::NAMES.join(", ")
                    ),
                )
            })
    }
}

impl std::fmt::Display for RayCastMethod {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl RayCastMethod {
    /// Whether the method precomputes a table (its [`RayCaster::cast`] is a query, counted as
    /// one ray cast). `Auto` is not a method and returns false: ask the built caster's
    /// [`Caster::method`](super::Caster::method).
    pub fn is_precomputed(self) -> bool {
        entry(self).is_some_and(|e| e.bins != Bins::None)
    }
}

casters! {
    /// Exact grid traversal ([`ExactCaster`](super::ExactCaster)), `"exact"`.
    Exact => super::exact::ExactCaster, rank 60;
    /// amcl's integer Bresenham line ([`BresenhamCaster`](super::BresenhamCaster)),
    /// `"bresenham"`.
    Bresenham => super::bresenham::BresenhamCaster, rank 40;
    /// Sphere tracing on a distance field, exact ([`RaymarchCaster`](super::RaymarchCaster)),
    /// `"raymarch"`.
    Raymarch => super::raymarch::RaymarchCaster, rank 50;
    /// Giant lookup table with heading bins ([`LutCaster`](super::LutCaster)), `"lut"`.
    Lut => super::lut::LutCaster, rank 10;
    /// Compressed directional distance transform ([`CddtCaster`](super::CddtCaster)), `"cddt"`.
    Cddt => super::cddt::CddtCaster, rank 30;
    /// Pruned CDDT ([`PcddtCaster`](super::PcddtCaster)), `"pcddt"`.
    Pcddt => super::pcddt::PcddtCaster, rank 20;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_names_each_method_once_and_ranks_them_all() {
        let mut names: Vec<&str> = RayCastMethod::NAMES.to_vec();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), CASTERS.len() + 1);
        let mut by_rank: Vec<(u32, RayCastMethod)> =
            CASTERS.iter().map(|e| (e.rank, e.method)).collect();
        by_rank.sort_by_key(|&(rank, _)| rank);
        assert_eq!(RANKING, by_rank.iter().map(|&(_, m)| m).collect::<Vec<_>>());
        assert_eq!(
            ranked([(2, RayCastMethod::Exact), (1, RayCastMethod::Lut), (2, RayCastMethod::Cddt)]),
            [RayCastMethod::Lut, RayCastMethod::Exact, RayCastMethod::Cddt]
        );
        for m in RayCastMethod::ALL {
            assert_eq!(entry(*m).map(|e| e.name), Some(m.name()));
        }
        assert_eq!(entry(RayCastMethod::Auto).map(|e| e.name), None);
    }
}
