//! Beam selection: which beams of a scan an observation model evaluates.
//!
//! The particle-independent selectors ([`BeamSelection`]) run once per scan, before any ray is
//! cast, so a rejected beam costs nothing. The adaptive beam sieve (paper eq. 13, NOTES §3) is
//! [`BeamSelection::Sieve`]. The belief-dependent distance filter of Fox, Burgard and Thrun
//! (1999) is [`DistanceFilter`]: it casts every candidate beam from every particle to decide.

mod distance_filter;
mod sieve;
mod stride;

use std::sync::Arc;

pub use distance_filter::{DistanceFilter, DistanceFilterParams};

use super::{BeamStatus, LaserScan, PoseSlice};
use crate::error::{Error, Result};
use crate::raycast::RayCaster;

/// A particle-independent beam selector.
///
/// Every selector maps a list of candidate beam indices (ascending) to a sub-list. [`select`]
/// starts from all beams `0..M` and returns only [`BeamStatus::Valid`] beams;
/// [`select_with_max_range`] also lets max-range readings through where the selector does
/// (the beam model has a `z_max` component for them; amcl's beam model evaluates them).
///
/// [`select`]: BeamSelection::select
/// [`select_with_max_range`]: BeamSelection::select_with_max_range
#[derive(Debug, Clone, PartialEq)]
pub enum BeamSelection {
    /// Every candidate (then only valid ones are returned).
    All,
    /// amcl's `max_beams` rule for the beam and likelihood_field models (`amcl_laser.cpp`):
    /// candidates at positions `0, s, 2s, …` with `s = max(1, (n − 1) / (max_beams − 1))` in
    /// integer division, `n` the number of candidates. `max_beams >= 2` (ROS `max_beams`).
    Stride {
        /// Upper bound on the beams kept [-], >= 2. ROS `max_beams`.
        max_beams: usize,
    },
    /// amcl's `max_beams` rule for the likelihood_field_prob model: positions `0, s, 2s, …`
    /// with `s = max(1, ceil(n / max_beams))`. `max_beams >= 1`.
    StrideCeil {
        /// Upper bound on the beams kept [-], >= 1. ROS `max_beams`.
        max_beams: usize,
    },
    /// The adaptive beam sieve (paper eq. 13): walk the candidates in scan order, accept the
    /// first valid beam, then accept a valid beam only if its 2D end point in the laser frame
    /// lies farther than `d` [m] from the end point of the last **accepted** beam. Invalid and
    /// max-range readings are neither accepted nor used as the reference. `d = 0` accepts
    /// every valid beam, exactly [`All`](BeamSelection::All) (even two beams with the same end
    /// point, which the strict test `‖e_k − e_last‖ > 0` alone would split).
    Sieve {
        /// Sieve distance [m], finite, >= 0. Config key `sieve_distance`.
        d: f64,
    },
    /// Apply the selectors in order, each on the output of the previous one (e.g.
    /// `[Stride, Sieve]`: stride then sieve; `[Sieve, Stride]`: sieve then cap the count).
    Chain(Vec<BeamSelection>),
}

impl BeamSelection {
    /// A validated [`BeamSelection::Sieve`].
    pub fn sieve(d: f64) -> Result<Self> {
        let s = BeamSelection::Sieve { d };
        s.validate()?;
        Ok(s)
    }

    /// A validated [`BeamSelection::Stride`].
    pub fn stride(max_beams: usize) -> Result<Self> {
        let s = BeamSelection::Stride { max_beams };
        s.validate()?;
        Ok(s)
    }

