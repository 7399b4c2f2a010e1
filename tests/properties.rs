//! Property tests of the guarantee (proptest, SPD generators): sampled points of the exact sets
//! lie in the computed outer ellipsoids; long and degenerate runs stay symmetric and positive
//! definite; worst-case bounded noise never leaves the set.

use ellitrack::filter::model::constant_acceleration_2d;
use ellitrack::filter::{LinearModel, SetMembership, StateFilter, StepStatus};
use ellitrack::geometry::ellipsoid::minkowski_weight;
use ellitrack::geometry::{Ellipsoid, StripOutcome, SumCriterion};
use nalgebra::{Cholesky, Matrix3, SMatrix, SVector, Vector3};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};

/// A random SPD 3×3 matrix with condition number up to ~10⁴.
fn spd3() -> impl Strategy<Value = Matrix3<f64>> {
    (prop::array::uniform9(-1.0f64..1.0), prop::array::uniform3(0.01f64..10.0)).prop_map(|(a, d)| {
        let m = Matrix3::from_row_slice(&a);
        let q = m.qr().q();
        q * Matrix3::from_diagonal(&Vector3::from(d)) * q.transpose()
    })
}

fn sample_in(e: &Ellipsoid<3>, r: &mut impl Rng) -> Vector3<f64> {
    let l = Cholesky::new(e.shape).unwrap().l();
    loop {
        let u = Vector3::new(r.gen_range(-1.0..1.0), r.gen_range(-1.0..1.0), r.gen_range(-1.0..1.0));
        if u.norm_squared() <= 1.0 {
            return e.centre + l * u;
        }
    }
}

fn on_boundary(e: &Ellipsoid<3>, r: &mut impl Rng) -> Vector3<f64> {
    let l = Cholesky::new(e.shape).unwrap().l();
    let u = Vector3::new(r.gen_range(-1.0..1.0), r.gen_range(-1.0..1.0), r.gen_range(-1.0..1.0)).normalize();
    e.centre + l * u
}

