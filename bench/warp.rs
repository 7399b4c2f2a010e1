//! A camera that rolls or zooms, made from a recorded clip: a stand-in for the turning views of
//! UAVDT and a helicopter's zoom, which ../shared/data lacks (bench/uav_variants.sh, `UAV_WARP=1`).
//! Frame n (from 0) is warped about the frame's centre by the similarity of roll
//! `ROLL_DEG_PER_FRAME`·n and zoom 1 + `ZOOM_AMP`·sin²(π·n / `ZOOM_PERIOD`), bilinear; beyond the
//! recorded view its edge pixels are repeated (black corners would turn with the view as a static
//! frame the tracker could lock on, which no real camera shows). The frames go to stdout as raw
//! BGR (for ffmpeg's `-f rawvideo -pix_fmt bgr24`). Row n of the ground truth is mapped by the same
//! warp into OUT_GT: its centre exactly, its box as the image-axis hull of the box turned and
//! scaled (`nan` rows stay `nan`).
//!
//!   warp INPUT GT OUT_GT ROLL_DEG_PER_FRAME ZOOM_AMP ZOOM_PERIOD > frames.bgr

use ellitrack::io::video::{open_source, Frame};
use opencv::core::{Mat, Point2f, Scalar, Size};
use opencv::imgproc;
use opencv::prelude::*;
use std::io::Write;

/// The warp of frame `n`: the 2×3 matrix (index coordinates, pixel centres at integers), its
/// roll (radians) and its zoom.
fn warp(n: usize, size: Size, roll_deg: f64, zoom_amp: f64, zoom_period: f64) -> opencv::Result<(Mat, f64, f64)> {
    let roll = (roll_deg * n as f64).to_radians();
    let zoom = if zoom_period > 0.0 {
        1.0 + zoom_amp * (std::f64::consts::PI * n as f64 / zoom_period).sin().powi(2)
    } else {
        1.0
    };
    let centre = Point2f::new((size.width as f32 - 1.0) / 2.0, (size.height as f32 - 1.0) / 2.0);
    Ok((imgproc::get_rotation_matrix_2d(centre, roll.to_degrees(), zoom)?, roll, zoom))
}

/// One ground-truth row (x, y, w, h; OTB's convention: the box covers [x, x + w)) mapped by `m`.
fn map_row(row: &str, m: &Mat, roll: f64, zoom: f64) -> Result<String, Box<dyn std::error::Error>> {
    let v: Vec<f64> =
        row.split([',', ' ', '\t']).filter(|s| !s.is_empty()).map(str::parse).collect::<Result<_, _>>()?;
    let [x, y, w, h] = v[..] else { return Err(format!("ground truth row {row:?}: expected 4 numbers").into()) };
    if [x, y, w, h].iter().any(|v| v.is_nan()) {
        return Ok("nan,nan,nan,nan".into());
    }
    // The centre in index coordinates, mapped, and back.
    let (cx, cy) = (x + w / 2.0 - 0.5, y + h / 2.0 - 0.5);
    let at = |r: i32, c: i32| m.at_2d::<f64>(r, c).copied();
    let mx = at(0, 0)? * cx + at(0, 1)? * cy + at(0, 2)? + 0.5;
    let my = at(1, 0)? * cx + at(1, 1)? * cy + at(1, 2)? + 0.5;
    let (s, c) = (roll.sin().abs(), roll.cos().abs());
    let (hw, hh) = (zoom * (w * c + h * s), zoom * (w * s + h * c));
    Ok(format!("{:.3},{:.3},{:.3},{:.3}", mx - hw / 2.0, my - hh / 2.0, hw, hh))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let [_, input, gt, out_gt, roll, amp, period] = args.as_slice() else {
        return Err("usage: warp INPUT GT OUT_GT ROLL_DEG_PER_FRAME ZOOM_AMP ZOOM_PERIOD > frames.bgr".into());
    };
    let (roll_deg, zoom_amp, zoom_period): (f64, f64, f64) = (roll.parse()?, amp.parse()?, period.parse()?);
    let rows: Vec<String> =
        std::fs::read_to_string(gt)?.lines().filter(|l| !l.trim().is_empty()).map(String::from).collect();
    let mut src = open_source(input, None)?;
    let mut frame = Frame::default();
    let mut warped = Mat::default();
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let mut mapped = Vec::with_capacity(rows.len());
    let mut n = 0usize;
    while src.read(&mut frame)? {
        let size = frame.image.size()?;
        let (m, r, z) = warp(n, size, roll_deg, zoom_amp, zoom_period)?;
        imgproc::warp_affine(
            &frame.image,
            &mut warped,
            &m,
            size,
            imgproc::INTER_LINEAR,
            opencv::core::BORDER_REPLICATE,
            Scalar::all(0.0),
        )?;
        out.write_all(warped.data_bytes()?)?;
        if let Some(row) = rows.get(n) {
            mapped.push(map_row(row, &m, r, z)?);
        }
        n += 1;
    }
    out.flush()?;
    // Written whole, then renamed: an interrupted run leaves no short ground truth.
    ellitrack::io::output::write_text(std::path::Path::new(&out_gt), &(mapped.join("\n") + "\n"))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A quarter turn and a doubling about the centre of a 101 × 51 frame (index centre (50, 25))
    /// take a box centred 10 px right of it to 20 px above it (y down: a positive angle turns +x
    /// to −y), with width and height swapped and doubled.
    #[test]
    fn a_quarter_turn_moves_the_centre_and_swaps_the_sides() {
        let (m, r, z) = warp(1, Size::new(101, 51), 90.0, 1.0, 2.0).unwrap();
        assert!((z - 2.0).abs() < 1e-12);
        // Box centre (60.5, 25.5) in OTB coordinates = index (60, 25).
        let row = map_row("56.5,22.5,8,6", &m, r, z).unwrap();
        let v: Vec<f64> = row.split(',').map(|s| s.parse().unwrap()).collect();
        let (cx, cy) = (v[0] + v[2] / 2.0, v[1] + v[3] / 2.0);
        assert!((cx - 50.5).abs() < 1e-3 && (cy - 5.5).abs() < 1e-3, "{row}");
        assert!((v[2] - 12.0).abs() < 1e-3 && (v[3] - 16.0).abs() < 1e-3, "{row}");
        assert_eq!(map_row("nan,nan,nan,nan", &m, r, z).unwrap(), "nan,nan,nan,nan");
    }
}
