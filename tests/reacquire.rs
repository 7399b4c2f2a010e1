//! Re-acquisition after a loss, driven frame by frame through `Tracker::process` on drawn
//! frames: a whole-frame search claims the set again only on a target it cannot take for a
//! look-alike (`restart_unique`, the same bar as a restart inside the track).

use ellitrack::config::Config;
use ellitrack::geometry::BBox;
use ellitrack::io::video::Frame;
use ellitrack::track::{TrackStatus, Tracker, TrackerOptions};
use nalgebra::Vector2;
use opencv::core::{Mat, Rect, Scalar, CV_8UC3};
use opencv::imgproc;
use opencv::prelude::*;

const SIDE: i32 = 24;

/// A 320×240 frame: a fixed grey texture (so the camera-motion estimate has something to lock
/// on, and finds it still) with a red 24 px square, crossed by a dark red stripe, at each of
/// `targets` (top-left corners).
fn frame(targets: &[(i32, i32)]) -> Mat {
    frame_with(targets, 0.0)
}

/// [`frame`] with each target's pattern a blend: (1 − `t`) of its cross and `t` of a `#` (the
/// same dark red in two stripes 3 px wide, 3 px from the sides, each way).
fn frame_with(targets: &[(i32, i32)], t: f64) -> Mat {
    let mut m = Mat::new_rows_cols_with_default(240, 320, CV_8UC3, Scalar::all(150.0)).unwrap();
    // 60 grey blobs at places and shades from a fixed linear congruential sequence (not a
    // grid: a periodic background would alias the camera-motion estimate).
    let mut state: u32 = 12345;
    let mut next = |n: u32| {
        state = state.wrapping_mul(1_103_515_245).wrapping_add(12_345);
        ((state >> 16) % n) as i32
    };
    for _ in 0..60 {
        let r = Rect::new(next(300), next(225), 6 + next(20), 6 + next(16));
        let shade = 90.0 + next(120) as f64;
        imgproc::rectangle(&mut m, r, Scalar::all(shade), -1, imgproc::LINE_8, 0).unwrap();
    }
    let paint = |m: &mut Mat, r: Rect, c: Scalar| imgproc::rectangle(m, r, c, -1, imgproc::LINE_8, 0).unwrap();
    let (red, dark) = (Scalar::new(20.0, 20.0, 230.0, 0.0), Scalar::new(10.0, 10.0, 110.0, 0.0));
    let mut cross = Mat::new_rows_cols_with_default(SIDE, SIDE, CV_8UC3, red).unwrap();
    paint(&mut cross, Rect::new(9, 0, 6, SIDE), dark);
    paint(&mut cross, Rect::new(0, 9, SIDE, 6), dark);
    let mut hash = Mat::new_rows_cols_with_default(SIDE, SIDE, CV_8UC3, red).unwrap();
    for a in [3, SIDE - 6] {
        paint(&mut hash, Rect::new(a, 0, 3, SIDE), dark);
        paint(&mut hash, Rect::new(0, a, SIDE, 3), dark);
    }
    let mut target = Mat::default();
    opencv::core::add_weighted(&cross, 1.0 - t, &hash, t, 0.0, &mut target, -1).unwrap();
    for &(x, y) in targets {
        // The part inside the frame (a target leaving the view is cut off by its edge).
        let inside = Rect::new(x, y, SIDE, SIDE) & Rect::new(0, 0, m.cols(), m.rows());
        if inside.width > 0 && inside.height > 0 {
            let part = Rect::new(inside.x - x, inside.y - y, inside.width, inside.height);
            Mat::roi(&target, part).unwrap().copy_to(&mut Mat::roi_mut(&mut m, inside).unwrap()).unwrap();
        }
    }
    m
}

/// The first `reset`'s box centre and the true centre of the target it should be on.
type ResetAt = (Vector2<f64>, Vector2<f64>);

