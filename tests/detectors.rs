//! The detector contract on a synthetic clip whose camera pans: given a gate around where the
//! target is, each detector returns one detection per frame, within a stated distance of the true
//! centre. Gates are centred on the previous frame's true centre moved by the measured camera
//! motion, 25 px wide each side, so a detector that returned the gate's centre would fail.

use ellitrack::config::{AppearanceModel, DetectorConfig, EgoMotionConfig, UnverifiedScale};
use ellitrack::geometry::BBox;
use ellitrack::synth::{PanBehaviour, Scenario, SynthOptions};
use ellitrack::vision::detect::{Appearance, ColorBlobs, Dcf, DetectInput, Detector, Gate, MotionBlobs};
use ellitrack::vision::egomotion::EgoMotion;
use nalgebra::Vector2;
use opencv::core::Mat;
use opencv::imgproc;

const GATE_HALF_PX: f64 = 25.0;

/// Which detection a detector's user takes: the tracker needs exactly one from an appearance
/// detector; acquisition takes the largest blob.
#[derive(Clone, Copy)]
enum Pick {
    Only,
    Largest,
}

/// Runs `det` over a panning clip; returns (frames asked, frames whose picked detection is within
/// `tol` px of the truth, worst error of those, largest true frame-to-frame target motion in the
/// image).
fn contract(det: &mut dyn Detector, opts: SynthOptions, gated: bool, rule: Pick, tol: f64) -> (usize, usize, f64, f64) {
    let mut sc = Scenario::new(opts).unwrap();
    let truth = sc.truth().to_vec();
    let mut ego = EgoMotion::new(EgoMotionConfig::default());
    let (mut img, mut grey) = (Mat::default(), Mat::default());
    let (mut asked, mut good, mut worst, mut moved) = (0, 0, 0.0f64, 0.0f64);
    for (k, t) in truth.iter().enumerate() {
        sc.render(k, &mut img).unwrap();
        imgproc::cvt_color(&img, &mut grey, imgproc::COLOR_BGR2GRAY, 0).unwrap();
        let true_box = BBox::new(t.box_x, t.box_y, t.box_w, t.box_h);
        let step = ego.update(&grey, std::slice::from_ref(&true_box)).unwrap();
        let input = DetectInput { bgr: &img, grey: &grey, image_from_prev: step.image_from_prev, roll_from_prev: 0.0 };
        let centre = Vector2::new(t.cx, t.cy);
        if k == 0 {
            det.seed(&input, &true_box).unwrap();
        } else if k >= 5 {
            // (frames 1–4 let differencing detectors build their history)
            let prev = Vector2::new(truth[k - 1].cx, truth[k - 1].cy);
            moved = moved.max((centre - prev).norm());
            let gate = Gate { centre: step.image_from_prev.apply(&prev), half: Vector2::repeat(GATE_HALF_PX) };
            let found = det.detect(&input, if gated { Some(&gate) } else { None }).unwrap();
            asked += 1;
            let pick = match rule {
                Pick::Only => (found.len() == 1).then(|| found[0]),
                Pick::Largest => found.iter().max_by(|a, b| a.bbox.area().total_cmp(&b.bbox.area())).copied(),
            };
            if let Some(d) = &pick {
                let e = (d.centre - centre).norm();
                if e <= tol {
                    good += 1;
                    worst = worst.max(e);
                }
                det.accepted(&input, d).unwrap();
            }
        }
        det.end_frame(&input).unwrap();
    }
    (asked, good, worst, moved)
}

fn panning_clip(seed: u64) -> SynthOptions {
    SynthOptions {
        seed,
        frames: 120,
        pan: PanBehaviour::Overshoot,
        pan_jitter_px: 1.0,
        occluders: 0,
        noise: 4.0,
        exposure_drift: 0.2,
        ..SynthOptions::default()
    }
}

#[test]
fn correlation_filter_one_detection_per_frame_within_2px() {
    let mut d = Dcf::new(DetectorConfig::default());
    let (asked, good, worst, moved) = contract(&mut d, panning_clip(31), true, Pick::Only, 2.0);
    assert!(moved > 3.0, "the target should move in the image (max {moved:.1} px/frame)");
    assert_eq!(good, asked, "one detection within 2 px on {good}/{asked} frames");
    assert!(worst > 0.0, "an exact answer on every frame would mean the test sees the truth");
}

#[test]
fn template_one_detection_per_frame_within_2px() {
    let cfg = DetectorConfig { appearance_model: AppearanceModel::Ncc, ..DetectorConfig::default() };
    let mut d = Appearance::new(cfg);
    let (asked, good, _, _) = contract(&mut d, panning_clip(32), true, Pick::Only, 2.0);
    assert_eq!(good, asked, "one detection within 2 px on {good}/{asked} frames");
}

