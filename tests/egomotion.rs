//! Ego-motion recovered on a synthetic pan: the accumulated `scene_from_image` must follow the
//! true pan offset to within a stated error.

use ellitrack::config::EgoMotionConfig;
use ellitrack::geometry::BBox;
use ellitrack::synth::{PanBehaviour, Scenario, SynthOptions};
use ellitrack::vision::egomotion::EgoMotion;
use opencv::imgproc;

#[test]
fn pan_is_recovered_frame_to_frame_and_accumulated() {
    let mut sc = Scenario::new(SynthOptions {
        seed: 5,
        frames: 120,
        pan: PanBehaviour::Overshoot,
        pan_jitter_px: 1.0,
        ..SynthOptions::default()
    })
    .unwrap();
    let truth = sc.truth().to_vec();
    let mut ego = EgoMotion::new(EgoMotionConfig::default());
    let (mut img, mut grey) = (opencv::core::Mat::default(), opencv::core::Mat::default());
    let mut worst_step: f64 = 0.0;
    let mut worst_total: f64 = 0.0;
    let mut max_true_step: f64 = 0.0;
    for (k, t) in truth.iter().enumerate() {
        sc.render(k, &mut img).unwrap();
        imgproc::cvt_color(&img, &mut grey, imgproc::COLOR_BGR2GRAY, 0).unwrap();
        let target = BBox::new(t.box_x, t.box_y, t.box_w, t.box_h);
        let step = ego.update(&grey, std::slice::from_ref(&target)).unwrap();
        if k == 0 {
            continue;
        }
        // Background points move by −Δpan in x (the camera turns right, the scene slides left).
        let true_dx = -(t.pan_px - truth[k - 1].pan_px);
        max_true_step = max_true_step.max(true_dx.abs());
        worst_step = worst_step.max((step.image_from_prev.t.x - true_dx).abs());
        // scene_from_image adds back the pan since frame 0.
        let true_total = t.pan_px - truth[0].pan_px;
        worst_total = worst_total.max((step.scene_from_image.t.x - true_total).abs());
    }
    assert!(max_true_step > 2.0, "the clip should pan (max step {max_true_step:.2} px)");
    // The default `ego_bound_px` is 0.5 px per frame; the measured error must stay inside it.
    assert!(worst_step < 0.5, "worst per-frame ego-motion error {worst_step:.3} px");
    assert!(worst_total < 0.5 * truth.len() as f64, "accumulated error {worst_total:.2} px");
}
