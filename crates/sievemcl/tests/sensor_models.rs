//! Closed-form checks of the observation models on tiny hand-made grids: every expected value
//! is derived by hand in the comments and recomputed here from elementary functions.

use std::f64::consts::{FRAC_PI_2, PI};
use std::sync::Arc;

use sievemcl::raycast::{ExactCaster, ObstaclePolicy, RayCaster};
use sievemcl::sensor::{
    hit_normaliser, short_normaliser, BeamModel, BeamModelParams, BeamSelection, BeamSkipParams,
    Combine, DistanceFilter, DistanceFilterParams, FieldDistance, LaserScan, LikelihoodField,
    LikelihoodFieldParams, LikelihoodFieldProb, LikelihoodFieldProbParams, Normaliser,
    NormaliserTable, ObservationModel, PoseSlice, SurfaceBand,
};
use sievemcl::{Error, OccupancyGrid, Pose2};

/// Φ has no closed form and std has no erf; the tests use the
/// values of Φ quoted from tables: Φ(1) = 0.841344746068543, and Φ(x) < 1e-27 for x <= −11.
const PHI_1: f64 = 0.841_344_746_068_543;
const INV_SQRT_2PI: f64 = 0.398_942_280_401_432_7;

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1.0)
}

/// 10 × 3 cells of 1 m, origin (0, 0); column 6 occupied (x in [6, 7)).
fn wall_grid() -> OccupancyGrid {
    let mut data = vec![0i8; 30];
    for row in 0..3 {
        data[row * 10 + 6] = 100;
    }
    OccupancyGrid::new(10, 3, 1.0, Pose2::IDENTITY, data).unwrap()
}

fn exact(grid: &OccupancyGrid, max_range: f64) -> Arc<ExactCaster> {
    Arc::new(ExactCaster::new(grid, max_range, ObstaclePolicy::default()).unwrap())
}

fn one_pose(p: Pose2) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    (vec![p.x], vec![p.y], vec![p.yaw])
}