/// A set with shape `p` and a strip on `h` at `off` × the set's extent `s` along it, `width` × s
/// wide: (set, s, y, σ).
fn strip_case(p: Matrix3<f64>, h: &Vector3<f64>, off: f64, width: f64) -> (Ellipsoid<3>, f64, f64, f64) {
    let e = Ellipsoid::new(Vector3::new(0.3, 0.1, -0.2), p);
    let s = e.extent_along(h);
    (e, s, h.dot(&e.centre) + off * s, width * s)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn minkowski_sum_contains_sampled_sums(p in spd3(), q in spd3(), rank_one in any::<bool>(), seed in any::<u64>()) {
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        // a degenerate (rank-one) noise set as well as a full one
        let q = if rank_one { let g = q.column(0).into_owned(); g * g.transpose() } else { q };
        let e1 = Ellipsoid::new(Vector3::new(1.0, -2.0, 0.5), p);
        let e2 = Ellipsoid::new(Vector3::zeros(), q + Matrix3::identity() * 1e-12);
        for crit in [SumCriterion::Trace, SumCriterion::Volume, SumCriterion::Position] {
            let sum = e1.minkowski_sum(&q, crit).unwrap();
            for _ in 0..300 {
                let x = on_boundary(&e1, &mut r) + on_boundary(&e2, &mut r);
                prop_assert!(sum.contains(&x, 1e-9), "{:?}", crit);
            }
        }
    }

    #[test]
    fn strip_update_contains_sampled_intersection(p in spd3(), h in prop::array::uniform3(-1.0f64..1.0),
                                                  off in -1.5f64..1.5, width in 0.02f64..1.2, seed in any::<u64>()) {
        let h = Vector3::from(h);
        prop_assume!(h.norm() > 0.1);
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let (e, s, y, sigma) = strip_case(p, &h, off, width);
        for crit in [SumCriterion::Trace, SumCriterion::Volume, SumCriterion::Position] {
            match e.intersect_strip(&h, y, sigma, crit).unwrap() {
                StripOutcome::Miss => prop_assert!((y - h.dot(&e.centre)).abs() > sigma + s * (1.0 - 1e-12)),
                StripOutcome::Unchanged => {}
                StripOutcome::Cut(out) => {
                    for _ in 0..2000 {
                        let x = sample_in(&e, &mut r);
                        if (y - h.dot(&x)).abs() <= sigma {
                            prop_assert!(out.contains(&x, 1e-9), "{:?}", crit);
                        }
                    }
                }
            }
        }
    }

    /// The position criterion's strip update (a normal in the first two coordinates) contains
    /// every sampled point of the intersection, and its position ellipse is no larger than the
    /// one any scanned weight gives (the volume criterion's among them).
    #[test]
    fn position_strip_update_holds_the_intersection_with_the_least_position_area(
        p in spd3(), h in prop::array::uniform2(-1.0f64..1.0), off in -1.5f64..1.5, width in 0.02f64..1.2,
        seed in any::<u64>()) {
        let h = Vector3::new(h[0], h[1], 0.0);
        prop_assume!(h.norm() > 0.1);
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let (e, s, y, sigma) = strip_case(p, &h, off, width);
        let area = |x: &Ellipsoid<3>| x.project2(0, 1).area();
        let out = match e.intersect_strip(&h, y, sigma, SumCriterion::Position).unwrap() {
            StripOutcome::Miss => return Ok(()),
            StripOutcome::Unchanged => e,
            StripOutcome::Cut(out) => out,
        };
        for _ in 0..2000 {
            let x = sample_in(&e, &mut r);
            if (y - h.dot(&x)).abs() <= sigma {
                prop_assert!(out.contains(&x, 1e-9));
            }
        }
        // Every weight of the trimmed strip, and no update at all, is an outer bound too.
        let hc = h.dot(&e.centre);
        let (lo, hi) = ((y - sigma).max(hc - s), (y + sigma).min(hc + s));
        let (yt, st) = (0.5 * (lo + hi), (0.5 * (hi - lo)).max(1e-9 * s));
        for i in 0..400 {
            let q = 10f64.powf(-4.0 + 8.0 * i as f64 / 400.0);
            let other = e.intersect_strip_with_weight(&h, yt, st, q).unwrap();
            prop_assert!(area(&out) <= area(&other) * (1.0 + 1e-9), "q = {q}: {} < {}", area(&other), area(&out));
        }
        prop_assert!(area(&out) <= area(&e) * (1.0 + 1e-9));
        if let StripOutcome::Cut(v) = e.intersect_strip(&h, y, sigma, SumCriterion::Volume).unwrap() {
            prop_assert!(area(&out) <= area(&v) * (1.0 + 1e-9));
        }
    }

    /// The position criterion's Minkowski weight gives the least position area of all weights.
    #[test]
    fn position_minkowski_weight_is_the_scanned_optimum_of_the_position_area(p in spd3(), q in spd3()) {
        let e = Ellipsoid::new(Vector3::zeros(), p);
        let area = |x: &Ellipsoid<3>| x.project2(0, 1).area();
        let best = area(&e.minkowski_sum(&q, SumCriterion::Position).unwrap());
        for i in 0..2000 {
            let w = 10f64.powf(-4.0 + 8.0 * i as f64 / 2000.0);
            let other = Ellipsoid::new(Vector3::zeros(), p * (1.0 + 1.0 / w) + q * (1.0 + w));
            prop_assert!(best <= area(&other) * (1.0 + 1e-9), "weight {w} gives less");
        }
        prop_assert!(best <= area(&e.minkowski_sum(&q, SumCriterion::Volume).unwrap()) * (1.0 + 1e-9));
    }

    #[test]
    fn volume_minkowski_weight_is_the_scanned_optimum(p in spd3(), q in spd3()) {
        let pstar = minkowski_weight(&p, &q, SumCriterion::Volume).unwrap().unwrap();
        let logdet = |w: f64| (p * (1.0 + 1.0 / w) + q * (1.0 + w)).determinant().ln();
        let best = logdet(pstar);
        for i in 0..2000 {
            let w = 10f64.powf(-4.0 + 8.0 * i as f64 / 2000.0);
            prop_assert!(best <= logdet(w) + 1e-9, "p* = {pstar} worse than {w}");
        }
    }
}

