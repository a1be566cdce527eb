//! Likelihood peak analysis (paper section 5, Fig. 3): how dominant the best pose of a scan is.

use crate::error::{Error, Result};
use crate::geometry::Pose2;
use crate::sensor::{BeamSelection, LaserScan, ObservationModel, PoseSlice};

/// The result of [`peak_ratio`] for one selection.
#[derive(Debug, Clone, PartialEq)]
pub struct PeakAnalysis {
    /// Number of candidate poses P.
    pub poses: usize,
    /// `ℓ[s·P + p] = ln p(z_s | x_p, m)` (the model's combined log weight with the selected
    /// beams), row-major (scan, pose), S × P.
    pub log_likelihoods: Vec<f64>,
    /// Per scan, the pose index of the first peak: `argmax_p ℓ[s, p]` (lowest index on ties).
    pub first: Vec<usize>,
    /// Per scan, the pose index of the second peak: the argmax of `ℓ[s, p]` over the poses whose
    /// position lies farther than `min_separation` from the first peak's (`None` if there is no
    /// such pose).
    pub second: Vec<Option<usize>>,
    /// Per scan, `ln(L₁ / L₂) = ℓ[s, first] − ℓ[s, second] >= 0`, the log of the ratio of the
    /// first to the second peak of the likelihood (NaN without a second peak). Large: one pose
    /// dominates; the paper's Fig. 3 shows it falling as the sieve distance d grows.
    pub log_peak_ratio: Vec<f64>,
    /// Ray casts made.
    pub rays_cast: u64,
}

/// The likelihood of every scan at every candidate pose and the ratio of its first to its second
/// peak (paper Fig. 3, made precise): see [`PeakAnalysis`] for the definitions.
///
/// `scans` (S >= 1) are weighted by `model` at each of `poses` (P >= 1, `map_from_base`) with the
/// beams `selection.select(scan)` (the sieve, `BeamSelection::Sieve { d }`, for the paper's
/// figure; `d = 0` is the standard model). `min_separation` [m], finite, >= 0, keeps the second
/// peak from being a neighbour of the first on a dense pose grid (0: any other pose).
pub fn peak_ratio(
    model: &dyn ObservationModel,
    scans: &[LaserScan],
    poses: &[Pose2],
    selection: &BeamSelection,
    min_separation: f64,
) -> Result<PeakAnalysis> {
    if scans.is_empty() {
        return Err(Error::arg("scans", "need at least one scan"));
    }
    if poses.is_empty() {
        return Err(Error::arg("poses", "need at least one candidate pose"));
    }
    if !(min_separation.is_finite() && min_separation >= 0.0) {
        return Err(Error::arg(
            "min_separation",
            format!("must be finite and >= 0 [m], got {min_separation}"),
        ));
    }
    selection.validate()?;
    let x: Vec<f64> = poses.iter().map(|p| p.x).collect();
    let y: Vec<f64> = poses.iter().map(|p| p.y).collect();
    let yaw: Vec<f64> = poses.iter().map(|p| p.yaw).collect();
    let view = PoseSlice { x: &x, y: &y, yaw: &yaw };
    let n = poses.len();
    let mut ll = vec![0.0; scans.len() * n];
    let mut rays = 0;
    let mut first = Vec::with_capacity(scans.len());
    let mut second = Vec::with_capacity(scans.len());
    let mut ratio = Vec::with_capacity(scans.len());
    for (s, scan) in scans.iter().enumerate() {
        let beams = selection.select(scan);
        let row = &mut ll[s * n..(s + 1) * n];
        rays += model.log_likelihoods(scan, &beams, view, row);
        let best = argmax(row.iter().copied().enumerate());
        let sep2 = min_separation * min_separation;
        let (bx, by) = (x[best], y[best]);
        let runner = argmax_opt(
            row.iter()
                .copied()
                .enumerate()
                .filter(|&(p, _)| p != best && (x[p] - bx).powi(2) + (y[p] - by).powi(2) > sep2),
        );
        first.push(best);
        second.push(runner);
        ratio.push(runner.map_or(f64::NAN, |r| row[best] - row[r]));
    }
    Ok(PeakAnalysis {
        poses: n,
        log_likelihoods: ll,
        first,
        second,
        log_peak_ratio: ratio,
        rays_cast: rays,
    })
}

impl PeakAnalysis {
    /// The analyses of the same scans and poses under several selections, one after another:
    /// every per-scan vector concatenated (rows (selection, scan)), the ray casts summed.
    pub fn stacked(runs: Vec<PeakAnalysis>) -> PeakAnalysis {
        let poses = runs.first().map_or(0, |r| r.poses);
        let mut out = PeakAnalysis {
            poses,
            log_likelihoods: Vec::new(),
            first: Vec::new(),
            second: Vec::new(),
            log_peak_ratio: Vec::new(),
            rays_cast: 0,
        };
        for r in runs {
            out.log_likelihoods.extend(r.log_likelihoods);
            out.first.extend(r.first);
            out.second.extend(r.second);
            out.log_peak_ratio.extend(r.log_peak_ratio);
            out.rays_cast += r.rays_cast;
        }
        out
    }
}

/// Index of the largest value (NaN never wins; lowest index on ties; 0 for all-NaN).
fn argmax(it: impl Iterator<Item = (usize, f64)>) -> usize {
    argmax_opt(it).unwrap_or(0)
}

fn argmax_opt(it: impl Iterator<Item = (usize, f64)>) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (i, v) in it {
        if v.is_nan() {
            continue;
        }
        if best.is_none_or(|(_, b)| v > b) {
            best = Some((i, v));
        }
    }
    best.map(|(i, _)| i)
}