#[test]
fn beam_model_closed_form() {
    let grid = wall_grid();
    // Laser at the base, base at (0.5, 1.5) facing +x. range_max = z_max = 6 m.
    // Beam 0 (angle 0): the ray enters the wall at x = 6: z* = 5.5; measured z = 5.0.
    // Beam 1 (angle π/2): the ray leaves the grid (top edge y = 3, off-map is an obstacle):
    //   z* = 1.5; the reading is +inf, a max-range reading (z = z_max = 6).
    // Beam 2: NaN, invalid: not evaluated, no ray cast.
    let scan = LaserScan::new(
        vec![5.0, f32::INFINITY, f32::NAN],
        0.0,
        FRAC_PI_2,
        0.0,
        6.0,
        Pose2::IDENTITY,
    )
    .unwrap();
    let params = BeamModelParams {
        z_hit: 0.7,
        z_short: 0.1,
        z_max: 0.1,
        z_rand: 0.1,
        sigma_hit: 0.5,
        lambda_short: 0.5,
        ..BeamModelParams::default()
    };
    let (s, lam, zmax) = (0.5, 0.5, 6.0);
    // Beam 0: η_hit = 1 / (Φ((6 − 5.5)/0.5) − Φ(−5.5/0.5)) = 1 / (Φ(1) − Φ(−11)) ≈ 1/Φ(1).
    //   p_hit = η_hit · exp(−(5 − 5.5)²/(2·0.25)) / (0.5·√(2π)) = η_hit · e^{−1/2} / (0.5√(2π)).
    //   p_short = λ e^{−λ·5} / (1 − e^{−λ·5.5}) = 0.5 e^{−2.5} / (1 − e^{−2.75}) (5 <= 5.5).
    //   p_max = 0; p_rand = 1/6.
    let eta0 = 1.0 / PHI_1;
    let p_hit0 = eta0 * (-0.5f64).exp() * INV_SQRT_2PI / s;
    let p_short0 = lam * (-2.5f64).exp() / (1.0 - (-2.75f64).exp());
    let p0 = 0.7 * p_hit0 + 0.1 * p_short0 + 0.1 / zmax;
    assert!(close(p0, 0.7 * 0.575_200 + 0.1 * 0.043_845_4 + 0.016_666_7, 1e-6), "{p0}");
    // Beam 1 (z = 6, z* = 1.5): η_hit = 1/(Φ(9) − Φ(−3)) = 1/(1 − 0.0013499) (Φ(9) = 1 − 1e-19);
    //   p_hit = η_hit · exp(−4.5²/0.5) / (0.5√(2π)) = η_hit · e^{−40.5} / (0.5√(2π));
    //   p_short = 0 (6 > 1.5); p_max = 1; p_rand = 0 (a max-range reading).
    let eta1 = 1.0 / (1.0 - 0.001_349_898_031_630_1);
    let p1 = 0.7 * eta1 * (-40.5f64).exp() * INV_SQRT_2PI / s + 0.1;

    let caster = exact(&grid, 6.0);
    let base = Pose2::new(0.5, 1.5, 0.0);
    for normaliser in [Normaliser::Exact, Normaliser::Tabulated] {
        let model = BeamModel::new(params, caster.clone(), Combine::PRODUCT)
            .unwrap()
            .with_normaliser(normaliser);
        let (ps, rays) = model.beam_likelihoods(&scan, base);
        assert_eq!(rays, 2);
        assert!(close(ps[0], p0, 1e-12), "{} vs {p0}", ps[0]);
        assert!(close(ps[1], p1, 1e-12), "{} vs {p1}", ps[1]);
        assert!(ps[2].is_nan());

        let (x, y, yaw) = one_pose(base);
        let poses = PoseSlice { x: &x, y: &y, yaw: &yaw };
        let beams = BeamSelection::All.select_with_max_range(&scan);
        assert_eq!(beams, vec![0, 1]);
        let tol = if normaliser == Normaliser::Exact { 1e-12 } else { 2e-4 };
        for (combine, expected) in [
            // Product: ln p0 + ln p1.
            (Combine::PRODUCT, p0.ln() + p1.ln()),
            // Tempered: 0.5 (ln p0 + ln p1).
            (Combine::Product { temper: 0.5 }, 0.5 * (p0.ln() + p1.ln())),
            // amcl: ln(1 + p0³ + p1³).
            (Combine::AmclCubicSum, (1.0 + p0.powi(3) + p1.powi(3)).ln()),
        ] {
            let m = BeamModel::new(params, caster.clone(), combine)
                .unwrap()
                .with_normaliser(normaliser);
            let mut out = [0.0];
            let rays = m.log_likelihoods(&scan, &[0, 1, 2], poses, &mut out);
            assert_eq!(rays, 2, "the invalid beam costs no cast");
            assert!(
                close(out[0], expected, tol),
                "{combine:?} {normaliser:?}: {} vs {expected}",
                out[0]
            );
        }
    }
}

#[test]
fn beam_model_validation_names_keys() {
    let grid = wall_grid();
    let c: Arc<dyn RayCaster> = exact(&grid, 6.0);
    // Weights that do not sum to 1 (ROS 1 amcl's defaults sum to 1.15) are divided by their
    // sum: 0.5 / 0.7, 0.1 / 0.7, 0.05 / 0.7, 0.05 / 0.7.
    let off = BeamModelParams { z_hit: 0.5, ..Default::default() }; // sums to 0.7
    let m = BeamModel::new(off, c.clone(), Combine::PRODUCT).unwrap();
    let p = m.params();
    assert!((p.z_hit - 0.5 / 0.7).abs() < 1e-15 && (p.z_short - 0.1 / 0.7).abs() < 1e-15);
    assert!((p.z_hit + p.z_short + p.z_max + p.z_rand - 1.0).abs() < 1e-12);
    let zero = BeamModelParams { z_hit: 0.0, z_short: 0.0, z_max: 0.0, z_rand: 0.0, ..off };
    let e = BeamModel::new(zero, c.clone(), Combine::PRODUCT).unwrap_err();
    assert!(matches!(e, Error::Config { ref key, .. } if key == "z_hit"), "{e}");
    let bad = BeamModelParams { z_rand: 1.5, ..Default::default() };
    let e = BeamModel::new(bad, c.clone(), Combine::PRODUCT).unwrap_err();
    assert!(matches!(e, Error::Config { ref key, .. } if key == "z_rand"), "{e}");
    let bad = BeamModelParams { sigma_hit: 0.0, ..Default::default() };
    let e = BeamModel::new(bad, c.clone(), Combine::PRODUCT).unwrap_err();
    assert!(matches!(e, Error::Config { ref key, .. } if key == "sigma_hit"));
    let bad = BeamModelParams { lambda_short: -1.0, ..Default::default() };
    let e = BeamModel::new(bad, c.clone(), Combine::PRODUCT).unwrap_err();
    assert!(matches!(e, Error::Config { ref key, .. } if key == "lambda_short"));
    let e = BeamModel::new(BeamModelParams::default(), c, Combine::Product { temper: 0.0 })
        .unwrap_err();
    assert!(matches!(e, Error::Config { ref key, .. } if key == "temper"));
}

