//! The anchor's coarse pose look (`AnchorPoses::search`): twelve 16 × 10 templates on one
//! 160 × 90 shrunk window, as `vision::ncc::Ncc` matches them (the window transformed once, two
//! templates per transform pair) against one `imgproc::match_template` per template, as before.
//! The ratio of the two is what matters (this machine is shared).

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use ellitrack::vision::ncc::Ncc;
use opencv::core::{Mat, CV_32F};
use opencv::prelude::*;

/// An f32 grey image with texture (a seeded xorshift plus two gradients).
fn image(w: i32, h: i32, seed: u64) -> Mat {
    let mut s = seed | 1;
    let mut m = Mat::new_rows_cols_with_default(h, w, CV_32F, 0.0.into()).unwrap();
    for y in 0..h {
        for x in 0..w {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            *m.at_2d_mut::<f32>(y, x).unwrap() = (s % 128) as f32 + (x * 2 + y) as f32 % 128.0;
        }
    }
    m
}

fn coarse_look(c: &mut Criterion) {
    let window = image(160, 90, 7);
    let templates: Vec<Mat> = (0..12).map(|k| image(16, 10, 100 + k)).collect();
    let mut g = c.benchmark_group("pose search, 12 templates 16x10 on a 160x90 window");
    g.bench_function("Ncc (one spectrum, two templates per transform pair)", |b| {
        let mut ncc = Ncc::default();
        let (mut ra, mut rb) = (Mat::default(), Mat::default());
        b.iter(|| {
            ncc.set_image(&window).unwrap();
            for pair in templates.chunks(2) {
                ncc.match_two(&pair[0], &mut ra, pair.get(1).map(|t| (t, &mut rb))).unwrap();
                black_box((&ra, &rb));
            }
        })
    });
    g.bench_function("imgproc::match_template per template", |b| {
        let mut r = Mat::default();
        b.iter(|| {
            for t in &templates {
                opencv::imgproc::match_template(
                    &window,
                    t,
                    &mut r,
                    opencv::imgproc::TM_CCOEFF_NORMED,
                    &opencv::core::no_array(),
                )
                .unwrap();
                black_box(&r);
            }
        })
    });
    g.finish();
}

criterion_group!(benches, coarse_look);
criterion_main!(benches);