#[test]
fn colour_blob_largest_within_4px_on_every_frame() {
    // The synthetic vehicle is yellow, the default colour range.
    let mut d = ColorBlobs::new(DetectorConfig::default()).unwrap();
    let (asked, good, _, _) = contract(&mut d, panning_clip(33), true, Pick::Largest, 4.0);
    assert_eq!(good, asked, "largest blob within 4 px on {good}/{asked} frames");
}

#[test]
fn motion_blob_finds_the_vehicle_while_the_camera_pans() {
    // Ungated (as for acquisition): the largest moving blob on compensated differences. A blob's
    // box is the union of the lit edges of the car, which is ragged on a few frames.
    let mut d = MotionBlobs::new(DetectorConfig::default()).unwrap();
    let (asked, good, _, _) = contract(&mut d, panning_clip(34), false, Pick::Largest, 4.0);
    assert!(good as f64 >= 0.9 * asked as f64, "largest blob within 4 px on {good}/{asked} frames");
}

/// A 10×7 px reddish vehicle driving 2 px right and 1 px down per frame over a static, textured
/// grey background (a high drone over a road with the camera's motion removed): frames rendered
/// directly, the vehicle's true centre known.
fn tiny_vehicle_frame(k: usize, background: &Mat) -> (Mat, Mat, Vector2<f64>) {
    use opencv::core::{Rect, Scalar};
    let (x, y) = (150 + 2 * k as i32, 110 + k as i32);
    let mut img = background.clone();
    imgproc::rectangle(&mut img, Rect::new(x, y, 10, 7), Scalar::new(60.0, 90.0, 200.0, 0.0), -1, imgproc::LINE_8, 0)
        .unwrap();
    let mut grey = Mat::default();
    imgproc::cvt_color(&img, &mut grey, imgproc::COLOR_BGR2GRAY, 0).unwrap();
    (img, grey, Vector2::new(x as f64 + 5.0, y as f64 + 3.5))
}

/// Closed loop (each gate centred on the detector's own previous answer, as the tracker's
/// prediction would be for a still camera; kept where it was on a frame without one): how far
/// the last answer is from the truth after `frames` frames, and how many frames had none.
fn follow_tiny_vehicle(cfg: DetectorConfig, frames: usize) -> (f64, usize) {
    use opencv::prelude::*;
    use rand::{Rng, SeedableRng};
    // Texture: uniform noise blurred to blobs of a few px, ±40 grey levels around 120, grey.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let noise: Vec<u8> = (0..320 * 240).map(|_| rng.gen_range(0..=255u8)).collect();
    let noise = Mat::new_rows_cols_with_data(240, 320, &noise).unwrap().clone_pointee();
    let mut blurred = Mat::default();
    imgproc::gaussian_blur(&noise, &mut blurred, opencv::core::Size::new(0, 0), 2.0, 0.0, opencv::core::BORDER_REFLECT)
        .unwrap();
    let mut stretched = Mat::default();
    // The blurred noise has a spread of about ±10 around 128: ×4 spreads it to about ±40.
    blurred.convert_to(&mut stretched, opencv::core::CV_8U, 4.0, 120.0 - 4.0 * 128.0).unwrap();
    let mut background = Mat::default();
    imgproc::cvt_color(&stretched, &mut background, imgproc::COLOR_GRAY2BGR, 0).unwrap();

    let mut d = Dcf::new(cfg);
    let still = ellitrack::geometry::Affine2::identity();
    let (img, grey, c0) = tiny_vehicle_frame(0, &background);
    d.seed(
        &DetectInput { bgr: &img, grey: &grey, image_from_prev: still, roll_from_prev: 0.0 },
        &BBox::from_centre(c0.x, c0.y, 10.0, 7.0),
    )
    .unwrap();
    let (mut at, mut truth, mut misses) = (c0, c0, 0);
    for k in 1..frames {
        let (img, grey, c) = tiny_vehicle_frame(k, &background);
        truth = c;
        let input = DetectInput { bgr: &img, grey: &grey, image_from_prev: still, roll_from_prev: 0.0 };
        let gate = Gate { centre: at, half: Vector2::repeat(GATE_HALF_PX) };
        match d.detect(&input, Some(&gate)).unwrap().first() {
            Some(det) => {
                at = det.centre;
                d.accepted(&input, det).unwrap();
            }
            None => misses += 1,
        }
    }
    ((at - truth).norm(), misses)
}