/// 5 × 5 cells of 1 m, origin (0, 0); cell (4, 2) occupied.
fn dot_grid() -> OccupancyGrid {
    let mut data = vec![0i8; 25];
    data[2 * 5 + 4] = 100;
    OccupancyGrid::new(5, 5, 1.0, Pose2::IDENTITY, data).unwrap()
}

/// amcl's centre-to-centre field, for parity (`likelihood_field_distance: cell_centre`).
const CENTRE: FieldDistance = FieldDistance::CellCentre;

/// The likelihood field the closed forms on [`dot_grid`] are worked out for: z_hit 0.6,
/// z_rand 0.4, σ 0.5 m, distances cut at 2 m, the rest the defaults.
fn dot_field() -> LikelihoodFieldParams {
    LikelihoodFieldParams {
        z_hit: 0.6,
        z_rand: 0.4,
        sigma_hit: 0.5,
        max_dist: 2.0,
        ..Default::default()
    }
}

#[test]
fn likelihood_field_closed_form() {
    // amcl parity: the cell-centre field.
    let grid = dot_grid();
    let params = dot_field();
    // range_max = z_max = 5. Laser at (0.5, 2.5) facing +x (built from a rotated base and a
    // rotated mount: base (1.5, 2.5, π/2), base_from_laser (0, 1, −π/2): the laser sits at
    // (1.5, 2.5) + R(π/2)(0, 1) = (0.5, 2.5) with yaw 0).
    // Beam 0, angle 0, z = 3: end point (3.5, 2.5), cell (3, 2); nearest obstacle centre
    //   (4.5, 2.5) is 1 m away: p0 = 0.6 e^{−1/(2·0.25)} + 0.4/5 = 0.6 e^{−2} + 0.08.
    // Beam 1, angle π/2, z = 1: end point (0.5, 3.5), cell (0, 3): √(4² + 1²) = 4.12 m,
    //   truncated to 2: p1 = 0.6 e^{−4/0.5} + 0.08 = 0.6 e^{−8} + 0.08.
    // Beam 2, angle π, z = 2: end point (−1.5, 2.5), off the map: max_dist: p2 = p1.
    // Beam 3, angle 3π/2, z = 5 = range_max: a max-range reading, skipped (NaN).
    let scan = LaserScan::new(
        vec![3.0, 1.0, 2.0, 5.0],
        0.0,
        FRAC_PI_2,
        0.0,
        5.0,
        Pose2::new(0.0, 1.0, -FRAC_PI_2),
    )
    .unwrap();
    let base = Pose2::new(1.5, 2.5, FRAC_PI_2);
    let p0 = 0.6 * (-2.0f64).exp() + 0.08;
    let p1 = 0.6 * (-8.0f64).exp() + 0.08;
    let lf = LikelihoodField::with_distance(&grid, params, CENTRE, Combine::PRODUCT).unwrap();
    let ps = lf.beam_likelihoods(&scan, base);
    assert!(
        close(ps[0], p0, 1e-12) && close(ps[1], p1, 1e-12) && close(ps[2], p1, 1e-12),
        "{ps:?}"
    );
    assert!(ps[3].is_nan());

    let (x, y, yaw) = one_pose(base);
    let poses = PoseSlice { x: &x, y: &y, yaw: &yaw };
    // The per-cell table is f32: relative error ~6e-8 per term.
    for (combine, expected) in [
        (Combine::PRODUCT, p0.ln() + 2.0 * p1.ln()),
        (Combine::Product { temper: 0.25 }, 0.25 * (p0.ln() + 2.0 * p1.ln())),
        (Combine::AmclCubicSum, (1.0 + p0.powi(3) + 2.0 * p1.powi(3)).ln()),
    ] {
        let m = LikelihoodField::with_distance(&grid, params, CENTRE, combine).unwrap();
        let mut out = [0.0];
        let rays = m.log_likelihoods(&scan, &[0, 1, 2, 3], poses, &mut out);
        assert_eq!(rays, 0);
        assert!(close(out[0], expected, 1e-6), "{combine:?}: {} vs {expected}", out[0]);
    }
    // Normalised Gaussian (Thrun table 6.3): p0 = 0.6 e^{−2}/(0.5√(2π)) + 0.08.
    let norm = LikelihoodField::with_distance(
        &grid,
        LikelihoodFieldParams { normalize_gaussian: true, ..params },
        CENTRE,
        Combine::PRODUCT,
    )
    .unwrap();
    let ps = norm.beam_likelihoods(&scan, base);
    assert!(close(ps[0], 0.6 * (-2.0f64).exp() * INV_SQRT_2PI / 0.5 + 0.08, 1e-12));

    let e = LikelihoodField::new(
        &grid,
        LikelihoodFieldParams { max_dist: 0.0, ..params },
        Combine::PRODUCT,
    )
    .unwrap_err();
    assert!(matches!(e, Error::Config { ref key, .. } if key == "laser_likelihood_max_dist"));
}

