//! The synthetic turntable clip driven frame by frame through the library API
//! (`Tracker::process`), with no video file: the guarantee, its tightness and the accuracy.

use ellitrack::config::Config;
use ellitrack::geometry::BBox;
use ellitrack::io::video::Frame;
use ellitrack::synth::{PanBehaviour, Scenario, SynthOptions};
use ellitrack::track::{MultiTracker, TrackStatus, Tracker, TrackerOptions};
use nalgebra::Vector2;

struct Outcome {
    frames: usize,
    inside: usize,
    smaller_than_box: usize,
    within_20px: usize,
}

/// Frame `k` of `sc`, taken at `time_s`, into `frame`.
fn render(sc: &mut Scenario, k: usize, time_s: f64, frame: &mut Frame) {
    sc.render(k, &mut frame.image).unwrap();
    frame.index = k;
    frame.time_s = time_s;
}

/// A tracker at the defaults for `sc`, seeded with its first true box (the OTB protocol).
fn tracker_for(sc: &Scenario, compare: bool) -> Tracker {
    let first = sc.truth()[0];
    let init_box = Some(BBox::new(first.box_x, first.box_y, first.box_w, first.box_h));
    Tracker::new(Config::default(), TrackerOptions { fps: sc.opts.fps, init_box, compare }).unwrap()
}

fn drive(opts: SynthOptions) -> Outcome {
    let mut sc = Scenario::new(opts).unwrap();
    let truth = sc.truth().to_vec();
    let mut tracker = tracker_for(&sc, true);
    let mut frame = Frame::default();
    let mut out = Outcome { frames: 0, inside: 0, smaller_than_box: 0, within_20px: 0 };
    for (k, t) in truth.iter().enumerate() {
        render(&mut sc, k, t.time_s, &mut frame);
        let r = tracker.process(&frame).unwrap();
        assert_eq!(r.index, k);
        if k == 0 {
            assert_eq!(r.status, TrackStatus::Init);
        }
        out.frames += 1;
        let Some(e) = r.estimate else { continue };
        let true_centre = Vector2::new(t.cx, t.cy);
        if e.ellipse_in_image.mahalanobis2(&true_centre) <= 1.0 {
            out.inside += 1;
        }
        if e.ellipse_in_image.area() < t.box_w * t.box_h {
            out.smaller_than_box += 1;
        }
        if (e.centre_in_image - true_centre).norm() <= 20.0 {
            out.within_20px += 1;
        }
        // The Kalman baseline ran alongside on the same detections.
        assert!(r.compare.is_some(), "frame {k}: --compare estimate missing");
    }
    out
}

fn check(name: &str, o: Outcome) {
    let n = o.frames as f64;
    assert!(o.inside as f64 >= 0.99 * n, "{name}: true centre inside the ellipse on {}/{}", o.inside, o.frames);
    assert!(
        o.smaller_than_box as f64 >= 0.99 * n,
        "{name}: ellipse smaller than the box on {}/{}",
        o.smaller_than_box,
        o.frames
    );
    assert!(o.within_20px as f64 >= 0.95 * n, "{name}: centre within 20 px on {}/{}", o.within_20px, o.frames);
}

#[test]
fn overshooting_pan_with_lamp_posts_and_exposure_drift() {
    let o = drive(SynthOptions {
        seed: 11,
        frames: 200,
        pan: PanBehaviour::Overshoot,
        occluders: 6,
        ..SynthOptions::default()
    });
    check("overshoot", o);
}

#[test]
fn lagging_pan_faster_vehicle_noisier_sensor() {
    let o = drive(SynthOptions {
        seed: 12,
        frames: 200,
        pan: PanBehaviour::Lag,
        speed_px_s: 140.0,
        accel_px_s2: 120.0,
        noise: 8.0,
        exposure_drift: 0.35,
        ..SynthOptions::default()
    });
    check("lag", o);
}