#[test]
fn correlation_filter_follows_a_ten_pixel_vehicle_not_the_road() {
    // After 12 frames the vehicle is 24 px right and 12 px down of where it started (27 px).
    let (err, misses) = follow_tiny_vehicle(DetectorConfig::default(), 13);
    assert!(err < 1.5 && misses == 0, "small-target model: {err:.2} px off after 12 frames, {misses} missed");
    // The same filter without the small-target model sees mostly road in its window (the
    // vehicle is a ninth of it) and does not follow the vehicle.
    let plain = DetectorConfig { dcf_small_target_px: 0.0, ..DetectorConfig::default() };
    let (err, _) = follow_tiny_vehicle(plain, 13);
    assert!(err > 5.0, "without it: {err:.2} px off (expected to be left behind with the road)");
}

/// A textured car, 40×30 px times `start` in the first frame, its width and height then scaled
/// by `growth.0` and `growth.1` a frame about its centre (which drifts 1 px right a frame), over
/// a differently textured, still background. Rendered directly, so the true size (w, h, last)
/// is known on every frame.
fn stretched_car_frame(k: usize, start: f64, growth: (f64, f64)) -> (Mat, Mat, Vector2<f64>, (f64, f64)) {
    use opencv::prelude::*;
    let (w, h) = (320, 240);
    let (sx, sy) = (start * growth.0.powi(k as i32), start * growth.1.powi(k as i32));
    let (cx, cy) = (120.0 + k as f64, 120.0);
    let mut grey =
        Mat::new_rows_cols_with_default(h, w, opencv::core::CV_8UC1, opencv::core::Scalar::all(0.0)).unwrap();
    for y in 0..h {
        for x in 0..w {
            let (u, v) = ((x as f64 + 0.5 - cx) / sx, (y as f64 + 0.5 - cy) / sy);
            let val = if u.abs() <= 20.0 && v.abs() <= 15.0 {
                // The car: blobs and bars that scale with it.
                150.0 + 45.0 * (u / 3.0).sin() * (v / 4.0).cos() + 35.0 * ((u - v) / 6.0).sin()
            } else {
                // The road: a finer pattern fixed in the image.
                90.0 + 25.0 * (x as f64 / 2.3).sin() + 20.0 * (y as f64 / 3.1).cos()
            };
            *grey.at_2d_mut::<u8>(y, x).unwrap() = val.clamp(0.0, 255.0) as u8;
        }
    }
    let mut bgr = Mat::default();
    imgproc::cvt_color(&grey, &mut bgr, imgproc::COLOR_GRAY2BGR, 0).unwrap();
    (bgr, grey, Vector2::new(cx, cy), (40.0 * sx, 30.0 * sy))
}

/// Closed loop over [`stretched_car_frame`]'s car (gate on the previous answer, every answer
/// accepted, `end_frame` called as the tracker does): the box's width and height at the end ÷
/// the true ones, and the size doubt.
fn follow_stretched_car(cfg: DetectorConfig, start: f64, growth: (f64, f64), frames: usize) -> (f64, f64, f64) {
    follow_stretched_car_as(cfg, start, growth, frames, true)
}

/// As [`follow_stretched_car`], every answer applied as `verified` (`Detector::accepted`) or as
/// one the memory did not verify (`Detector::unverified`: a weak match, an uncertain track).
fn follow_stretched_car_as(
    cfg: DetectorConfig,
    start: f64,
    growth: (f64, f64),
    frames: usize,
    verified: bool,
) -> (f64, f64, f64) {
    let mut d = Dcf::new(cfg);
    let still = ellitrack::geometry::Affine2::identity();
    let (img, grey, c0, (w0, h0)) = stretched_car_frame(0, start, growth);
    let input = DetectInput { bgr: &img, grey: &grey, image_from_prev: still, roll_from_prev: 0.0 };
    d.seed(&input, &BBox::from_centre(c0.x, c0.y, w0, h0)).unwrap();
    d.end_frame(&input).unwrap();
    let (mut at, mut size) = (c0, (w0, h0));
    for k in 1..frames {
        let (img, grey, _, s) = stretched_car_frame(k, start, growth);
        size = s;
        let input = DetectInput { bgr: &img, grey: &grey, image_from_prev: still, roll_from_prev: 0.0 };
        let gate = Gate { centre: at, half: Vector2::repeat(GATE_HALF_PX) };
        if let Some(det) = d.detect(&input, Some(&gate)).unwrap().first() {
            at = det.centre;
            if verified {
                d.accepted(&input, det).unwrap();
            } else {
                d.unverified(&input, det).unwrap();
            }
        }
        d.end_frame(&input).unwrap();
    }
    let (bw, bh) = d.box_size();
    (bw / size.0, bh / size.1, d.size_doubt())
}