#[test]
fn likelihood_field_surface_closed_form() {
    // The surface field: distance to the obstacle's faces, sampled at sub-cell centres (half a
    // cell apart: (i + ½)/2 cells). Dot grid, 1 m cells: obstacle cell (4, 2) = [4, 5] × [2, 3];
    // its faces are x = 4, y = 2 and y = 3 (x = 5 is the grid border, no face).
    let grid = dot_grid();
    let params = LikelihoodFieldParams {
        distance: FieldDistance::Surface,
        // The plain surface field, whatever the filter's state (`auto` is tested in the crate).
        surface_band: SurfaceBand::Fixed,
        surface_tolerance: 0.0,
        ..dot_field()
    };
    // Laser at (0.75, 2.25) facing +x (a sample centre's row); beams at 0 and π, range_max 5.
    // Beam 0, z = 3: end (3.75, 2.25), a sample centre 0.25 in front of the face x = 4:
    //   p = 0.6 e^{−0.25²/(2·0.5²)} + 0.08 = 0.6 e^{−1/8} + 0.08.
    // Beam 1, z = 0.5: end (0.25, 2.25), 3.75 from the face x = 4, truncated to 2:
    //   p = 0.6 e^{−8} + 0.08.
    // Second scan, beam 0, z = 4: end (4.75, 2.25), inside the obstacle, 0.25 deep behind the
    //   face y = 2 (0.75 behind x = 4 and y = 3): the depth costs what the gap costs, p as above.
    let base = Pose2::new(0.75, 2.25, 0.0);
    let front = LaserScan::new(vec![3.0, 0.5], 0.0, PI, 0.0, 5.0, Pose2::IDENTITY).unwrap();
    let inside = LaserScan::new(vec![4.0, 0.5], 0.0, PI, 0.0, 5.0, Pose2::IDENTITY).unwrap();
    let p_near = 0.6 * (-0.125f64).exp() + 0.08;
    let p_far = 0.6 * (-8.0f64).exp() + 0.08;
    let lf = LikelihoodField::new(&grid, params, Combine::PRODUCT).unwrap();
    assert_eq!(lf.distance(), FieldDistance::Surface);
    for scan in [&front, &inside] {
        let ps = lf.beam_likelihoods(scan, base);
        assert!(close(ps[0], p_near, 1e-12) && close(ps[1], p_far, 1e-12), "{ps:?}");
    }
    assert!(close(lf.distance_at(3.75, 2.25), 0.25, 1e-12));
    assert!(close(lf.distance_at(4.75, 2.25), 0.25, 1e-12));
    // A fixed band of one cell behind the face and half a cell in front: both end points lie
    // in it (distance 0); one 0.75 in front is 0.25 from the band's edge.
    let banded = LikelihoodField::new(
        &grid,
        LikelihoodFieldParams { surface_tolerance: 1.0, ..params },
        Combine::PRODUCT,
    )
    .unwrap();
    let q = 2.0 / 131070.0;
    assert!(banded.distance_at(3.75, 2.25) <= q && banded.distance_at(4.75, 2.25) <= q);
    assert!(close(banded.distance_at(3.25, 2.25), 0.25, q));
    assert!(close(banded.distance_at(0.25, 2.25), 2.0, q));
    let (x, y, yaw) = one_pose(base);
    let poses = PoseSlice { x: &x, y: &y, yaw: &yaw };
    // The per-sample table is f32: relative error ~6e-8 per term.
    for (combine, expected) in [
        (Combine::PRODUCT, p_near.ln() + p_far.ln()),
        (Combine::AmclCubicSum, (1.0 + p_near.powi(3) + p_far.powi(3)).ln()),
    ] {
        let m = LikelihoodField::new(&grid, params, combine).unwrap();
        for scan in [&front, &inside] {
            let mut out = [0.0];
            m.log_likelihoods(scan, &[0, 1], poses, &mut out);
            assert!(close(out[0], expected, 1e-6), "{combine:?}: {} vs {expected}", out[0]);
        }
    }
    // amcl's field at the same end points: 1 m from (3, 2)'s centre to (4, 2)'s, and 0 inside.
    let centre = LikelihoodField::with_distance(&grid, params, CENTRE, Combine::PRODUCT).unwrap();
    let p_centre = 0.6 * (-2.0f64).exp() + 0.08;
    assert!(close(centre.beam_likelihoods(&front, base)[0], p_centre, 1e-12));
    assert!(close(centre.beam_likelihoods(&inside, base)[0], 0.68, 1e-12));
}