#[test]
fn static_camera_is_the_identity_case() {
    let o = drive(SynthOptions {
        seed: 13,
        frames: 150,
        pan: PanBehaviour::Static,
        speed_px_s: 60.0,
        ..SynthOptions::default()
    });
    check("static", o);
}

/// A variable frame rate: the same frames stamped at twice their spacing for the second half.
/// The tracker steps by each frame's own time, so the scene velocity it reports there is half
/// the synthetic truth's (the same displacement over twice the time), and the set still holds
/// the truth.
#[test]
fn each_frame_steps_by_its_own_timestamp() {
    let mut sc = Scenario::new(SynthOptions { frames: 120, seed: 3, ..SynthOptions::default() }).unwrap();
    let truth = sc.truth().to_vec();
    let fps = sc.opts.fps;
    let mut tracker = tracker_for(&sc, false);
    let mut frame = Frame::default();
    let half = truth.len() / 2;
    let time = |k: usize| if k <= half { k as f64 / fps } else { (half + 2 * (k - half)) as f64 / fps };
    let (mut ratios, mut inside) = (Vec::new(), 0);
    for (k, t) in truth.iter().enumerate() {
        render(&mut sc, k, time(k), &mut frame);
        let r = tracker.process(&frame).unwrap();
        let Some(e) = r.estimate else { continue };
        inside += (e.ellipse_in_image.mahalanobis2(&Vector2::new(t.cx, t.cy)) <= 1.0) as usize;
        if k > half + 20 && t.scene_vx.abs() > 20.0 {
            ratios.push(e.velocity_scene.x / t.scene_vx);
        }
    }
    ratios.sort_by(|a, b| a.total_cmp(b));
    let median = ratios[ratios.len() / 2];
    assert!((median - 0.5).abs() < 0.1, "median velocity ratio {median:.3} over {} frames", ratios.len());
    assert!(inside as f64 >= 0.99 * truth.len() as f64, "inside on {inside}/{}", truth.len());
}

/// The look-ahead for a pan loop (`Tracker::lookahead`): on a lagging pan, after every frame
/// that vouches for its set, the set predicted a third of a second ahead holds where the car is
/// then (its true centre, taken into the scene by that later frame's camera motion, within the
/// 2 px of *honest*) on at least 99% of them; the vehicle's acceleration (120 px/s²) is within
/// the model's bound. The same set in the last frame's image is the scene set mapped back.
#[test]
fn the_lookahead_holds_where_the_car_will_be() {
    let mut sc = Scenario::new(SynthOptions {
        seed: 21,
        frames: 180,
        pan: PanBehaviour::Lag,
        accel_px_s2: 120.0,
        ..SynthOptions::default()
    })
    .unwrap();
    let truth = sc.truth().to_vec();
    let fps = sc.opts.fps;
    let mut tracker = tracker_for(&sc, false);
    assert!(tracker.lookahead(0.1).unwrap().is_none(), "nothing before the first frame");
    let ahead = 10;
    let horizon = ahead as f64 / fps;
    let mut sets = vec![None; truth.len()];
    let (mut checked, mut held) = (0, 0);
    let mut frame = Frame::default();
    for (k, t) in truth.iter().enumerate() {
        render(&mut sc, k, t.time_s, &mut frame);
        let r = tracker.process(&frame).unwrap();
        let scene_truth = r.camera.scene_from_image.apply(&Vector2::new(t.cx, t.cy));
        if let Some(set) = k.checked_sub(ahead).and_then(|j| sets[j]) {
            let set: ellitrack::geometry::Ellipse2 = set;
            checked += 1;
            held += (set.radial_distance_outside(&scene_truth) <= 2.0) as usize;
        }
        if let Some(l) = tracker.lookahead(horizon).unwrap().filter(|l| l.vouched) {
            assert_eq!(l.horizon_s, horizon);
            let back = l.scene.transformed(&r.camera.scene_from_image.inverse().unwrap());
            assert!((back.centre - l.in_last_image.centre).norm() < 1e-6, "frame {k}");
            sets[k] = Some(l.scene);
        }
    }
    assert!(checked >= 120, "{checked} look-aheads checked");
    assert!(held as f64 >= 0.99 * checked as f64, "held {held} of {checked}");
}