#[test]
fn the_aspect_filter_follows_a_car_that_narrows_part_of_the_way() {
    // 25 frames narrowing 2% a frame at a constant height (a car turning from its side towards
    // its rear): it ends 0.98^24 = 0.616 of its first width, 24.6 × 30 px.
    let narrowing = (0.98, 1.0);
    let truth = 0.98f64.powi(24).ln();
    // The scale filter alone keeps the first box's aspect: box ÷ truth is 1 / 0.616 in aspect.
    let (rw, rh, _) = follow_stretched_car(DetectorConfig::default(), 1.0, narrowing, 25);
    assert!(((rw / rh).ln() + truth).abs() < 1e-9, "scale only: width {rw:.3}, height {rh:.3}");
    // With the aspect filter (9 samples 5% apart) the box's aspect moves towards the truth's,
    // though, like DSST's scale, it lags: at least a quarter of the way (in log), the height
    // still within 5%.
    let with_aspect = DetectorConfig { dcf_aspects: 9, dcf_aspect_step: 1.05, ..DetectorConfig::default() };
    let (rw, rh, _) = follow_stretched_car(with_aspect.clone(), 1.0, narrowing, 25);
    let followed = 1.0 + (rw / rh).ln() / truth;
    assert!(followed > 0.25 && (rh - 1.0).abs() < 0.05, "aspect filter: width {rw:.3}, height {rh:.3}");
    // A car that keeps its size keeps its box (no aspect drift): both sides within 2%.
    let (rw, rh, _) = follow_stretched_car(with_aspect, 1.0, (1.0, 1.0), 25);
    assert!((rw - 1.0).abs() < 0.02 && (rh - 1.0).abs() < 0.02, "still car: width {rw:.3}, height {rh:.3}");
}

#[test]
fn correlation_filter_doubts_a_box_that_lags_an_approaching_car() {
    // 25 frames at 3%: the car ends 2.03× its first width (81 px). The scale filter learns at
    // the sizes it estimated and falls behind; the size doubt (the points' growth over the box's)
    // says by how much: box × doubt is the true width within 5%.
    let (ratio, _, doubt) = follow_stretched_car(DetectorConfig::default(), 1.0, (1.03, 1.03), 25);
    assert!(ratio < 0.97, "the scale filter is expected to lag here: box ÷ true width {ratio:.3}");
    assert!((ratio * doubt - 1.0).abs() < 0.05, "box ÷ true width {ratio:.3}, doubt {doubt:.3}");
}

#[test]
fn the_size_doubt_measures_a_small_car_that_approaches() {
    // The same car starting at 12 × 9 px, 3% a frame for 25 frames: it ends 24.4 × 18.3 px. The
    // scale filter on a box this small lags far behind (its box ends under 0.7 of the truth);
    // the points' flow, measured on boxes of 8 px or more, gives the doubt: box × doubt is the
    // true width within 10%.
    let (ratio, _, doubt) = follow_stretched_car(DetectorConfig::default(), 0.3, (1.03, 1.03), 25);
    assert!(ratio < 0.7, "the scale filter is expected to lag here: box ÷ true width {ratio:.3}");
    assert!((ratio * doubt - 1.0).abs() < 0.1, "box ÷ true width {ratio:.3}, doubt {doubt:.3}");
}

#[test]
fn an_unverified_box_grows_as_far_as_its_points_do() {
    // The approaching car of the test above, every detection unverified. The box changes size
    // within the points' measured growth (3% a frame, ± its noise), so it keeps up with the car
    // at least as well as a verified box (whose scale filter lags): held, it would end at
    // 1 / 2.03 = 0.49 of the car. The doubt still says the rest: box × doubt within 5%.
    let (lagging, _, _) = follow_stretched_car(DetectorConfig::default(), 1.0, (1.03, 1.03), 25);
    let (ratio, _, doubt) = follow_stretched_car_as(DetectorConfig::default(), 1.0, (1.03, 1.03), 25, false);
    assert!(ratio >= lagging - 0.01, "unverified box ÷ true width {ratio:.3}, verified {lagging:.3}");
    assert!((ratio * doubt - 1.0).abs() < 0.05, "box ÷ true width {ratio:.3}, doubt {doubt:.3}");
    // With `free` the scale filter's estimate is taken as on a verified frame: the same box.
    let free = DetectorConfig { dcf_unverified_scale: UnverifiedScale::Free, ..DetectorConfig::default() };
    let (as_verified, _, _) = follow_stretched_car_as(free, 1.0, (1.03, 1.03), 25, false);
    assert_eq!(as_verified, lagging);
}