#[test]
fn likelihood_field_prob_beam_skipping() {
    // amcl parity: the cell-centre field.
    let grid = dot_grid();
    let field = dot_field();
    // Laser at (0.5, 2.5) facing +x; three beams (angle step π/2): beam 0 ends at (4.5, 2.5),
    // inside the obstacle cell (distance 0 < beam_skip_distance 0.5): it agrees with the map
    // for every particle; beams 1 (end (0.5, 3.5), 2 m after truncation) and 2 (off the map)
    // agree for none. Ten particles at the same pose: counts 10, 0, 0 of 10.
    let scan =
        LaserScan::new(vec![4.0, 1.0, 2.0], 0.0, FRAC_PI_2, 0.0, 5.0, Pose2::IDENTITY).unwrap();
    let (x, y, yaw) = (vec![0.5; 10], vec![2.5; 10], vec![0.0; 10]);
    let poses = PoseSlice { x: &x, y: &y, yaw: &yaw };
    let p0: f64 = 0.6 + 0.08; // distance 0: e^0 = 1.
    let p1 = 0.6 * (-8.0f64).exp() + 0.08;
    let skip = BeamSkipParams { do_beamskip: true, ..Default::default() };
    let params = LikelihoodFieldProbParams { field, skip };
    let with_skip = |skip| LikelihoodFieldProbParams { skip, ..params };
    let m = LikelihoodFieldProb::with_distance(&grid, params, CENTRE, Combine::PRODUCT).unwrap();
    // Fractions 1.0 > 0.3 (kept), 0, 0 (skipped); 2 skipped < 3 × 0.9 = 2.7: no fallback.
    assert_eq!(m.integrated_beams(&scan, &[0, 1, 2], poses, true), vec![0]);
    let mut out = vec![0.0; 10];
    m.log_likelihoods(&scan, &[0, 1, 2], poses, &mut out);
    assert!(out.iter().all(|&o| close(o, p0.ln(), 1e-6)), "{out:?}");
    // Not converged: amcl integrates every beam.
    m.log_likelihoods_converged(&scan, &[0, 1, 2], poses, false, &mut out);
    assert!(close(out[0], p0.ln() + 2.0 * p1.ln(), 1e-6));
    // Error threshold 0.5: 2 skipped >= 3 × 0.5 = 1.5: fall back to all beams.
    let lenient = with_skip(BeamSkipParams { beam_skip_error_threshold: 0.5, ..skip });
    let fallback =
        LikelihoodFieldProb::with_distance(&grid, lenient, CENTRE, Combine::PRODUCT).unwrap();
    fallback.log_likelihoods(&scan, &[0, 1, 2], poses, &mut out);
    assert!(close(out[0], p0.ln() + 2.0 * p1.ln(), 1e-6));
    let bad = with_skip(BeamSkipParams { beam_skip_threshold: 1.5, ..skip });
    let e = LikelihoodFieldProb::new(&grid, bad, Combine::PRODUCT).unwrap_err();
    assert!(matches!(e, Error::Config { ref key, .. } if key == "beam_skip_threshold"));
}