    /// Parses a selector by name with its parameter: `all`, `stride` (`max_beams`),
    /// `stride_ceil` (`max_beams`), `sieve` (`d`), `stride_sieve` (stride then sieve),
    /// `sieve_cap` (sieve then stride to at most `max_beams`).
    pub fn from_name(name: &str, d: f64, max_beams: usize) -> Result<Self> {
        let s = match name {
            "all" => BeamSelection::All,
            "stride" => BeamSelection::Stride { max_beams },
            "stride_ceil" => BeamSelection::StrideCeil { max_beams },
            "sieve" => BeamSelection::Sieve { d },
            "stride_sieve" => BeamSelection::Chain(vec![
                BeamSelection::Stride { max_beams },
                BeamSelection::Sieve { d },
            ]),
            "sieve_cap" => BeamSelection::Chain(vec![
                BeamSelection::Sieve { d },
                BeamSelection::Stride { max_beams },
            ]),
            other => {
                return Err(Error::config(
                    "beam_selection",
                    format!(
                        "unknown selector `{other}`, expected all, stride, stride_ceil, sieve, \
                         stride_sieve or sieve_cap (distance_filter depends on the belief: \
                         use DistanceFilter)"
                    ),
                ))
            }
        };
        s.validate()?;
        Ok(s)
    }

    /// Checks the parameters (nav2 key names in the errors).
    pub fn validate(&self) -> Result<()> {
        match self {
            BeamSelection::All => Ok(()),
            BeamSelection::Stride { max_beams } if *max_beams < 2 => Err(Error::config(
                "max_beams",
                format!("must be >= 2 (amcl divides by max_beams - 1), got {max_beams}"),
            )),
            BeamSelection::StrideCeil { max_beams } if *max_beams < 1 => {
                Err(Error::config("max_beams", format!("must be >= 1, got {max_beams}")))
            }
            BeamSelection::Stride { .. } | BeamSelection::StrideCeil { .. } => Ok(()),
            BeamSelection::Sieve { d } => {
                if d.is_finite() && *d >= 0.0 {
                    Ok(())
                } else {
                    Err(Error::config(
                        "sieve_distance",
                        format!("must be finite and >= 0 [m], got {d}"),
                    ))
                }
            }
            BeamSelection::Chain(steps) => steps.iter().try_for_each(|s| s.validate()),
        }
    }

    /// The selected beams (ascending indices), valid beams only.
    pub fn select(&self, scan: &LaserScan) -> Vec<usize> {
        self.select_keeping(scan, false)
    }

    /// The selected beams (ascending indices), valid and max-range beams where the selector
    /// passes them (`All` and `Stride` do; the sieve never accepts a max-range reading).
    pub fn select_with_max_range(&self, scan: &LaserScan) -> Vec<usize> {
        self.select_keeping(scan, true)
    }

    /// [`select_with_max_range`](Self::select_with_max_range) when `keep_max_range`, else
    /// [`select`](Self::select).
    pub fn select_keeping(&self, scan: &LaserScan, keep_max_range: bool) -> Vec<usize> {
        let all: Vec<usize> = (0..scan.len()).collect();
        let mut out = self.apply(scan, &all);
        let status = scan.status();
        out.retain(|&k| match status[k] {
            BeamStatus::Valid => true,
            BeamStatus::MaxRange => keep_max_range,
            BeamStatus::Invalid => false,
        });
        out
    }

    /// Applies this selector to `candidates` (ascending indices into `scan`, each `< M`).
    /// The output may still hold invalid or max-range beams where the selector keeps them
    /// (strides do; the sieve does not).
    pub fn apply(&self, scan: &LaserScan, candidates: &[usize]) -> Vec<usize> {
        match self {
            BeamSelection::All => candidates.to_vec(),
            BeamSelection::Stride { max_beams } => stride::floor(candidates, *max_beams),
            BeamSelection::StrideCeil { max_beams } => stride::ceil(candidates, *max_beams),
            BeamSelection::Sieve { d } => sieve::sieve(scan, candidates, *d),
            BeamSelection::Chain(steps) => {
                let mut cur = candidates.to_vec();
                for s in steps {
                    cur = s.apply(scan, &cur);
                }
                cur
            }
        }
    }
}

/// The beam selectors by name (`beam_selection`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SelectorKind {
    /// Every valid beam.
    All,
    /// amcl's `max_beams` stride for the model (the floor rule, or the ceiling rule for the
    /// models whose registry entry asks for it, as amcl's `likelihood_field_prob` does).
    Stride,
    /// amcl likelihood_field_prob's ceiling stride.
    StrideCeil,
    /// The adaptive beam sieve (paper eq. 13).
    Sieve,
    /// Stride, then sieve.
    StrideSieve,
    /// Sieve, then stride to at most `max_beams`.
    SieveCap,
    /// The distance filter of Fox, Burgard and Thrun (1999) over all beams.
    DistanceFilter,
}