#[test]
fn an_unverified_box_too_small_for_the_points_keeps_its_size() {
    // The car at 0.15 of its size (6 × 4.5 px), 3% a frame for 12 frames (8.6 × 6.4 px): under
    // the 8 px the points' flow needs on both sides until the last frames, so there is no
    // measured growth and an unverified detection leaves the box as it was seeded: box ÷ true
    // width is exactly 1 / 1.03^11.
    let shrunk = 1.0 / 1.03f64.powi(11);
    let (ratio, hratio, _) = follow_stretched_car_as(DetectorConfig::default(), 0.15, (1.03, 1.03), 12, false);
    assert!((ratio - shrunk).abs() < 1e-9 && (hratio - shrunk).abs() < 1e-9, "box ÷ truth {ratio:.4} × {hratio:.4}");
    // Verified, the scale filter's estimate moves the box.
    let (verified, _, _) = follow_stretched_car(DetectorConfig::default(), 0.15, (1.03, 1.03), 12);
    assert!((verified - shrunk).abs() > 1e-3, "verified box ÷ true width {verified:.4}");
}

/// A grey texture of blobs a few px across (uniform noise blurred by `blur` px, stretched to
/// about ±40 around 120), `w`×`h`.
fn blob_texture(seed: u64, w: i32, h: i32, blur: f64) -> Mat {
    use opencv::prelude::*;
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let noise: Vec<u8> = (0..w * h).map(|_| rng.gen_range(0..=255u8)).collect();
    let noise = Mat::new_rows_cols_with_data(h, w, &noise).unwrap().clone_pointee();
    let mut blurred = Mat::default();
    imgproc::gaussian_blur(
        &noise,
        &mut blurred,
        opencv::core::Size::new(0, 0),
        blur,
        0.0,
        opencv::core::BORDER_REFLECT,
    )
    .unwrap();
    let mut out = Mat::default();
    blurred.convert_to(&mut out, opencv::core::CV_8U, 4.0, 120.0 - 4.0 * 128.0).unwrap();
    out
}

/// The whole-frame search (re-acquiring a lost target) matches coarse to fine: its answer must
/// be the full-resolution match's. A 960×540 textured frame holds the target (a 60×40 texture
/// of its own) and a look-alike (the same texture with noise added, so it scores lower); the
/// search must return the target's centre within 0.5 px and the score OpenCV's full-resolution
/// `matchTemplate` over the whole frame gives at its best place.
#[test]
fn whole_frame_search_finds_what_a_full_resolution_match_finds() {
    use opencv::core::{Rect, Scalar};
    use opencv::prelude::*;
    let target = blob_texture(11, 60, 40, 1.5);
    let mut lookalike = Mat::default();
    let mut noise = Mat::new_rows_cols_with_default(40, 60, opencv::core::CV_8U, Scalar::all(0.0)).unwrap();
    opencv::core::randu(&mut noise, &Scalar::all(0.0), &Scalar::all(60.0)).unwrap();
    opencv::core::add(&target, &noise, &mut lookalike, &opencv::core::no_array(), -1).unwrap();
    let frame_with = |at: (i32, i32), other: (i32, i32)| -> (Mat, Mat) {
        let mut grey = blob_texture(5, 960, 540, 2.0);
        target.copy_to(&mut Mat::roi_mut(&mut grey, Rect::new(at.0, at.1, 60, 40)).unwrap()).unwrap();
        lookalike.copy_to(&mut Mat::roi_mut(&mut grey, Rect::new(other.0, other.1, 60, 40)).unwrap()).unwrap();
        let mut bgr = Mat::default();
        imgproc::cvt_color(&grey, &mut bgr, imgproc::COLOR_GRAY2BGR, 0).unwrap();
        (bgr, grey)
    };
    let still = ellitrack::geometry::Affine2::identity();
    let cfg = DetectorConfig { scales: vec![1.0], ..DetectorConfig::default() };
    let mut a = Appearance::new(cfg);
    let (bgr, grey) = frame_with((100, 80), (600, 400));
    a.seed(
        &DetectInput { bgr: &bgr, grey: &grey, image_from_prev: still, roll_from_prev: 0.0 },
        &BBox::new(100.0, 80.0, 60.0, 40.0),
    )
    .unwrap();
    for (at, other) in [((700, 300), (200, 150)), ((333, 421), (400, 425)), ((10, 490), (880, 10))] {
        let (bgr, grey) = frame_with(at, other);
        let found = a
            .detect(&DetectInput { bgr: &bgr, grey: &grey, image_from_prev: still, roll_from_prev: 0.0 }, None)
            .unwrap();
        let d = found.first().expect("the target is found");
        let truth = Vector2::new(at.0 as f64 + 30.0, at.1 as f64 + 20.0);
        assert!((d.centre - truth).norm() < 0.5, "found {:?}, the target is at {truth:?}", d.centre);
        // OpenCV's own full-resolution match of the seeded template over the whole frame.
        let (mut grey_f, mut t_f, mut result) = (Mat::default(), Mat::default(), Mat::default());
        grey.convert_to(&mut grey_f, opencv::core::CV_32F, 1.0, 0.0).unwrap();
        a.template_mat().copy_to(&mut t_f).unwrap();
        imgproc::match_template(&grey_f, &t_f, &mut result, imgproc::TM_CCOEFF_NORMED, &opencv::core::no_array())
            .unwrap();
        let mut best = 0.0;
        opencv::core::min_max_loc(&result, None, Some(&mut best), None, None, &opencv::core::no_array()).unwrap();
        assert!((d.score - best).abs() < 1e-4, "score {} against the full-resolution match's {best}", d.score);
    }
}