/// A 4 m × 4 m room (0.05 m cells) walled on all sides.
fn room() -> OccupancyGrid {
    let n = 80;
    let mut data = vec![0i8; n * n];
    for i in 0..n {
        data[i] = 100;
        data[(n - 1) * n + i] = 100;
        data[i * n] = 100;
        data[i * n + n - 1] = 100;
    }
    OccupancyGrid::new(n, n, 0.05, Pose2::IDENTITY, data).unwrap()
}

#[test]
fn distance_filter_rejects_beams_shortened_by_unmodeled_obstacle() {
    let grid = room();
    let caster = exact(&grid, 8.0);
    let truth = Pose2::new(2.0, 2.0, 0.3);
    let m = 72;
    let inc = 2.0 * PI / m as f64;
    // The true ranges, then an unmodeled box 0.4 m in front of beams 10..=15.
    let mut ranges: Vec<f32> =
        (0..m).map(|k| caster.cast(truth.x, truth.y, truth.yaw + k as f64 * inc)).collect();
    for r in &mut ranges[10..=15] {
        *r = 0.4;
    }
    ranges[20] = f32::INFINITY; // a max-range reading: never "short", kept.
    ranges[21] = f32::NAN; // invalid: dropped.
    let scan = LaserScan::new(ranges, 0.0, inc, 0.0, 8.0, Pose2::IDENTITY).unwrap();
    // 50 particles within ±2 cm of the truth, equal weights.
    let n = 50;
    let x: Vec<f64> = (0..n).map(|i| truth.x + 0.02 * ((i % 5) as f64 - 2.0) / 2.0).collect();
    let y: Vec<f64> = (0..n).map(|i| truth.y + 0.02 * ((i / 5 % 5) as f64 - 2.0) / 2.0).collect();
    let yaw = vec![truth.yaw; n];
    let w = vec![1.0; n];
    let poses = PoseSlice { x: &x, y: &y, yaw: &yaw };
    let filter =
        DistanceFilter::new(DistanceFilterParams { gamma: 0.99, sigma: 0.05 }, caster).unwrap();
    let candidates: Vec<usize> = (0..m).collect();
    let (kept, rays) = filter.select(&scan, &candidates, poses, &w).unwrap();
    // Shortened beams: z* ≈ 1.6-2.4 m vs z = 0.4 m: Φ((z* − z)/σ) = Φ(> 20) = 1 > γ: rejected.
    // Unperturbed beams: z* within ±2 cm of z, Φ ≲ Φ(0.6) = 0.73 <= γ: kept.
    let expected: Vec<usize> = (0..m).filter(|k| !(10..=15).contains(k) && *k != 21).collect();
    assert_eq!(kept, expected);
    // One cast per (valid candidate beam, particle): 70 valid beams × 50 particles.
    assert_eq!(rays, 70 * 50);
    let e = filter.select(&scan, &candidates, poses, &w[..3]).unwrap_err();
    assert!(matches!(e, Error::InvalidArgument { .. }));
}