impl crate::config::NamedEnum for SelectorKind {
    const VARIANTS: &'static [(Self, &'static [&'static str])] = &[
        (SelectorKind::All, &["all"]),
        (SelectorKind::Stride, &["stride"]),
        (SelectorKind::StrideCeil, &["stride_ceil"]),
        (SelectorKind::Sieve, &["sieve"]),
        (SelectorKind::StrideSieve, &["stride_sieve"]),
        (SelectorKind::SieveCap, &["sieve_cap"]),
        (SelectorKind::DistanceFilter, &["distance_filter"]),
    ];
}
crate::impl_config_enum!(SelectorKind);

crate::params! {
    /// Which beams the observation model evaluates (ours; amcl has only `max_beams`).
    pub struct SelectionParams {
        check = crate::config::no_check;
        /// Which beams are evaluated: `stride` is amcl's `max_beams` rule (with
        /// `likelihood_field_prob`, amcl's ceiling variant, as amcl); `sieve` is the paper's
        /// eq. 13; `sieve_cap` (the default; amcl `stride`) the sieve, then amcl's stride of
        /// `max_beams` over the beams it kept (fewer than 2 × `max_beams`, so that a dense
        /// laser's cost stays bounded);
        /// `distance_filter` (Fox, Burgard, Thrun 1999) runs on all valid beams and its ray
        /// casts are counted. With the likelihood field the sieve beat amcl's stride on Wean Hall
        /// and mit-csail and tied on intel (docs/real_data.md, the paper's question).
        beam_selection: SelectorKind = SelectorKind::SieveCap
            => crate::config::Key::new("beam_selection")
                .choices(<SelectorKind as crate::config::NamedEnum>::choices),
        /// The `stride` selectors' beam count (amcl's rule: step `(M−1)//(max_beams−1)`, so up
        /// to `max_beams + 1` beams), and the count above which `sieve_cap` strides the beams
        /// the sieve kept.
        max_beams: usize = 60
            => crate::config::Key::new("max_beams").aliases(&["laser_max_beams"])
                .ros1_named("laser_max_beams", "30").unit("beams").closed(2.0, 1e9),
        /// The sieve's `d` (paper eq. 13; 0 keeps every valid beam). 0.3 m, about 1.5
        /// `sigma_hit`, was best or within noise of the best on every shared real log with
        /// either model (the paper's simulated rooms: 0.7 m with the beam model).
        sieve_distance: f64 = 0.3
            => crate::config::Key::new("sieve_distance").unit("m").at_least(0.0),
        /// The distance filter's rejection threshold γ.
        distance_filter_gamma: f64 = 0.99
            => crate::config::Key::new("distance_filter_gamma").open(0.0, 1.0),
    }
}

/// A beam selector ready to run: particle-independent, belief-dependent, or given indices.
#[derive(Debug, Clone, PartialEq)]
pub enum Selector {
    /// A particle-independent selector.
    Beams(BeamSelection),
    /// The distance filter over all beams (casts every candidate from every particle).
    DistanceFilter(DistanceFilterParams),
    /// These beams (ascending, each `< M`; checked against the scan).
    Indices(Vec<usize>),
}

impl Selector {
    /// The selector `params` name. `stride` resolves to `stride_kind` (the model's
    /// variant of amcl's rule); `sigma` [m] is the distance filter's σ (the model's
    /// `sigma_hit`).
    pub fn new(params: &SelectionParams, stride_kind: SelectorKind, sigma: f64) -> Result<Self> {
        let (d, m) = (params.sieve_distance, params.max_beams);
        let kind = match params.beam_selection {
            SelectorKind::Stride => stride_kind,
            k => k,
        };
        Ok(match kind {
            SelectorKind::DistanceFilter => {
                let p = DistanceFilterParams { gamma: params.distance_filter_gamma, sigma };
                if !(sigma.is_finite() && sigma > 0.0) {
                    return Err(Error::config("sigma_hit", format!("must be > 0, got {sigma}")));
                }
                Selector::DistanceFilter(p)
            }
            k => {
                let name = crate::config::NamedEnum::name(k);
                Selector::Beams(BeamSelection::from_name(name, d, m)?)
            }
        })
    }