/// A scene seen by a camera that rolls `deg_per_frame` a frame about the frame's centre: frame k
/// is frame 0 (a 36×20 px textured car on a differently textured road, 40 px right of the
/// centre) turned by k × `deg_per_frame`. Returns the frame (BGR, grey) and the car's centre.
fn rolling_frame(base: &Mat, k: usize, deg_per_frame: f64) -> (Mat, Mat, Vector2<f64>) {
    use opencv::prelude::*;
    let (cx, cy) = (base.cols() as f64 / 2.0, base.rows() as f64 / 2.0);
    let (sn, cs) = (k as f64 * deg_per_frame).to_radians().sin_cos();
    // A forward map on pixel indices: q = R (p − c) + c.
    let rows = [[cs, -sn, cx - cs * cx + sn * cy], [sn, cs, cy - sn * cx - cs * cy]];
    let m = Mat::from_slice_2d(&rows).unwrap();
    let mut grey = Mat::default();
    imgproc::warp_affine(
        base,
        &mut grey,
        &m,
        opencv::core::Size::new(base.cols(), base.rows()),
        imgproc::INTER_LINEAR,
        opencv::core::BORDER_REFLECT,
        opencv::core::Scalar::default(),
    )
    .unwrap();
    // Sensor noise, new every frame (so a still camera's frames are not identical either).
    let mut noise = Mat::new_rows_cols_with_default(
        grey.rows(),
        grey.cols(),
        opencv::core::CV_16SC1,
        opencv::core::Scalar::all(0.0),
    )
    .unwrap();
    opencv::core::set_rng_seed(k as i32 + 1).unwrap();
    opencv::core::randn(&mut noise, &opencv::core::Scalar::all(0.0), &opencv::core::Scalar::all(6.0)).unwrap();
    let mut noisy = Mat::default();
    opencv::core::add(&grey, &noise, &mut noisy, &opencv::core::no_array(), opencv::core::CV_8U).unwrap();
    let grey = noisy;
    let mut bgr = Mat::default();
    imgproc::cvt_color(&grey, &mut bgr, imgproc::COLOR_GRAY2BGR, 0).unwrap();
    // The car's centre (index 200 + 40 − ½ … in continuous px: 240, 160) turned about c.
    let (ux, uy) = (240.0 - 0.5 - cx, 160.0 - 0.5 - cy);
    (bgr, grey, Vector2::new(cx + cs * ux - sn * uy + 0.5, cy + sn * ux + cs * uy + 0.5))
}

