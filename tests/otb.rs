//! Real footage, when it is there: OTB Car1 from `../shared/data/otb-car1` (not shipped with the
//! project; the test says so and passes without it). OTB one-pass protocol: the first
//! ground-truth box seeds the tracker, which is never re-seeded. The thresholds are the issue's
//! acceptance figures: success AUC at least OpenCV CSRT's 0.459 less the 0.02 decoder margin,
//! and the true centre within 2 px of an ellipse no larger than the true box on ≥ 95% of frames.

use ellitrack::config::Config;
use ellitrack::eval::{read_groundtruth, row_from_result, MetricsAcc};
use ellitrack::pipeline::{Tracker, TrackerOptions};
use ellitrack::video::{open_source, Frame};
use std::path::Path;

#[test]
fn car1_one_pass_beats_csrt_with_a_tight_guaranteed_ellipse() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/otb-car1");
    let (clip, gt_path) = (dir.join("car1.mp4"), dir.join("groundtruth_rect.txt"));
    if !clip.exists() || !gt_path.exists() {
        eprintln!("skipped: {} not found (evaluation data, not part of the project)", dir.display());
        return;
    }
    let gt = read_groundtruth(&gt_path).unwrap();
    let mut source = open_source(clip.to_str().unwrap(), None).unwrap();
    let opts = TrackerOptions { fps: source.fps(), init_box: gt[0], compare: false };
    let mut tracker = Tracker::new(Config::default(), opts).unwrap();
    let (mut frame, mut acc, mut k) = (Frame::default(), MetricsAcc::default(), 0);
    while source.read(&mut frame).unwrap() {
        let r = tracker.process(&frame).unwrap();
        acc.add(gt.get(k).and_then(|g| g.as_ref()), &row_from_result(&r));
        k += 1;
    }
    let m = acc.finish();
    assert_eq!(m.frames, 1020, "Car1 has 1020 annotated frames");
    assert!(m.success_auc >= 0.459 - 0.02, "success AUC {:.3}", m.success_auc);
    assert!(m.precision_20px >= 0.95, "precision@20 {:.3}", m.precision_20px);
    assert!(m.inside_ellipse_2px >= 0.95, "centre within 2 px of the ellipse on {:.3}", m.inside_ellipse_2px);
    assert!(m.ellipse_le_box >= 0.95, "ellipse no larger than the box on {:.3}", m.ellipse_le_box);
}
