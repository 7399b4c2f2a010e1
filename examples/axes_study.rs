//! Compares one joint 4-state ellipsoid with two per-axis 2-state ellipsoids (x, vx), (y, vy)
//! under the same bounds: steady-state extents and growth while coasting.
use ellitrack::filter::{model::constant_velocity_2d, LinearModel, SetMembership, StateFilter};
use ellitrack::geometry::Ellipsoid;
use nalgebra::{SMatrix, SVector, Vector2, Vector4};
use rand::{Rng, SeedableRng};

fn main() {
    let dt = 0.04;
    let (a, sigma, ego) = (400.0, 4.0, 0.5);
    let joint = SetMembership::new(constant_velocity_2d(dt, a, ego, sigma));
    let hp: f64 = a * dt * dt / 2.0 + ego;
    let hv: f64 = a * dt;
    let axis_model = LinearModel::<2, 1> {
        A: SMatrix::<f64, 2, 2>::new(1.0, dt, 0.0, 1.0),
        C: SMatrix::<f64, 1, 2>::new(1.0, 0.0),
        Q: SMatrix::<f64, 2, 2>::from_diagonal(&(Vector2::new(hp * hp, hv * hv) * 2.0)),
        w_centre: SVector::zeros(),
        sigma: SVector::<f64, 1>::new(sigma),
    };
    let axis = SetMembership::new(axis_model);
    let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut x = Vector4::new(0.0, 0.0, 100.0, 0.0);
    let mut ej =
        joint.initial(&Ellipsoid::from_box(Vector4::new(0.0, 0.0, 0.0, 0.0), Vector4::new(sigma, sigma, 400.0, 400.0)));
    let mut ex = axis.initial(&Ellipsoid::from_box(Vector2::new(0.0, 0.0), Vector2::new(sigma, 400.0)));
    for k in 0..300 {
        let acc = if (k / 10) % 2 == 0 { a * 0.5 } else { -a * 0.5 };
        x[0] += x[2] * dt + 0.5 * acc * dt * dt;
        x[2] += acc * dt;
        let coast = k >= 250;
        let zx = x[0] + r.gen_range(-sigma..sigma);
        let zy = x[1] + r.gen_range(-sigma..sigma);
        let (zj, za) = ([Some(zx), Some(zy)], [Some(zx)]);
        ej = joint.step(&ej, if coast { None } else { Some(&zj) }).unwrap();
        ex = axis.step(&ex, if coast { None } else { Some(&za) }).unwrap();
        if k % 25 == 0 || k >= 248 && k < 262 {
            println!(
                "k {k:3} {} joint: pos {:.2} vel {:.1} | per-axis: pos {:.2} vel {:.1}  (joint drawn major {:.2}, per-axis drawn {:.2})",
                if coast { "coast" } else { "     " },
                ej.shape[(0, 0)].sqrt(),
                ej.shape[(2, 2)].sqrt(),
                ex.shape[(0, 0)].sqrt(),
                ex.shape[(1, 1)].sqrt(),
                ej.as_set().project2(0, 1).axes().0,
                ex.shape[(0, 0)].sqrt() * 2f64.sqrt(),
            );
        }
        assert!(ex.as_set().contains(&Vector2::new(x[0], x[2]), 1e-9));
    }
}
