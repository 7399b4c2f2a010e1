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

const SIDE: i32 = 24;

/// A 320×240 frame: a fixed grey texture (so the camera-motion estimate has something to lock
/// on, and finds it still) with a red 24 px square, crossed by a dark red stripe, at each of
/// `targets` (top-left corners).
fn frame(targets: &[(i32, i32)]) -> Mat {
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
    for &(x, y) in targets {
        let paint = |m: &mut Mat, r: Rect, c: Scalar| imgproc::rectangle(m, r, c, -1, imgproc::LINE_8, 0).unwrap();
        paint(&mut m, Rect::new(x, y, SIDE, SIDE), Scalar::new(20.0, 20.0, 230.0, 0.0));
        paint(&mut m, Rect::new(x + 9, y, 6, SIDE), Scalar::new(10.0, 10.0, 110.0, 0.0));
        paint(&mut m, Rect::new(x, y + 9, SIDE, 6), Scalar::new(10.0, 10.0, 110.0, 0.0));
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
