//! Test scenes shared by the vision modules' unit tests.

use opencv::core::{self, Mat, Scalar, Size};
use opencv::imgproc;
use opencv::prelude::*;
use rand::{Rng, SeedableRng};

/// A smooth random texture, `w × h` grey (8-bit): uniform noise blurred by `blur` px, stretched
/// to the full 0–255 range.
pub fn texture(w: i32, h: i32, seed: u64, blur: f64) -> Mat {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let px: Vec<u8> = (0..w * h).map(|_| rng.gen_range(0..=255u8)).collect();
    let noise = Mat::new_rows_cols_with_data(h, w, &px).unwrap().clone_pointee();
    let mut out = Mat::default();
    imgproc::gaussian_blur(&noise, &mut out, Size::new(0, 0), blur, 0.0, core::BORDER_REFLECT).unwrap();
    let mut stretched = Mat::default();
    core::normalize(&out, &mut stretched, 0.0, 255.0, core::NORM_MINMAX, -1, &core::no_array()).unwrap();
    stretched
}

/// Uniform grey noise (0–255 in whole levels), `w × h`, as f32.
pub fn noise_f32(w: i32, h: i32, seed: u64) -> Mat {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let px: Vec<f32> = (0..w * h).map(|_| rng.gen_range(0..=255u8) as f32).collect();
    Mat::new_rows_cols_with_data(h, w, &px).unwrap().clone_pointee()
}

/// `m` turned by `deg` (from +x towards +y, image axes) about `(cx, cy)`, then shifted by `t`:
/// the forward map q = R (p − c) + c + t on pixel indices.
pub fn turned(m: &Mat, deg: f64, (cx, cy): (f64, f64), (tx, ty): (f64, f64)) -> Mat {
    let (sn, cs) = deg.to_radians().sin_cos();
    let rows = [[cs, -sn, cx - cs * cx + sn * cy + tx], [sn, cs, cy - sn * cx - cs * cy + ty]];
    let a = Mat::from_slice_2d(&rows).unwrap();
    let mut out = Mat::default();
    imgproc::warp_affine(
        m,
        &mut out,
        &a,
        m.size().unwrap(),
        imgproc::INTER_LINEAR,
        core::BORDER_REFLECT,
        Scalar::default(),
    )
    .unwrap();
    out
}