fn seed_box(t: &ellitrack::synth::TruthRow) -> BBox {
    BBox::new(t.box_x, t.box_y, t.box_w, t.box_h)
}

/// One target on the shared camera is the single tracker, frame for frame, value for value
/// (the camera measured once for all, with the one box kept out, is the tracker's own).
#[test]
fn a_multi_tracker_of_one_target_is_the_tracker() {
    let opts = SynthOptions { seed: 8, frames: 90, pan: PanBehaviour::Lag, ..SynthOptions::default() };
    let mut sc = Scenario::new(opts).unwrap();
    let truth = sc.truth().to_vec();
    let topts = TrackerOptions { fps: sc.opts.fps, init_box: None, compare: true };
    let mut multi = MultiTracker::new(Config::default(), topts, &[seed_box(&truth[0])]).unwrap();
    let mut single = tracker_for(&sc, true);
    let mut frame = Frame::default();
    for (k, t) in truth.iter().enumerate() {
        render(&mut sc, k, t.time_s, &mut frame);
        let one = single.process(&frame).unwrap();
        let all = multi.process(&frame).unwrap();
        assert_eq!(all.len(), 1);
        assert_eq!(all[0], one, "frame {k}");
    }
    assert!(MultiTracker::new(Config::default(), TrackerOptions { fps: 25.0, ..Default::default() }, &[]).is_err());
}

/// Two cars at once, the camera following the first: each target's set holds its own car's
/// true centre (within 2 px) on at least 99% of the frames it vouches for, it vouches on most
/// frames, and it does not hold the other car's centre (no swap, though both are in view and
/// the camera's motion is measured around both). Once with a blue car ahead in the far lane,
/// once with a look-alike that the first car overtakes with most of its height in front of it.
#[test]
fn two_vehicles_at_once_each_set_holds_its_own() {
    use ellitrack::synth::OtherVehicle;
    for (frames, other) in [
        (200, OtherVehicle { lead_px: 150.0, lane_px: -30.0, speed_px_s: 75.0, look_alike: false }),
        (250, OtherVehicle { lead_px: 150.0, lane_px: -8.0, speed_px_s: 40.0, look_alike: true }),
    ] {
        two_vehicles(SynthOptions {
            seed: 14,
            frames,
            pan: PanBehaviour::Lag,
            others: vec![other],
            ..SynthOptions::default()
        });
    }
}

fn two_vehicles(opts: SynthOptions) {
    let mut sc = Scenario::new(opts).unwrap();
    let truths = [sc.truth().to_vec(), sc.other_truth(0).to_vec()];
    let n = truths[0].len();
    assert!(
        truths[1].iter().all(|t| t.box_x > 0.0 && t.box_x + t.box_w < sc.opts.width as f64),
        "the second car stays in view"
    );
    let seeds = [seed_box(&truths[0][0]), seed_box(&truths[1][0])];
    let topts = TrackerOptions { fps: sc.opts.fps, init_box: None, compare: false };
    let mut multi = MultiTracker::new(Config::default(), topts, &seeds).unwrap();
    let mut frame = Frame::default();
    let (mut vouched, mut held, mut swapped) = ([0usize; 2], [0usize; 2], [0usize; 2]);
    let mut overtaken = false;
    for (k, pair) in truths[0].iter().zip(&truths[1]).enumerate() {
        render(&mut sc, k, pair.0.time_s, &mut frame);
        overtaken |= pair.0.cx > pair.1.cx;
        let results = multi.process(&frame).unwrap();
        assert_eq!(results.len(), 2);
        let centres = [Vector2::new(pair.0.cx, pair.0.cy), Vector2::new(pair.1.cx, pair.1.cy)];
        for (i, r) in results.iter().enumerate() {
            let Some(e) = r.estimate.as_ref().filter(|_| r.status.vouches()) else { continue };
            let (own, other) = (centres[i], centres[1 - i]);
            vouched[i] += 1;
            held[i] += (e.ellipse_in_image.radial_distance_outside(&own) <= 2.0) as usize;
            swapped[i] += (e.ellipse_in_image.radial_distance_outside(&other) <= 2.0) as usize;
        }
    }
    let alike = sc.opts.others[0].look_alike;
    assert!(!alike || overtaken, "the look-alike is overtaken");
    for i in 0..2 {
        let what = format!("look-alike {alike}, target {}", i + 1);
        assert!(vouched[i] as f64 >= 0.8 * n as f64, "{what}: vouched on {} of {n}", vouched[i]);
        assert!(held[i] as f64 >= 0.99 * vouched[i] as f64, "{what}: held {} of {}", held[i], vouched[i]);
        assert_eq!(swapped[i], 0, "{what}: held the other car");
    }
}

