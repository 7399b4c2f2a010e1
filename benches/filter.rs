//! One predict+update step of the 4-state, 2-output tracking model: set-membership against
//! Kalman (the ratio is what matters), the tracker's per-frame filter work (coasting-aware
//! predict, gating test, update), and the whole per-frame `Tracker::process` on a rendered frame.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use ellitrack::config::Config;
use ellitrack::filter::model::constant_velocity_2d;
use ellitrack::filter::{Coast, Kalman, SetMembership, StateFilter};
use ellitrack::geometry::{BBox, Ellipsoid};
use ellitrack::io::video::Frame;
use ellitrack::synth::{Scenario, SynthOptions};
use ellitrack::track::{Tracker, TrackerOptions};
use nalgebra::Vector4;

fn measurements(n: usize) -> Vec<[Option<f64>; 2]> {
    // a target moving at 100 px/s, measured at ±3 px alternately
    (0..n)
        .map(|k| {
            [Some(4.0 * k as f64 + if k % 2 == 0 { 3.0 } else { -3.0 }), Some(if k % 3 == 0 { 3.0 } else { -3.0 })]
        })
        .collect()
}

fn steps(c: &mut Criterion) {
    let model = constant_velocity_2d(1.0 / 25.0, 400.0, 0.5, 4.0);
    let start = Ellipsoid::from_box(Vector4::zeros(), Vector4::new(4.0, 4.0, 400.0, 400.0));
    let zs = measurements(1000);

    let sm = SetMembership::new(model.clone());
    c.bench_function("setmember predict+update (4 states, 2 outputs)", |b| {
        let mut est = sm.initial(&start);
        let mut k = 0;
        b.iter(|| {
            est = sm.step(&est, Some(&zs[k % zs.len()])).unwrap();
            k += 1;
            if k % zs.len() == 0 {
                est = sm.initial(&start);
            }
            black_box(&est);
        })
    });

    let kf = Kalman::new(model.clone());
    c.bench_function("kalman predict+update (4 states, 2 outputs)", |b| {
        let mut est = kf.initial(&start);
        let mut k = 0;
        b.iter(|| {
            est = kf.step(&est, Some(&zs[k % zs.len()])).unwrap();
            k += 1;
            black_box(&est);
        })
    });

    c.bench_function("tracker filter work per frame (coast-aware predict, gate, update)", |b| {
        let mut est = sm.initial(&start);
        let mut coast = Coast::new(est.as_set());
        let mut k = 0;
        b.iter(|| {
            let pred = sm.predict_coasting(&est, &mut coast).unwrap();
            let z = zs[k % zs.len()];
            let ok = sm.consistent(&pred, &z, &sm.model.sigma);
            est = if ok { sm.update(&pred, &z).unwrap() } else { pred };
            coast = Coast::new(est.as_set());
            k += 1;
            if k % zs.len() == 0 {
                est = sm.initial(&start);
            }
            black_box(&est);
        })
    });
}

fn per_frame(c: &mut Criterion) {
    let mut sc = Scenario::new(SynthOptions { frames: 60, ..SynthOptions::default() }).unwrap();
    let frames: Vec<Frame> = (0..60)
        .map(|k| {
            let mut f = Frame::default();
            sc.render(k, &mut f.image).unwrap();
            f.index = k;
            f.time_s = k as f64 / 25.0;
            f
        })
        .collect();
    let t0 = sc.truth()[0];
    let init = BBox::new(t0.box_x, t0.box_y, t0.box_w, t0.box_h);
    c.bench_function("Tracker::process per frame (480x270, ego-motion + detection + filter)", |b| {
        let mut tracker =
            Tracker::new(Config::default(), TrackerOptions { fps: 25.0, init_box: Some(init), compare: false })
                .unwrap();
        let mut k = 0;
        b.iter(|| {
            if k == frames.len() {
                tracker =
                    Tracker::new(Config::default(), TrackerOptions { fps: 25.0, init_box: Some(init), compare: false })
                        .unwrap();
                k = 0;
            }
            black_box(tracker.process(&frames[k]).unwrap());
            k += 1;
        })
    });
}

criterion_group!(benches, steps, per_frame);
criterion_main!(benches);