#[test]
fn results_do_not_depend_on_thread_count() {
    let grid = room();
    let caster = exact(&grid, 8.0);
    let m = 90;
    let inc = 2.0 * PI / m as f64;
    let ranges: Vec<f32> = (0..m).map(|k| caster.cast(1.3, 2.1, k as f64 * inc) + 0.03).collect();
    let scan = LaserScan::new(ranges, 0.0, inc, 0.0, 8.0, Pose2::new(0.1, 0.0, 0.05)).unwrap();
    let n = 1000; // several chunks of 256
    let x: Vec<f64> = (0..n).map(|i| 0.5 + 3.0 * ((i * 37 % 101) as f64 / 101.0)).collect();
    let y: Vec<f64> = (0..n).map(|i| 0.5 + 3.0 * ((i * 53 % 97) as f64 / 97.0)).collect();
    let yaw: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin() * 3.0).collect();
    let poses = PoseSlice { x: &x, y: &y, yaw: &yaw };
    let beams = BeamSelection::Sieve { d: 0.3 }.select(&scan);
    let models: Vec<Box<dyn ObservationModel>> = vec![
        Box::new(
            BeamModel::new(BeamModelParams::default(), caster.clone(), Combine::PRODUCT).unwrap(),
        ),
        Box::new(
            LikelihoodField::new(&grid, LikelihoodFieldParams::default(), Combine::AmclCubicSum)
                .unwrap(),
        ),
        Box::new(
            LikelihoodField::with_distance(
                &grid,
                LikelihoodFieldParams::default(),
                CENTRE,
                Combine::AmclCubicSum,
            )
            .unwrap(),
        ),
    ];
    for model in &models {
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let mut out = vec![0.0; n];
            let rays = pool.install(|| model.log_likelihoods(&scan, &beams, poses, &mut out));
            (out, rays)
        };
        let (a, ra) = run(1);
        let (b, rb) = run(3);
        assert_eq!(ra, rb);
        assert!(a.iter().zip(&b).all(|(p, q)| p.to_bits() == q.to_bits()));
        assert!(a.iter().all(|v| v.is_finite()));
    }
}

#[test]
fn tabulated_normalisers_error_is_bounded() {
    // p = base + z_hit·η_hit(z*)·N(z; z*, σ²) + z_short·η_short(z*)·λe^{−λz}: each term that
    // the table touches is scaled by one normaliser, so the relative error of p is at most the
    // larger relative error of η_hit and η_short. Measured over 200 000 z* per (σ, λ, z_max),
    // including both ends of [0, z_max]; the bound stated in `Normaliser::Tabulated` is 2e-4.
    let mut worst: (f64, f64) = (0.0, 0.0);
    for (sigma, lambda, z_max) in
        [(0.05, 0.1, 4.0), (0.2, 0.1, 30.0), (1.0, 2.0, 8.0), (0.5, 10.0, 1.0), (0.01, 0.5, 2.0)]
    {
        let table = NormaliserTable::new(z_max, sigma, lambda);
        for i in 0..=200_000 {
            let zs = z_max * i as f64 / 200_000.0;
            let (hit, short) = table.eval(zs);
            let exact_hit = hit_normaliser(zs, z_max, sigma);
            worst.0 = worst.0.max(((hit - exact_hit) / exact_hit).abs());
            if zs > 0.0 {
                let exact_short = short_normaliser(zs, lambda);
                worst.1 = worst.1.max(((short - exact_short) / exact_short).abs());
            }
        }
    }
    assert!(worst.0 < 2e-4 && worst.1 < 2e-4, "worst relative errors (hit, short) {worst:?}");
    eprintln!("worst relative errors (hit, short): {worst:?}");
    // Exact at the nodes, e.g. z* = 0 where η_hit = 1/(Φ(z_max/σ) − 1/2) ≈ 2.
    let t = NormaliserTable::new(4.0, 0.2, 0.1);
    assert!((t.eval(0.0).0 - 2.0).abs() < 1e-12);
}