/// Closed loop over a rolling camera (the gate on the previous answer turned with the view, as
/// the tracker's prediction would be; every answer accepted): the last answer's distance from
/// the car and the mean PSR of the last ten frames. `told` passes the true roll to the filter.
fn follow_rolling_car(deg_per_frame: f64, frames: usize, told: bool) -> (f64, f64) {
    use opencv::core::Rect;
    use opencv::prelude::*;
    let mut base = blob_texture(21, 400, 320, 1.5);
    let car = blob_texture(22, 36, 20, 2.5);
    let mut brighter = Mat::default();
    car.convert_to(&mut brighter, -1, 1.0, 60.0).unwrap();
    brighter.copy_to(&mut Mat::roi_mut(&mut base, Rect::new(222, 150, 36, 20)).unwrap()).unwrap();
    // Every roll followed from the first (the default waits for a sustained one: 7.5°).
    let mut d = Dcf::new(DetectorConfig { dcf_follow_roll_deg: 0.0, ..DetectorConfig::default() });
    let still = ellitrack::geometry::Affine2::identity();
    let (img, grey, c0) = rolling_frame(&base, 0, deg_per_frame);
    let input = DetectInput { bgr: &img, grey: &grey, image_from_prev: still, roll_from_prev: 0.0 };
    d.seed(&input, &BBox::from_centre(c0.x, c0.y, 36.0, 20.0)).unwrap();
    d.end_frame(&input).unwrap();
    let (mut at, mut truth, mut prev_truth) = (c0, c0, c0);
    let mut psr = Vec::new();
    for k in 1..frames {
        let (img, grey, c) = rolling_frame(&base, k, deg_per_frame);
        truth = c;
        let roll = if told { deg_per_frame.to_radians() } else { 0.0 };
        let input = DetectInput { bgr: &img, grey: &grey, image_from_prev: still, roll_from_prev: roll };
        let gate = Gate { centre: at + (c - prev_truth), half: Vector2::repeat(GATE_HALF_PX) };
        prev_truth = c;
        if let Some(det) = d.detect(&input, Some(&gate)).unwrap().first() {
            at = det.centre;
            psr.push(det.score);
            d.accepted(&input, det).unwrap();
        }
        d.end_frame(&input).unwrap();
    }
    let tail = &psr[psr.len().saturating_sub(10)..];
    ((at - truth).norm(), tail.iter().sum::<f64>() / tail.len().max(1) as f64)
}

#[test]
fn correlation_filter_told_the_camera_roll_keeps_a_turning_car_upright() {
    // 45 frames at 2° a frame: the view turns 88°. Told the roll, the filter samples its window
    // turned with the view, so it sees the car as on a still camera: on target, and nearly as
    // sure of it as on the same scene not turning at all (each frame has new sensor noise). Not
    // told, it learns a car smeared over every angle it passed and is far less sure (here about
    // a twentieth: PSR 13 against 244, and 6 px off).
    let (still_err, still_psr) = follow_rolling_car(0.0, 45, false);
    let (err, psr) = follow_rolling_car(2.0, 45, true);
    let (blind_err, blind_psr) = follow_rolling_car(2.0, 45, false);
    assert!(still_err < 1.0, "still camera: {still_err:.2} px off");
    assert!(err < 1.5, "told the roll: {err:.2} px off after 88°");
    assert!(psr > 0.7 * still_psr, "told the roll: PSR {psr:.1} against {still_psr:.1} on a still camera");
    assert!(blind_psr < 0.6 * psr, "not told: PSR {blind_psr:.1} (told: {psr:.1}), {blind_err:.2} px off");
}

/// A restart's rival: the template seeded on one car, matched over a window holding it and a
/// copy of it 60 px to the right, scores an exact copy as well as the car (a look-alike a box or
/// more away), a copy under heavy noise clearly lower, and with no copy only the background
/// (the car's own neighbourhood is left out).
#[test]
fn the_best_match_a_box_away_is_the_look_alike() {
    use opencv::core::{Rect, Scalar};
    use opencv::prelude::*;
    let car = blob_texture(31, 24, 16, 1.5);
    let mut away = Vec::new();
    for copy in ["exact", "noisy", "none"] {
        let mut grey = blob_texture(32, 320, 240, 2.5);
        let mut bright = Mat::default();
        car.convert_to(&mut bright, -1, 1.0, 50.0).unwrap();
        bright.copy_to(&mut Mat::roi_mut(&mut grey, Rect::new(88, 112, 24, 16)).unwrap()).unwrap();
        if copy != "none" {
            let mut twin = bright.clone();
            if copy == "noisy" {
                let mut noise =
                    Mat::new_rows_cols_with_default(16, 24, opencv::core::CV_16SC1, Scalar::all(0.0)).unwrap();
                opencv::core::set_rng_seed(5).unwrap();
                opencv::core::randn(&mut noise, &Scalar::all(0.0), &Scalar::all(40.0)).unwrap();
                opencv::core::add(&bright, &noise, &mut twin, &opencv::core::no_array(), opencv::core::CV_8U).unwrap();
            }
            twin.copy_to(&mut Mat::roi_mut(&mut grey, Rect::new(148, 112, 24, 16)).unwrap()).unwrap();
        }
        let mut bgr = Mat::default();
        imgproc::cvt_color(&grey, &mut bgr, imgproc::COLOR_GRAY2BGR, 0).unwrap();
        let still = ellitrack::geometry::Affine2::identity();
        let input = DetectInput { bgr: &bgr, grey: &grey, image_from_prev: still, roll_from_prev: 0.0 };
        let mut a = Appearance::new(DetectorConfig::default());
        a.seed(&input, &BBox::new(88.0, 112.0, 24.0, 16.0)).unwrap();
        let window = Gate { centre: Vector2::new(130.0, 120.0), half: Vector2::new(70.0, 40.0) };
        a.locate(&grey, &window).unwrap().unwrap();
        let at = a.score_at(Vector2::new(100.0, 120.0)).unwrap();
        assert!(at > 0.99, "{copy}: the car itself scores {at}");
        away.push(a.best_away_from(Vector2::new(100.0, 120.0), (24.0, 16.0)).unwrap());
    }
    assert!(away[0] > 0.99, "an exact copy a box away: {}", away[0]);
    assert!(away[1] < 0.9 && away[1] > away[2], "a noisy copy: {} (background alone {})", away[1], away[2]);
    assert!(away[2] < 0.8, "no copy: the background's best is {}", away[2]);
}