/// Tracks the target from (100, 100) as it drives out of view to the right, shows the empty
/// scene until the track is lost, then `twins` frames with two copies of the target and 20 with
/// one, all moving 1 px a frame to the right (a still frame would be a duplicate: no new
/// information, no search). Returns the statuses from the first frame with two, and the first
/// `reset`'s box centre against the true centre of the copy that stays.
fn run(twins: usize) -> (Vec<TrackStatus>, Option<ResetAt>) {
    let mut cfg = Config::default();
    cfg.tracking.lost_after_misses = 5;
    let opts =
        TrackerOptions { fps: 30.0, init_box: Some(BBox::new(100.0, 100.0, SIDE as f64, SIDE as f64)), compare: false };
    let mut tracker = Tracker::new(cfg, opts).unwrap();
    let (mut k, mut statuses, mut reset) = (0, Vec::new(), None);
    let mut step = |targets: &[(i32, i32)], keep: bool| {
        let r = tracker.process(&Frame::new(k, k as f64 / 30.0, frame(targets))).unwrap();
        k += 1;
        if keep {
            statuses.push(r.status);
            if let (TrackStatus::Reset, None, Some(e)) = (r.status, reset, r.estimate) {
                let (cx, cy) = e.bbox.centre();
                let (tx, ty) = targets[targets.len() - 1];
                let half = SIDE as f64 / 2.0;
                reset = Some((Vector2::new(cx, cy), Vector2::new(tx as f64 + half, ty as f64 + half)));
            }
        }
        r.status
    };
    // 6 px a frame, out of view.
    for i in 0..40 {
        let s = step(&[(100 + 6 * i, 100)], false);
        assert!(i >= 30 || s != TrackStatus::Lost, "lost at frame {i}, in view");
    }
    let mut lost = false;
    for i in 0..60 {
        // The empty scene, shifted a pixel now and then so no frame repeats the one before.
        if step(&[(400 + i, 400)], false) == TrackStatus::Lost {
            lost = true;
            break;
        }
    }
    assert!(lost, "the track is lost once the target has left");
    for j in 0..twins as i32 {
        step(&[(40 + j, 40), (220 + j, 170)], true);
    }
    for j in twins as i32..twins as i32 + 20 {
        step(&[(220 + j, 170)], true);
    }
    (statuses, reset)
}

#[test]
fn a_lost_track_is_not_restarted_on_one_of_two_look_alikes() {
    let twins = 15;
    let (statuses, reset) = run(twins);
    // While there are two, the search (every `reacquire_every` frames) sees both: no restart.
    assert!(statuses[..twins].iter().all(|s| *s == TrackStatus::Lost), "two look-alikes: {:?}", &statuses[..twins]);
    // Alone, the target is found again within a few searches, where it is.
    let first = statuses[twins..].iter().position(|s| *s == TrackStatus::Reset).expect("one target: a reset");
    assert!(first <= 6, "reset {first} frames after the look-alike left");
    let (at, truth) = reset.unwrap();
    assert!((at - truth).abs().max() <= 2.0, "reset at {at:?}, target at {truth:?}");
}

/// The control: with the target alone from the start, the first searches restart on it (the
/// check above refuses look-alikes, not every re-acquisition).
#[test]
fn a_lost_track_restarts_on_the_target_alone() {
    let (statuses, reset) = run(0);
    let first = statuses.iter().position(|s| *s == TrackStatus::Reset).expect("a reset");
    assert!(first <= 6, "reset {first} frames after the target came back");
    let (at, truth) = reset.unwrap();
    assert!((at - truth).abs().max() <= 2.0, "reset at {at:?}, target at {truth:?}");
}