#[test]
fn fast_beam_loop_matches_reference() {
    // The per-particle loop (per-beam constants, tabulated or exact normalisers, Gaussian
    // cut-off) against `BeamModelParams::likelihood` evaluated beam by beam, on many poses.
    let grid = room();
    let caster = exact(&grid, 5.0);
    let m = 120;
    let inc = 2.0 * PI / m as f64;
    let mut ranges: Vec<f32> =
        (0..m).map(|k| caster.cast(1.1, 2.3, k as f64 * inc) * 0.9).collect();
    ranges[3] = f32::INFINITY;
    ranges[7] = f32::NAN;
    ranges[9] = 0.0;
    let scan = LaserScan::new(ranges, 0.0, inc, 0.0, 5.0, Pose2::new(0.05, 0.0, 0.1)).unwrap();
    let params = BeamModelParams {
        z_hit: 0.6,
        z_short: 0.2,
        z_max: 0.1,
        z_rand: 0.1,
        sigma_hit: 0.1,
        lambda_short: 1.5,
        ..BeamModelParams::default()
    };
    let n = 300;
    let x: Vec<f64> = (0..n).map(|i| 0.3 + 3.4 * ((i * 37 % 101) as f64 / 101.0)).collect();
    let y: Vec<f64> = (0..n).map(|i| 0.3 + 3.4 * ((i * 53 % 97) as f64 / 97.0)).collect();
    let yaw: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin() * 3.0).collect();
    let poses = PoseSlice { x: &x, y: &y, yaw: &yaw };
    let beams: Vec<usize> = (0..m).collect();
    for (normaliser, tol) in [(Normaliser::Exact, 1e-12), (Normaliser::Tabulated, 2e-4)] {
        let model = BeamModel::new(params, caster.clone(), Combine::PRODUCT)
            .unwrap()
            .with_normaliser(normaliser);
        let mut out = vec![0.0; n];
        assert_eq!(model.log_likelihoods(&scan, &beams, poses, &mut out), (n * (m - 1)) as u64);
        for i in 0..n {
            let (ps, _) = model.beam_likelihoods(&scan, Pose2::new(x[i], y[i], yaw[i]));
            let reference: f64 = ps.iter().filter(|p| !p.is_nan()).map(|p| p.ln()).sum();
            // Per-beam relative error <= tol → error of Σ ln p <= (m − 1)·tol.
            assert!(
                (out[i] - reference).abs() <= (m as f64) * tol * 1.01,
                "{normaliser:?} pose {i}: {} vs {reference}",
                out[i]
            );
        }
    }
}

#[test]
fn normaliser_table_too_large_falls_back_to_exact() {
    // σ = 1 µm over 5 m would need 5 / (1e-6 / 32) = 1.6e8 rows (5 GiB): the model evaluates
    // the normalisers exactly instead of building the table, and agrees with the reference.
    assert!(!NormaliserTable::fits(5.0, 1e-6, 0.1));
    assert!(NormaliserTable::fits(12.0, 0.2, 0.1));
    let grid = room();
    let caster = exact(&grid, 5.0);
    let m = 36;
    let inc = 2.0 * PI / m as f64;
    let ranges: Vec<f32> = (0..m).map(|k| caster.cast(1.1, 2.3, k as f64 * inc)).collect();
    let scan = LaserScan::new(ranges, 0.0, inc, 0.0, 5.0, Pose2::IDENTITY).unwrap();
    let params = BeamModelParams { sigma_hit: 1e-6, ..Default::default() };
    let model = BeamModel::new(params, caster.clone(), Combine::PRODUCT).unwrap();
    let (x, y, yaw) = one_pose(Pose2::new(1.1, 2.3, 0.0));
    let mut out = [0.0];
    let beams: Vec<usize> = (0..m).collect();
    model.log_likelihoods(&scan, &beams, PoseSlice { x: &x, y: &y, yaw: &yaw }, &mut out);
    let (ps, _) = model.beam_likelihoods(&scan, Pose2::new(1.1, 2.3, 0.0));
    let reference: f64 = ps.iter().map(|p| p.ln()).sum();
    assert!((out[0] - reference).abs() <= 1e-9 * reference.abs(), "{} vs {reference}", out[0]);
}

#[test]
fn beam_model_stays_finite_at_the_shortest_allowed_range() {
    // Below MIN_RANGE_MAX (1 mm) the hit normaliser cancels to 1/0; at it, it must not.
    let grid = wall_grid();
    let c: Arc<dyn RayCaster> = exact(&grid, sievemcl::sensor::MIN_RANGE_MAX);
    let scan = LaserScan::new(
        vec![5e-4, 1e-3, 2e-4],
        0.0,
        0.1,
        0.0,
        sievemcl::sensor::MIN_RANGE_MAX,
        Pose2::IDENTITY,
    )
    .unwrap();
    for combine in [Combine::PRODUCT, Combine::AmclCubicSum] {
        let m = BeamModel::new(BeamModelParams::default(), c.clone(), combine).unwrap();
        let (x, y, yaw) = (vec![0.5, 1.0], vec![1.5, 2.0], vec![0.0, 1.0]);
        let mut out = vec![0.0; 2];
        m.log_likelihoods(&scan, &[0, 1, 2], PoseSlice { x: &x, y: &y, yaw: &yaw }, &mut out);
        assert!(out.iter().all(|o| o.is_finite()), "{combine:?}: {out:?}");
    }
}