/// A whole-frame search's rival (a re-acquisition after a loss): the template seeded on one
/// car and searched for over the whole frame, which holds it and a copy of it to the right.
/// The best place the search saw a box or more from its find is the copy, scoring as the car
/// does when exact, clearly lower under heavy noise, and with no copy only the background.
/// Both ways the search runs: matched at full resolution alone (a 24 × 16 px car on a
/// 320 × 240 frame) and coarse to fine (a 48 × 32 px car).
#[test]
fn a_whole_frame_search_sees_the_look_alike_it_did_not_take() {
    use opencv::core::{Rect, Scalar};
    use opencv::prelude::*;
    for (w, h) in [(24, 16), (48, 32)] {
        let car = blob_texture(31, w, h, 1.5);
        let mut away = Vec::new();
        for copy in ["exact", "noisy", "none"] {
            let mut grey = blob_texture(32, 320, 240, 2.5);
            let mut bright = Mat::default();
            car.convert_to(&mut bright, -1, 1.0, 50.0).unwrap();
            bright.copy_to(&mut Mat::roi_mut(&mut grey, Rect::new(60, 100, w, h)).unwrap()).unwrap();
            if copy != "none" {
                let mut twin = bright.clone();
                if copy == "noisy" {
                    let mut noise =
                        Mat::new_rows_cols_with_default(h, w, opencv::core::CV_16SC1, Scalar::all(0.0)).unwrap();
                    opencv::core::set_rng_seed(5).unwrap();
                    opencv::core::randn(&mut noise, &Scalar::all(0.0), &Scalar::all(40.0)).unwrap();
                    opencv::core::add(&bright, &noise, &mut twin, &opencv::core::no_array(), opencv::core::CV_8U)
                        .unwrap();
                }
                twin.copy_to(&mut Mat::roi_mut(&mut grey, Rect::new(140 + w, 100, w, h)).unwrap()).unwrap();
            }
            let mut bgr = Mat::default();
            imgproc::cvt_color(&grey, &mut bgr, imgproc::COLOR_GRAY2BGR, 0).unwrap();
            let still = ellitrack::geometry::Affine2::identity();
            let input = DetectInput { bgr: &bgr, grey: &grey, image_from_prev: still, roll_from_prev: 0.0 };
            let mut a = Appearance::new(DetectorConfig::default());
            a.seed(&input, &BBox::new(60.0, 100.0, w as f64, h as f64)).unwrap();
            let found = a.detect(&input, None).unwrap();
            let d = found.first().unwrap_or_else(|| panic!("{w}x{h} {copy}: the car is found"));
            let car_centre = Vector2::new(60.0 + w as f64 / 2.0, 100.0 + h as f64 / 2.0);
            if copy != "exact" {
                assert!((d.centre - car_centre).norm() < 1.0, "{w}x{h} {copy}: found at {:?}", d.centre);
            }
            assert!(d.score > 0.99, "{w}x{h} {copy}: the find scores {}", d.score);
            away.push(a.best_found_away_from(d.centre, (w as f64, h as f64)).unwrap_or(-1.0));
        }
        assert!(away[0] > 0.99, "{w}x{h}: an exact copy a box away: {}", away[0]);
        assert!(away[1] < 0.9 && away[1] > away[2], "{w}x{h}: a noisy copy {} (background alone {})", away[1], away[2]);
        assert!(away[2] < 0.8, "{w}x{h}: no copy: the background's best is {}", away[2]);
    }
}