/// 10⁵ steps with a degenerate (rank-one) process set, a tiny σ and a huge initial set: the set
/// stays symmetric and positive definite, no step errors, and the truth stays inside.
#[test]
fn long_degenerate_run_stays_positive_definite() {
    let dt = 0.01;
    let g = SVector::<f64, 3>::new(dt * dt * dt / 6.0, dt * dt / 2.0, dt);
    let jerk = 50.0;
    let model = LinearModel::<3, 1> {
        A: SMatrix::<f64, 3, 3>::new(1.0, dt, dt * dt / 2.0, 0.0, 1.0, dt, 0.0, 0.0, 1.0),
        C: SMatrix::<f64, 1, 3>::new(1.0, 0.0, 0.0),
        Q: g * g.transpose() * (jerk * jerk),
        w_centre: SVector::zeros(),
        sigma: SVector::<f64, 1>::new(1e-4),
    };
    let f = SetMembership::new(model.clone());
    let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    let mut x = Vector3::new(0.5, -0.2, 0.1);
    let mut est = f.initial(&Ellipsoid::new(Vector3::zeros(), Matrix3::identity() * 1e8));
    for k in 0..100_000 {
        if k > 0 {
            // piecewise-constant jerk at ±bound: exactly the rank-one set's extreme points
            let j = if (k / 37) % 2 == 0 { jerk } else { -jerk };
            x = model.A * x + g * j;
            est = f.predict(&est).unwrap();
        }
        let y = x[0] + if r.gen_bool(0.5) { 1e-4 } else { -1e-4 };
        est = f.update(&est, &[Some(y)]).unwrap();
        assert_ne!(est.status, StepStatus::Outlier, "step {k}");
        let p = est.shape;
        assert!((p - p.transpose()).abs().max() <= 1e-12 * p.abs().max(), "step {k}: lost symmetry");
        assert!(Cholesky::new(p).is_some(), "step {k}: lost positive definiteness");
        if k % 97 == 0 {
            assert!(est.as_set().contains(&x, 1e-6), "step {k}: truth outside");
        }
    }
}

/// Worst-case runs of the tracking models: measurement noise at ±σ, acceleration (or jerk)
/// switching between ±bound within frames, missing measurements — the truth never leaves.
#[test]
fn worst_case_constant_acceleration_run() {
    let dt = 1.0 / 30.0;
    let (jerk, sigma) = (2000.0, 2.0);
    let f = SetMembership::new(constant_acceleration_2d(dt, jerk, 0.0, sigma));
    let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(8);
    let mut x = SVector::<f64, 6>::from([50.0, 60.0, 30.0, -20.0, 5.0, 0.0]);
    let mut est = f.initial(&Ellipsoid::from_box(
        SVector::<f64, 6>::from([x[0], x[1], 0.0, 0.0, 0.0, 0.0]),
        SVector::<f64, 6>::from([sigma, sigma, 100.0, 100.0, 50.0, 50.0]),
    ));
    for k in 0..3000 {
        if k > 0 {
            let sub = 10;
            let h = dt / sub as f64;
            for s in 0..sub {
                let j = if (k / 5 + s / 3) % 2 == 0 { jerk } else { -jerk };
                for i in 0..2 {
                    let sign = if i == 0 { 1.0 } else { -1.0 };
                    let jj = j * sign;
                    x[i] += x[i + 2] * h + x[i + 4] * h * h / 2.0 + jj * h * h * h / 6.0;
                    x[i + 2] += x[i + 4] * h + jj * h * h / 2.0;
                    x[i + 4] += jj * h;
                }
            }
        }
        let z = if k % 40 < 3 {
            None
        } else {
            Some([Some(x[0] + if r.gen_bool(0.5) { sigma } else { -sigma }), Some(x[1] - sigma)])
        };
        est = f.step(&est, z.as_ref()).unwrap();
        assert_ne!(est.status, StepStatus::Outlier, "step {k}");
        assert!(est.as_set().contains(&x, 1e-7), "step {k}: truth outside");
    }
}