    /// The beams listed in `indices` (checked against the scan when selecting); a negative
    /// index is an error naming `select`.
    pub fn indices(indices: &[i64]) -> Result<Self> {
        let idx = indices.iter().map(|&k| {
            usize::try_from(k).map_err(|_| Error::arg("select", format!("beam index {k} < 0")))
        });
        Ok(Selector::Indices(idx.collect::<Result<_>>()?))
    }

    /// Whether selecting needs a ray caster (the distance filter).
    pub fn needs_caster(&self) -> bool {
        matches!(self, Selector::DistanceFilter(_))
    }

    /// Whether the choice depends on the belief (the distance filter's `poses` and
    /// `weights`); the others look at the scan only.
    pub fn reads_belief(&self) -> bool {
        matches!(self, Selector::DistanceFilter(_))
    }

    /// The beams of `scan` to evaluate, and the ray casts made to choose them. `keep_max_range`:
    /// the model evaluates max-range readings (the beam model), so they pass where the selector
    /// lets them. `poses`/`weights` (the belief, weights normalised or not; empty = uniform) and
    /// `caster` are used by the distance filter only.
    ///
    /// Errors: an index out of range ([`Error::InvalidArgument`] `select`); the distance filter
    /// without a caster or with weights of the wrong length.
    pub fn select(
        &self,
        scan: &LaserScan,
        keep_max_range: bool,
        poses: PoseSlice<'_>,
        weights: &[f64],
        caster: Option<&Arc<dyn RayCaster>>,
    ) -> Result<(Vec<usize>, u64)> {
        let pick = |s: &BeamSelection| s.select_keeping(scan, keep_max_range);
        match self {
            Selector::Beams(s) => Ok((pick(s), 0)),
            Selector::Indices(idx) => {
                if let Some(&k) = idx.iter().find(|&&k| k >= scan.len()) {
                    return Err(Error::arg(
                        "select",
                        format!("beam index {k} out of range 0..{}", scan.len()),
                    ));
                }
                Ok((idx.clone(), 0))
            }
            Selector::DistanceFilter(p) => {
                let caster = caster.ok_or_else(|| {
                    Error::config("beam_selection", "the distance filter needs a ray caster")
                })?;
                let uniform;
                let w = if weights.is_empty() {
                    uniform = vec![1.0; poses.len()];
                    &uniform[..]
                } else {
                    weights
                };
                let candidates = pick(&BeamSelection::All);
                DistanceFilter::new(*p, Arc::clone(caster))?.select(scan, &candidates, poses, w)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::scan_along;

    #[test]
    fn chains_compose_in_order() {
        // 9 beams along +x with ranges 0, 0.1, …, 0.8.
        let r: Vec<f32> = (0..9).map(|i| i as f32 * 0.1).collect();
        let s = scan_along(r, 0.0, std::f64::consts::TAU);
        // Stride 5 (step 8/4 = 2): 0, 2, 4, 6, 8 (ranges 0, .2, .4, .6, .8); then sieve
        // d = 0.3: 0 (0.0), 4 (0.4 > 0.3), 8 (0.8 - 0.4 = 0.4 > 0.3).
        let c = BeamSelection::from_name("stride_sieve", 0.3, 5).unwrap();
        assert_eq!(c.select(&s), vec![0, 4, 8]);
        // Sieve d = 0.15 first: 0, 2, 4, 6, 8 (each 0.2 apart); cap to 3 (step 4/2 = 2):
        // 0, 4, 8.
        let c = BeamSelection::from_name("sieve_cap", 0.15, 3).unwrap();
        assert_eq!(c.select(&s), vec![0, 4, 8]);
        assert!(BeamSelection::from_name("sieve", -0.1, 2).is_err());
        assert!(BeamSelection::from_name("distance_filter", 0.1, 2).is_err());
    }
}