/// A target that changed while it was tracked, found again after a loss. Its cross turns into
/// a `#` while it is tracked (the learning template follows, the first frame's does not), it
/// leaves the view, and it comes back alone. The first frame's template (the anchor) now matches
/// it below `reacquire_min_score`, and matches the background about as well elsewhere (checked
/// first: the premise of this test), so its map cannot tell the target from a look-alike; the
/// learning template, which finds it, sees nothing as good elsewhere on two searches in a row,
/// and the track restarts on it, where it is.
#[test]
fn a_target_that_changed_is_found_again_though_the_first_frame_matches_it_weakly() {
    use ellitrack::config::DetectorConfig;
    use ellitrack::vision::detect::{Appearance, DetectInput, Detector, Gate};
    let grey_of = |m: &Mat| {
        let mut g = Mat::default();
        imgproc::cvt_color(m, &mut g, imgproc::COLOR_BGR2GRAY, 0).unwrap();
        g
    };
    let half = SIDE as f64 / 2.0;
    let back = |j: i32| (200 + j, 170);
    {
        let (first, changed) = (frame(&[(60, 100)]), frame_with(&[back(0)], 1.0));
        let (g0, g1) = (grey_of(&first), grey_of(&changed));
        let still = ellitrack::geometry::Affine2::identity();
        let input = DetectInput { bgr: &first, grey: &g0, image_from_prev: still, roll_from_prev: 0.0 };
        let mut anchor = Appearance::new(DetectorConfig::default());
        anchor.seed(&input, &BBox::new(60.0, 100.0, SIDE as f64, SIDE as f64)).unwrap();
        let frame_gate = Gate { centre: Vector2::new(160.0, 120.0), half: Vector2::new(160.0, 120.0) };
        anchor.locate(&g1, &frame_gate).unwrap();
        let target = Vector2::new(back(0).0 as f64 + half, back(0).1 as f64 + half);
        let at = anchor.score_at(target).unwrap();
        let away = anchor.best_away_from(target, (SIDE as f64, SIDE as f64)).unwrap();
        let cfg = Config::default();
        assert!(at < cfg.detector.reacquire_min_score, "the anchor on the changed target: {at}");
        assert!(away >= at - cfg.tracking.verify_margin, "the anchor elsewhere {away}, on the target {at}");
    }
    let mut cfg = Config::default();
    cfg.tracking.lost_after_misses = 5;
    let opts =
        TrackerOptions { fps: 30.0, init_box: Some(BBox::new(60.0, 100.0, SIDE as f64, SIDE as f64)), compare: false };
    let mut tracker = Tracker::new(cfg, opts).unwrap();
    let mut k = 0;
    let mut step = |targets: &[(i32, i32)], t: f64| {
        let r = tracker.process(&Frame::new(k, k as f64 / 30.0, frame_with(targets, t))).unwrap();
        k += 1;
        r
    };
    // Tracked, a pixel a frame, while it changes over 150 frames, and 50 more as it is now.
    for i in 0..200 {
        let r = step(&[(60 + i, 100)], (i as f64 / 150.0).min(1.0));
        assert!(r.status.vouches(), "frame {i}: {:?} while tracked", r.status);
    }
    // Out of view to the right, then the empty scene until lost.
    for i in 0..20 {
        step(&[(260 + 6 * i, 100)], 1.0);
    }
    let lost = (0..60).any(|i| step(&[(400 + i, 400)], 1.0).status == TrackStatus::Lost);
    assert!(lost, "the track is lost once the target has left");
    let mut reset = None;
    for j in 0..20 {
        let r = step(&[back(j)], 1.0);
        if r.status == TrackStatus::Reset {
            let (cx, cy) = r.estimate.unwrap().bbox.centre();
            reset = Some((j, Vector2::new(cx, cy), Vector2::new(back(j).0 as f64 + half, back(j).1 as f64 + half)));
            break;
        }
    }
    let (j, at, truth) = reset.expect("the changed target is found again");
    assert!(j <= 9, "reset {j} frames after it came back");
    assert!((at - truth).abs().max() <= 2.0, "reset at {at:?}, target at {truth:?}");
}

/// A lost track restarts only on a find it makes again: a target that shows itself somewhere
/// else on every search (every `reacquire_every` frames, a box or more away each time: a
/// look-alike glimpsed here and there) restarts nothing; staying put, it restarts the track
/// on the next search but one, where it is.
#[test]
fn a_lost_track_restarts_only_on_a_find_made_again() {
    let mut cfg = Config::default();
    cfg.tracking.lost_after_misses = 5;
    let every = cfg.tracking.reacquire_every as usize;
    let opts =
        TrackerOptions { fps: 30.0, init_box: Some(BBox::new(100.0, 100.0, SIDE as f64, SIDE as f64)), compare: false };
    let mut tracker = Tracker::new(cfg, opts).unwrap();
    let mut k = 0;
    let mut step = |targets: &[(i32, i32)]| {
        let r = tracker.process(&Frame::new(k, k as f64 / 30.0, frame(targets))).unwrap();
        k += 1;
        r
    };
    for i in 0..40 {
        step(&[(100 + 6 * i, 100)]);
    }
    let lost = (0..60).any(|i| step(&[(400 + i, 400)]).status == TrackStatus::Lost);
    assert!(lost, "the track is lost once the target has left");
    // Four places far apart, a new one every `every` frames (each frame moved a pixel on, so
    // none repeats the one before).
    let places = [(40, 40), (220, 170), (40, 170), (220, 40)];
    for n in 0..12 * every {
        let (x, y) = places[(n / every) % places.len()];
        let r = step(&[(x + n as i32 % every as i32, y)]);
        assert_eq!(r.status, TrackStatus::Lost, "frame {n}: restarted on a find made once");
    }
    let half = SIDE as f64 / 2.0;
    for j in 0..4 * every as i32 {
        let r = step(&[(120 + j, 120)]);
        if r.status == TrackStatus::Reset {
            let (cx, cy) = r.estimate.unwrap().bbox.centre();
            let truth = Vector2::new(120.0 + j as f64 + half, 120.0 + half);
            assert!(j as usize <= 2 * every, "reset {j} frames after it stayed");
            assert!((Vector2::new(cx, cy) - truth).abs().max() <= 2.0, "reset at {cx}, {cy}, target at {truth:?}");
            return;
        }
    }
    panic!("the target staying put is found again");
}