/// A lost vehicle's restart never takes another tracked vehicle. A still camera; a car drives
/// out of view past its look-alike (the same sprite), which stays in view. Tracked alone, the
/// leaving car's tracker restarts on the look-alike (its whole-frame search finds it, the only
/// match in the frame); tracked beside the look-alike's own tracker, it stays lost, and the
/// look-alike's tracker keeps its car.
#[test]
fn a_lost_vehicle_never_restarts_on_another_tracked_one() {
    use ellitrack::synth::OtherVehicle;
    let opts = SynthOptions {
        seed: 5,
        frames: 250,
        pan: PanBehaviour::Static,
        speed_px_s: 25.0,
        accel_px_s2: 20.0,
        occluders: 0,
        others: vec![OtherVehicle { lead_px: 60.0, lane_px: -32.0, speed_px_s: 150.0, look_alike: true }],
        ..SynthOptions::default()
    };
    let mut sc = Scenario::new(opts).unwrap();
    let (stays, leaves) = (sc.truth().to_vec(), sc.other_truth(0).to_vec());
    let w = sc.opts.width as f64;
    let gone = leaves.iter().position(|t| t.box_x > w).expect("the fast car leaves the view");
    assert!(gone < 100 && stays.iter().all(|t| t.box_x > 0.0 && t.box_x + t.box_w < w), "{gone}");
    let topts = TrackerOptions { fps: sc.opts.fps, init_box: None, compare: false };
    let mut alone =
        Tracker::new(Config::default(), TrackerOptions { init_box: Some(seed_box(&leaves[0])), ..topts.clone() })
            .unwrap();
    let seeds = [seed_box(&leaves[0]), seed_box(&stays[0])];
    let mut both = MultiTracker::new(Config::default(), topts, &seeds).unwrap();
    let on_stayer = |r: &ellitrack::track::FrameResult, k: usize| {
        r.status.vouches()
            && r.estimate
                .as_ref()
                .is_some_and(|e| (e.centre_in_image - Vector2::new(stays[k].cx, stays[k].cy)).norm() < 10.0)
    };
    let (mut alone_took, mut beside_took, mut stayer_held) = (0, 0, 0);
    let mut frame = Frame::default();
    for (k, t) in stays.iter().enumerate() {
        render(&mut sc, k, t.time_s, &mut frame);
        alone_took += on_stayer(&alone.process(&frame).unwrap(), k) as usize;
        let rs = both.process(&frame).unwrap();
        beside_took += on_stayer(&rs[0], k) as usize;
        stayer_held += on_stayer(&rs[1], k) as usize;
    }
    assert!(alone_took > 0, "alone, the leaving car's tracker restarts on the look-alike");
    assert_eq!(beside_took, 0, "beside the look-alike's tracker it does not");
    assert!(stayer_held as f64 >= 0.9 * stays.len() as f64, "the look-alike's tracker keeps it: {stayer_held}");
}