/// The recursive filter against a brute-force one that picks, at every predict and every strip,
/// the minimum-volume weight by scanning 4000 values: with volume weights the sets must match it
/// (≤ 2% larger per axis, geometric mean over steps); with trace weights stay within 15%.
#[test]
fn tightness_against_a_brute_force_minimum_volume_filter() {
    use nalgebra::{Matrix2, Vector2};
    let dt = 0.1;
    let model = LinearModel::<2, 1> {
        A: Matrix2::new(1.0, dt, 0.0, 1.0),
        C: SMatrix::<f64, 1, 2>::new(1.0, 0.0),
        Q: Matrix2::new(0.02f64.powi(2), 0.0, 0.0, 0.2f64.powi(2)),
        w_centre: SVector::zeros(),
        sigma: SVector::<f64, 1>::new(0.3),
    };
    let scan: Vec<f64> = (0..4000).map(|i| 10f64.powf(-5.0 + 10.0 * i as f64 / 4000.0)).collect();
    let logdet = |e: &Ellipsoid<2>| e.shape.determinant().ln();
    let brute_predict = |e: &Ellipsoid<2>| -> Ellipsoid<2> {
        let m = e.map(&model.A);
        scan.iter()
            .map(|&p| Ellipsoid::new(m.centre, m.shape * (1.0 + 1.0 / p) + model.Q * (1.0 + p)))
            .min_by(|a, b| logdet(a).total_cmp(&logdet(b)))
            .unwrap()
    };
    let brute_update = |e: &Ellipsoid<2>, y: f64| -> Ellipsoid<2> {
        let h = Vector2::new(1.0, 0.0);
        let (s, hc, sigma) = (e.extent_along(&h), e.centre[0], model.sigma[0]);
        // the same trimmed strip (trimming leaves the set E ∩ strip unchanged)
        let (lo, hi) = ((y - sigma).max(hc - s), (y + sigma).min(hc + s));
        let (yt, st) = (0.5 * (lo + hi), 0.5 * (hi - lo));
        std::iter::once(*e)
            .chain(scan.iter().filter_map(|&q| e.intersect_strip_with_weight(&h, yt, st, q).ok()))
            .min_by(|a, b| logdet(a).total_cmp(&logdet(b)))
            .unwrap()
    };
    let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(12);
    let init = Ellipsoid::new(Vector2::zeros(), Matrix2::identity() * 4.0);
    for (crit, limit) in [(SumCriterion::Volume, 1.02), (SumCriterion::Trace, 1.15)] {
        let f = SetMembership::new(model.clone()).with_criteria(crit, crit);
        let mut ours = f.initial(&init);
        let mut reference = init;
        let mut x = Vector2::new(0.5, 0.3);
        let mut log_ratio = 0.0;
        let steps = 300;
        for k in 0..steps {
            if k > 0 {
                let t: f64 = r.gen_range(0.0..std::f64::consts::TAU);
                x = model.A * x + Vector2::new(0.02 * t.cos(), 0.2 * t.sin());
                ours = f.predict(&ours).unwrap();
                reference = brute_predict(&reference);
            }
            let y = x[0] + if r.gen_bool(0.5) { 0.3 } else { -0.3 } * r.gen_range(0.5..1.0);
            ours = f.update(&ours, &[Some(y)]).unwrap();
            reference = brute_update(&reference, y);
            assert!(ours.as_set().contains(&x, 1e-9), "{crit:?} step {k}");
            log_ratio += (logdet(&ours.as_set()) - logdet(&reference)) / 4.0; // per axis: (det ratio)^(1/2n)
        }
        let ratio = (log_ratio / steps as f64).exp();
        eprintln!("{crit:?}: sets {ratio:.4}× the brute-force minimum-volume filter per axis (geometric mean)");
        assert!(ratio <= limit, "{crit:?}: {ratio}");
    }
}

// Parsers and the filter never panic on arbitrary input, and never put a NaN in an output.
proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn config_parser_never_panics(text in "\\PC{0,200}", key in "[a-z_]{1,20}", v in any::<f64>()) {
        let _ = ellitrack::config::Config::from_toml(&text, "fuzz");
        let _ = ellitrack::config::Config::from_toml(&format!("[filter]\n{key} = {v}\n"), "fuzz");
        let _ = ellitrack::config::Config::from_toml(&format!("[detector]\n{key} = {v:e}\n[tracking]\n"), "fuzz");
    }

    #[test]
    fn init_box_parser_never_panics(text in "[-0-9.,eE a-z\\t]{0,40}") {
        if let Ok(b) = text.parse::<ellitrack::geometry::BBox>() {
            prop_assert!(b.is_valid());
        }
    }

    #[test]
    fn measurement_parser_never_panics(rows in prop::collection::vec("[-0-9.,eENa ]{0,16}", 0..12)) {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.csv");
        std::fs::write(&p, format!("k,y0,y1\n{}\n", rows.join("\n"))).unwrap();
        if let Ok(rows) = ellitrack::offline::read_measurements(&p, 2) {
            for r in rows {
                prop_assert!(r.y.iter().flatten().all(|v| v.is_finite()));
            }
        }
    }

    #[test]
    fn filter_on_random_bounded_data_gives_no_nan(seed in any::<u64>(), sigma in 0.01f64..10.0, a_max in 1.0f64..2000.0,
                                                  gaps in 0usize..5) {
        let f = SetMembership::new(ellitrack::filter::model::constant_velocity_2d(0.04, a_max, 0.3, sigma));
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut est = f.initial(&Ellipsoid::from_box(SVector::<f64, 4>::zeros(), SVector::<f64, 4>::new(sigma, sigma, 500.0, 500.0)));
        for k in 0..200 {
            let z = [Some(r.gen_range(-50.0..50.0)), if k % (gaps + 1) == 0 { None } else { Some(r.gen_range(-50.0..50.0)) }];
            est = f.step(&est, Some(&z)).unwrap();
            prop_assert!(est.centre.iter().chain(est.shape.iter()).all(|v| v.is_finite()), "step {}", k);
        }
    }
}
