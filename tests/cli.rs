//! CLI tests: exit codes, error text, and the files each command leaves.

use crate::util::{count_frames, csv_rows, ellitrack, small_clip, still_clip};
use predicates::prelude::*;

#[test]
fn demo_writes_clip_csv_and_report() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let assert = ellitrack().args(["demo", "--no-progress", "--out"]).arg(&out).assert().success();
    let stdout = String::from_utf8_lossy(&assert.get_output().stdout).to_string();
    assert!(stdout.contains("true centre in ellipse"), "{stdout}");
    let rows = csv_rows(&out.join("estimates.csv"));
    let input_frames = count_frames(&out.join("input.mp4"));
    assert_eq!(rows.len(), input_frames, "one CSV row per input frame");
    assert_eq!(count_frames(&out.join("annotated.mp4")), input_frames, "one output frame per input frame");
    assert!(out.join("report.txt").is_file() && out.join("summary.json").is_file());
    // Nothing temporary is left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".partial"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn track_csv_has_the_contract_header_and_a_row_per_frame() {
    let dir = tempfile::tempdir().unwrap();
    small_clip(dir.path(), 40, 3);
    let gt = std::fs::read_to_string(dir.path().join("groundtruth_rect.txt")).unwrap();
    let first = gt.lines().next().unwrap();
    let csv = dir.path().join("est.csv");
    let clip = dir.path().join("out.avi");
    let frames = dir.path().join("frames");
    ellitrack()
        .arg("track")
        .arg(dir.path().join("clip.avi"))
        .args(["--init-box", first, "--no-progress", "-q", "--csv"])
        .arg(&csv)
        .arg("-o")
        .arg(&clip)
        .arg("--frames-dir")
        .arg(&frames)
        .assert()
        .success();
    let text = std::fs::read_to_string(&csv).unwrap();
    // exactly DESIGN.md §6's header
    assert_eq!(
        text.lines().next().unwrap(),
        "frame,time_s,status,det_x,det_y,det_w,det_h,est_x,est_y,est_vx,est_vy,box_x,box_y,box_w,box_h,ell_cx,ell_cy,ell_sxx,ell_sxy,ell_syy"
    );
    let rows = csv_rows(&csv);
    assert_eq!(rows.len(), 40);
    assert_eq!(&rows[0][0], "1");
    assert_eq!(&rows[0][2], "init");
    assert_eq!(count_frames(&clip), 40);
    assert_eq!(std::fs::read_dir(&frames).unwrap().count(), 40);
    assert!(frames.join("frame_000040.png").is_file());
}

#[test]
fn missing_input_is_one_clear_line_and_a_failure() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("est.csv");
    let a = ellitrack().args(["track", "no/such/clip.mp4", "--csv"]).arg(&csv).assert().failure();
    let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
    assert!(err.contains("no/such/clip.mp4") && err.contains("no such file"), "{err}");
    assert!(err.lines().count() <= 2, "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!csv.exists(), "no output may be left for a failed run");
}

#[test]
fn a_text_file_named_mp4_is_rejected_without_output() {
    let dir = tempfile::tempdir().unwrap();
    let fake = dir.path().join("fake.mp4");
    std::fs::write(&fake, "this is not a video\n").unwrap();
    let csv = dir.path().join("est.csv");
    ellitrack()
        .arg("track")
        .arg(&fake)
        .arg("--csv")
        .arg(&csv)
        .assert()
        .failure()
        .stderr(predicate::str::contains("fake.mp4"))
        .stderr(predicate::str::contains("panicked").not());
    assert!(!csv.exists());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "only the input remains");
}

#[test]
fn init_box_outside_the_frame_fails_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    small_clip(dir.path(), 5, 4);
    let csv = dir.path().join("est.csv");
    ellitrack()
        .arg("track")
        .arg(dir.path().join("clip.avi"))
        .args(["--init-box", "470,100,50,20", "--csv"])
        .arg(&csv)
        .assert()
        .failure()
        .stderr(predicate::str::contains("outside"));
    assert!(!csv.exists());
    ellitrack()
        .arg("track")
        .arg(dir.path().join("clip.avi"))
        .args(["--init-box", "1,2,three,4"])
        .assert()
        .failure()
        .stderr(predicate::str::contains("three"));
    // Overhanging by 1 px: clipped to the frame, said so, and tracked from the clipped box.
    ellitrack()
        .arg("track")
        .arg(dir.path().join("clip.avi"))
        .args(["--init-box", "-1,100,50,20", "--csv"])
        .arg(&csv)
        .assert()
        .success()
        .stderr(predicate::str::contains("clipped to 0,100,49,20"));
    let rows = csv_rows(&csv);
    assert_eq!((&rows[0][3], &rows[0][5]), ("0.00", "49.00"), "det_x, det_w of the seed");
    // A negative number is a value, not an unknown flag.
    ellitrack()
        .arg("track")
        .arg(dir.path().join("clip.avi"))
        .args(["--fps", "-5"])
        .assert()
        .failure()
        .stderr(predicate::str::contains("--fps must be a positive number, got -5"));
}

#[test]
fn bad_config_names_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("c.toml");
    std::fs::write(&cfg, "[filter]\nsigma_px = -2\n").unwrap();
    ellitrack()
        .args(["config", "--check"])
        .arg(&cfg)
        .assert()
        .failure()
        .stderr(predicate::str::contains("filter.sigma_px"));
    ellitrack().args(["config", "--print-default"]).assert().success().stdout(predicate::str::contains("sigma_px"));
}

#[test]
fn frame_folder_and_printf_pattern_inputs() {
    let dir = tempfile::tempdir().unwrap();
    small_clip(dir.path(), 12, 6);
    // Export the first frames as PNGs through the CLI, then read them back as a folder and a pattern.
    let frames = dir.path().join("img");
    ellitrack()
        .arg("track")
        .arg(dir.path().join("clip.avi"))
        .arg("--frames-dir")
        .arg(&frames)
        .args(["-q", "--init-box", "200,140,56,26"])
        .assert()
        .success();
    let csv = dir.path().join("a.csv");
    ellitrack().arg("track").arg(&frames).arg("--csv").arg(&csv).args(["-q", "--fps", "25"]).assert().success();
    assert_eq!(csv_rows(&csv).len(), 12);
    let pattern = format!("{}/frame_%06d.png", frames.display());
    let csv2 = dir.path().join("b.csv");
    ellitrack().args(["track", &pattern, "-q", "--csv"]).arg(&csv2).assert().success();
    assert_eq!(csv_rows(&csv2).len(), 12);
}

/// `filter` on a bounded-noise sequence: one output row per input row, the contract's header,
/// and the true state inside the output ellipsoid at every step.
#[test]
fn filter_command_contains_the_truth_at_every_step() {
    use nalgebra::{Matrix2, Vector2};
    use rand::{Rng, SeedableRng};
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("model.toml");
    std::fs::write(
        &model,
        "a = [[1.0, 0.1], [0.0, 1.0]]\nc = [[1.0, 0.0]]\nprocess_shape = [[0.0004, 0.0], [0.0, 0.04]]\n\
         sigma = [0.3]\ninit_centre = [0.0, 0.0]\ninit_shape = [[9.0, 0.0], [0.0, 9.0]]\n",
    )
    .unwrap();
    let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let a = Matrix2::new(1.0, 0.1, 0.0, 1.0);
    let mut x = Vector2::new(1.0, -0.5);
    let mut truth = Vec::new();
    let mut meas = String::from("k,y0\n");
    for k in 0..300 {
        if k > 0 {
            // process noise on its ellipse's boundary: E(0, diag(0.02², 0.2²))
            let t: f64 = r.gen_range(0.0..std::f64::consts::TAU);
            x = a * x + Vector2::new(0.02 * t.cos(), 0.2 * t.sin());
        }
        truth.push(x);
        if k % 17 == 5 {
            meas += &format!("{k},\n");
        } else {
            meas += &format!("{k},{}\n", x[0] + if r.gen_bool(0.5) { 0.3 } else { -0.3 });
        }
    }
    let meas_path = dir.path().join("meas.csv");
    std::fs::write(&meas_path, meas).unwrap();
    let out = dir.path().join("out.csv");
    ellitrack().arg("filter").arg(&meas_path).arg("--model").arg(&model).arg("-o").arg(&out).assert().success();
    let text = std::fs::read_to_string(&out).unwrap();
    assert_eq!(text.lines().next().unwrap(), "k,status,x0,x1,p00,p01,p11");
    let rows = csv_rows(&out);
    assert_eq!(rows.len(), 300);
    for (k, row) in rows.iter().enumerate() {
        let v = |i: usize| row[i].parse::<f64>().unwrap();
        let c = Vector2::new(v(2), v(3));
        let p = Matrix2::new(v(4), v(5), v(5), v(6));
        let d = truth[k] - c;
        let m = d.dot(&(p.try_inverse().unwrap() * d));
        assert!(m <= 1.0, "step {k}: truth outside the set ({m})");
        assert_eq!(&row[1], if k % 17 == 5 { "coast" } else { "update" });
    }
}

#[test]
fn filter_command_rejects_bad_measurements_by_line() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("model.toml");
    std::fs::write(
        &model,
        "a = [[1.0]]\nc = [[1.0]]\nprocess_shape = [[0.1]]\nsigma = [1.0]\ninit_centre = [0.0]\ninit_shape = [[4.0]]\n",
    )
    .unwrap();
    let meas = dir.path().join("meas.csv");
    std::fs::write(&meas, "k,y0\n0,1.0\n1,NaN\n").unwrap();
    let out = dir.path().join("out.csv");
    ellitrack()
        .arg("filter")
        .arg(&meas)
        .arg("--model")
        .arg(&model)
        .arg("-o")
        .arg(&out)
        .assert()
        .failure()
        .stderr(predicate::str::contains("line 3"));
    assert!(!out.exists());
    std::fs::write(&meas, "k,y0,y1\n0,1.0,2.0\n").unwrap();
    ellitrack()
        .arg("filter")
        .arg(&meas)
        .arg("--model")
        .arg(&model)
        .assert()
        .failure()
        .stderr(predicate::str::contains("header"));
}

#[test]
fn simulate_shows_the_paper_recursion_failing_and_ours_holding() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sim");
    ellitrack().args(["simulate", "--out"]).arg(&out).assert().success();
    let summary = std::fs::read_to_string(out.join("summary.txt")).unwrap();
    let share = |name: &str| -> f64 {
        let line = summary.lines().find(|l| l.starts_with(name)).unwrap_or_else(|| panic!("{name} missing: {summary}"));
        let after = line.split("truth inside").nth(1).unwrap();
        after.trim().split('%').next().unwrap().trim().parse().unwrap()
    };
    assert_eq!(share("set-membership"), 100.0, "{summary}");
    assert!(share("paper's recursion") < 50.0, "{summary}");
    for png in ["trajectories.png", "errors.png"] {
        let img = image::open(out.join(png)).unwrap();
        assert!(img.width() > 500 && img.height() > 500);
    }
    assert_eq!(csv_rows(&out.join("simulate.csv")).len(), 200);
}

/// The annotated PNG frames show the red rectangle on the CSV's box and the cyan ellipse on the
/// CSV's ellipse: picture and numbers agree (sampled border points, ≥ 95% each; ellipse points
/// under the rectangle's outline, drawn over it, are not sampled).
#[test]
fn annotated_frames_agree_with_the_csv() {
    use nalgebra::{Matrix2, Vector2};
    let dir = tempfile::tempdir().unwrap();
    small_clip(dir.path(), 30, 8);
    let first =
        std::fs::read_to_string(dir.path().join("groundtruth_rect.txt")).unwrap().lines().next().unwrap().to_string();
    let csv = dir.path().join("est.csv");
    let frames = dir.path().join("png");
    ellitrack()
        .arg("track")
        .arg(dir.path().join("clip.avi"))
        .args(["--init-box", &first, "-q", "--csv"])
        .arg(&csv)
        .arg("--frames-dir")
        .arg(&frames)
        .assert()
        .success();
    let (mut box_ok, mut box_n, mut ell_ok, mut ell_n) = (0, 0, 0, 0);
    for row in csv_rows(&csv).iter().step_by(3) {
        let f = |i: usize| row[i].parse::<f64>().unwrap();
        let img = image::open(frames.join(format!("frame_{:06}.png", f(0) as usize))).unwrap().to_rgb8();
        let at = |x: f64, y: f64| *img.get_pixel(x.round() as u32, y.round() as u32);
        let (bx, by, bw, bh) = (f(11), f(12), f(13), f(14));
        for k in 0..24 {
            let t = k as f64 / 24.0;
            let p = match k % 4 {
                0 => (bx + t * bw, by),
                1 => (bx + t * bw, by + bh),
                2 => (bx, by + t * bh),
                _ => (bx + bw, by + t * bh),
            };
            let c = at(p.0, p.1);
            box_n += 1;
            box_ok += (c[0] > 170 && c[1] < 100 && c[2] < 100) as usize; // red, in RGB
        }
        let e = ellitrack::geometry::Ellipse2 {
            centre: Vector2::new(f(15), f(16)),
            shape: Matrix2::new(f(17), f(18), f(18), f(19)),
        };
        // The rectangle is drawn over the ellipse: a boundary point within its line's reach of
        // the rectangle's outline (where a widened ellipse crosses the box) is not sampled.
        let near_outline = |x: f64, y: f64| {
            let inside_band = |v: f64, lo: f64, hi: f64| v >= lo - 3.0 && v <= hi + 3.0;
            let on_side = |v: f64, edge: f64| (v - edge).abs() <= 3.0;
            (inside_band(y, by, by + bh) && (on_side(x, bx) || on_side(x, bx + bw)))
                || (inside_band(x, bx, bx + bw) && (on_side(y, by) || on_side(y, by + bh)))
        };
        for k in 0..24 {
            let p = e.boundary_point(k as f64 / 24.0 * std::f64::consts::TAU);
            if near_outline(p.x, p.y) {
                continue;
            }
            let c = at(p.x, p.y);
            ell_n += 1;
            ell_ok += (c[2] > 150 && c[1] > 150 && c[0] < 120) as usize; // cyan, in RGB
        }
    }
    assert!(box_ok as f64 >= 0.95 * box_n as f64, "box: {box_ok}/{box_n} border points red");
    assert!(ell_ok as f64 >= 0.95 * ell_n as f64, "ellipse: {ell_ok}/{ell_n} boundary points cyan");
}

/// A folder of frames named 1.png … 12.png is read in natural order (2 before 10): tracking it
/// gives the same rows as tracking the clip the frames came from.
#[test]
fn frame_folder_is_read_in_natural_order() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    small_clip(d, 12, 6);
    let boxarg = ["--init-box", "200,140,56,26", "--fps", "25", "-q"];
    let plain = d.join("plain");
    std::fs::create_dir(&plain).unwrap();
    // The clip's own frames, unpadded names.
    let mut cap =
        opencv::videoio::VideoCapture::from_file(d.join("clip.avi").to_str().unwrap(), opencv::videoio::CAP_ANY)
            .unwrap();
    let mut m = opencv::core::Mat::default();
    let mut k = 0;
    while opencv::prelude::VideoCaptureTrait::read(&mut cap, &mut m).unwrap()
        && !opencv::prelude::MatTraitConst::empty(&m)
    {
        k += 1;
        let p = plain.join(format!("{k}.png"));
        opencv::imgcodecs::imwrite(p.to_str().unwrap(), &m, &opencv::core::Vector::new()).unwrap();
    }
    assert_eq!(k, 12);
    let (a, b) = (d.join("a.csv"), d.join("b.csv"));
    ellitrack().arg("track").arg(d.join("clip.avi")).arg("--csv").arg(&a).args(boxarg).assert().success();
    ellitrack().arg("track").arg(&plain).arg("--csv").arg(&b).args(boxarg).assert().success();
    let (ra, rb) = (csv_rows(&a), csv_rows(&b));
    assert_eq!(ra.len(), rb.len());
    for (x, y) in ra.iter().zip(&rb) {
        // status, detection and estimate columns (time_s is the same too at the same --fps)
        assert_eq!(
            x.iter().skip(2).take(9).collect::<Vec<_>>(),
            y.iter().skip(2).take(9).collect::<Vec<_>>(),
            "frame {}",
            &x[0]
        );
    }
}

/// A container with two video streams: the run says so and which one it reads, and that is the
/// one decoded (the fixtures' stream 0 is dark grey, stream 1 bright; `tests/data/make_streams.py`
/// made them with PyAV). A one-stream file says nothing.
#[test]
fn a_second_video_stream_is_named() {
    use opencv::prelude::*;
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    for ext in ["mkv", "mp4", "avi"] {
        let clip = data.join(format!("two_streams.{ext}"));
        let out = ellitrack().arg("track").arg(&clip).args(["--fps", "10"]).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert!(out.status.success(), "{ext}: {err}");
        assert!(err.contains("holds 2 video streams; reading the first"), "{ext}: {err}");
        let mut cap =
            opencv::videoio::VideoCapture::from_file(clip.to_str().unwrap(), opencv::videoio::CAP_ANY).unwrap();
        let mut m = opencv::core::Mat::default();
        assert!(cap.read(&mut m).unwrap());
        let p = *m.at_2d::<opencv::core::Vec3b>(20, 30).unwrap();
        assert!(p[0] < 80, "{ext}: the first stream is the dark one, read {p:?}");
    }
    let out = ellitrack().arg("track").arg(data.join("one_stream.mp4")).args(["--fps", "10"]).output().unwrap();
    assert!(!String::from_utf8_lossy(&out.stderr).contains("video streams"));
}

/// A variable-frame-rate clip (`tests/data/vfr.mp4`: 10 fps for 10 frames, then 5 fps): each
/// row's `time_s` is the frame's own time; `--fps` asks for index ÷ fps instead.
#[test]
fn variable_frame_rate_times_are_the_frames_own() {
    let dir = tempfile::tempdir().unwrap();
    let clip = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/vfr.mp4");
    let (a, b) = (dir.path().join("a.csv"), dir.path().join("b.csv"));
    ellitrack().arg("track").arg(&clip).arg("--csv").arg(&a).arg("-q").assert().success();
    ellitrack().arg("track").arg(&clip).arg("--csv").arg(&b).args(["-q", "--fps", "10"]).assert().success();
    let t = |p: &std::path::Path, k: usize| csv_rows(p)[k][1].parse::<f64>().unwrap();
    assert_eq!((t(&a, 1), t(&a, 10), t(&a, 29)), (0.1, 1.1, 4.9), "0.1 s apart for 10 frames, then 0.2 s");
    assert_eq!(t(&b, 29), 2.9);
}

/// `track --help` points to what users have: the README's CSV section and the statuses.
#[test]
fn track_help_points_to_the_readme() {
    let out = ellitrack().args(["track", "--help"]).output().unwrap();
    let help = String::from_utf8_lossy(&out.stdout);
    assert!(help.contains("README") && help.contains("uncertain") && !help.contains("DESIGN.md"), "{help}");
}

/// `--csv-extra` appends its columns after the contract's twenty, unchanged and in order; the
/// premise column names the check's outcome in its vocabulary. The first row (`init`) judged
/// nothing; a `verified` row's memory scored at least `verify_min_score` (0.5) at the detection,
/// with colours within `verify_max_colour_distance` (0.5) when known; a row naming `weak` or
/// `colour` has the figure that failed.
#[test]
fn csv_extra_reports_the_premise_check_after_the_contract_columns() {
    let dir = tempfile::tempdir().unwrap();
    small_clip(dir.path(), 40, 3);
    let gt = std::fs::read_to_string(dir.path().join("groundtruth_rect.txt")).unwrap();
    let csv = dir.path().join("est.csv");
    let summary = dir.path().join("summary.json");
    ellitrack()
        .arg("track")
        .arg(dir.path().join("clip.avi"))
        .args(["--init-box", gt.lines().next().unwrap(), "--no-progress", "-q", "--csv-extra", "--csv"])
        .arg(&csv)
        .arg("--summary-json")
        .arg(&summary)
        .assert()
        .success();
    // The summary sums the camera columns up: every frame measured by the fine stage, its own
    // bound under the stated 0.5 px on each (the synthetic pan moves the background alike).
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    let cam = &s["camera"];
    assert_eq!((cam["fine"].as_u64(), cam["coarse"].as_u64(), cam["held"].as_u64()), (Some(40), Some(0), Some(0)));
    assert_eq!(cam["fine_above_stated"].as_u64(), Some(0), "{cam}");
    assert!(cam["bound_max_px"].as_f64().is_some_and(|b| (0.0..0.5).contains(&b)), "{cam}");
    let mut reader = csv::Reader::from_path(&csv).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(str::to_string).collect();
    assert_eq!(header[..20], ellitrack::io::sinks::CSV_HEADER.map(String::from)[..], "the contract's columns first");
    let extra = [
        "det_score",
        "cam_dx",
        "cam_dy",
        "cam_roll_deg",
        "premise",
        "mem_score",
        "mem_score_at",
        "mem_dx",
        "mem_dy",
        "colour_dist",
        "strip_x",
        "strip_y",
        "size_doubt",
        "anchor_dx",
        "anchor_dy",
        "cam_stage",
        "cam_bound_px",
        "anchor_score",
        "anchor_score_at",
        "anchor_peak_dx",
        "anchor_peak_dy",
        "motion_peak",
        "motion_at",
        "motion_floor",
        "motion_dx",
        "motion_dy",
        "strip_across",
        "colour_beside",
    ];
    assert_eq!(header[20..], extra.map(String::from)[..]);
    let rows = csv_rows(&csv);
    assert_eq!(rows.len(), 40);
    assert_eq!((&rows[0][2], &rows[0][24]), ("init", ""), "a start judges nothing");
    assert_eq!(&rows[0][32], "1.0000", "a start is the size doubt's reference");
    let words = ellitrack::batch::report::PREMISE;
    let num = |s: &str| s.parse::<f64>().ok();
    let (mut verified, mut anchored, mut moving_at) = (0, 0, 0);
    for r in &rows[1..] {
        let premise = &r[24];
        assert!(premise.is_empty() || premise.split('+').all(|w| words.contains(&w)), "{premise}");
        let (at, colour, beside) = (num(&r[26]), num(&r[29]), num(&r[47]));
        // The boxes beside are measured only past the bar (0.5), and a box past it agrees only
        // when nearer the first frame's colours than every box beside it by 0.05.
        assert!(beside.is_none() || colour.is_some_and(|c| c > 0.5), "{r:?}");
        assert!(beside.is_none_or(|m| (-1.0..=1.0).contains(&m)), "{r:?}");
        let beside_agrees = beside.is_some_and(|m| m >= 0.05);
        if premise == "verified" {
            verified += 1;
            assert!(at.is_some_and(|a| a >= 0.5) && (colour.is_none_or(|c| c <= 0.5) || beside_agrees), "{r:?}");
        }
        if premise.split('+').any(|w| w == "weak") {
            assert!(at.is_none_or(|a| a < 0.5), "{r:?}");
        }
        if premise.split('+').any(|w| w == "colour") {
            assert!(colour.is_some_and(|c| c > 0.5) && !beside_agrees, "{r:?}");
        }
        // The update's strips, on update rows only, at least σ's floor (sigma_px = 1).
        let strip = (num(&r[30]), num(&r[31]));
        match &r[2] {
            "update" => assert!(strip.0.is_some_and(|x| x >= 1.0) && strip.1.is_some_and(|y| y >= 1.0), "{r:?}"),
            _ => assert_eq!(strip, (None, None), "{r:?}"),
        }
        // The camera motion's stage: the synthetic pan's textured background is always measured
        // by the fine stage (the first frame has nothing to measure).
        assert_eq!(&r[35], "fine", "{r:?}");
        // Its own bound: the pan moves the whole synthetic background alike, so the patches
        // agree to well under the stated 0.5 px.
        assert!(num(&r[36]).is_some_and(|b| (0.0..0.5).contains(&b)), "{r:?}");
        // The anchor's own match, on judged rows only: NCC scores, its best in the window at
        // least its score at the detection (which lies in the window), its peak within the
        // window (verify_search_sigmas = 3 times σ = 1 + 0.12 × the side, with half a pixel for
        // the box's change over the frame).
        let anchor = [37, 38, 39, 40].map(|i| num(&r[i]));
        if premise.is_empty() {
            assert_eq!(anchor, [None; 4], "{r:?}");
        }
        if let [Some(best), Some(at), Some(dx), Some(dy)] = anchor {
            assert!((-1.0..=1.0).contains(&best) && (-1.0..=1.0).contains(&at), "{r:?}");
            assert!(best >= at - 1e-3, "{r:?}");
            let half = |side: &str| 3.0 * (1.0 + 0.12 * num(side).unwrap()) + 0.5;
            assert!(dx.abs() <= half(&r[13]) && dy.abs() <= half(&r[14]), "{r:?}");
            anchored += 1;
        }
        // What moves on the compensated frames, on judged rows only (every verified one): the
        // floor at least one grey level, the peak (over an area holding the detection) at least
        // the detection's own average, and within a box and a half of it (plus the half pixel).
        let motion = [41, 42, 43, 44, 45].map(|i| num(&r[i]));
        if premise.is_empty() {
            assert_eq!(motion, [None; 5], "{r:?}");
        }
        if premise == "verified" {
            assert!(motion.iter().all(Option::is_some), "{r:?}");
        }
        if let [Some(peak), Some(at), Some(floor), Some(dx), Some(dy)] = motion {
            assert!(floor >= 1.0 && peak >= at - 1e-3 && at >= 0.0, "{r:?}");
            let reach = |side: &str| 1.5 * num(side).unwrap() + 0.5;
            assert!(dx.abs() <= reach(&r[5]) && dy.abs() <= reach(&r[6]), "{r:?}");
            if premise.split('+').any(|w| w == "motion") {
                assert!(peak >= 3.0 * floor - 1e-3 && at <= 0.5 * peak + 1e-3, "{r:?}");
            }
            moving_at += usize::from(at >= 0.5 * peak);
        }
        // The strip across the travel, on update rows only, narrower than the strips reach
        // across any direction (their box's half-diagonal) and at least σ's floor.
        if let Some(across) = num(&r[46]) {
            assert_eq!(&r[2], "update", "{r:?}");
            let (x, y) = (num(&r[30]).unwrap(), num(&r[31]).unwrap());
            assert!(across >= 1.0 && across < x.hypot(y), "{r:?}");
        }
        // The size doubt, a positive ratio on every frame with a track, none without one.
        match &r[2] {
            "lost" => assert_eq!(&r[32], "", "{r:?}"),
            _ => assert!(num(&r[32]).is_some_and(|d| d > 0.0 && d.is_finite()), "{r:?}"),
        }
    }
    assert!(verified > 20, "the synthetic vehicle is verified on most frames: {verified} of 39");
    // On this clip the anchor matches in the window at every verified detection.
    assert!(anchored >= verified, "anchor figures on {anchored} rows, {verified} verified");
    // The synthetic vehicle drives against the panned background: what moves is where it is.
    assert!(moving_at >= verified, "the motion at the detection on {moving_at} rows, {verified} verified");
}

/// Other benchmarks' ground truth, through the commands: the first box given as a VOT polygon
/// (the box's four corners) starts the same track as X,Y,W,H (the same CSV, byte for byte), and
/// `eval` scores it alike against the ground truth written as OTB, VOT or TLP rows (the same
/// boxes: the same JSON).
#[test]
fn vot_and_tlp_ground_truth_read_as_otb() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    small_clip(d, 30, 4);
    let gt = std::fs::read_to_string(d.join("groundtruth_rect.txt")).unwrap();
    let boxes: Vec<Vec<f64>> =
        gt.lines().map(|l| l.split(',').map(|v| v.trim().parse::<f64>().unwrap()).collect()).collect();
    let corners = |b: &[f64]| {
        let (x0, y0, x1, y1) = (b[0], b[1], b[0] + b[2], b[1] + b[3]);
        format!("{x0},{y0},{x1},{y0},{x1},{y1},{x0},{y1}")
    };
    let vot: String = boxes.iter().map(|b| corners(b) + "\n").collect();
    let tlp: String =
        boxes.iter().enumerate().map(|(k, b)| format!("{},{},{},{},{},0\n", k + 1, b[0], b[1], b[2], b[3])).collect();
    std::fs::write(d.join("vot.txt"), vot).unwrap();
    std::fs::write(d.join("tlp.txt"), tlp).unwrap();
    let track = |init: &str, csv: &str| {
        ellitrack()
            .current_dir(d)
            .args(["track", "clip.avi", "--no-progress", "-q", "--init-box", init, "--csv", csv])
            .assert()
            .success();
        std::fs::read(d.join(csv)).unwrap()
    };
    let first = gt.lines().next().unwrap();
    assert_eq!(track(first, "a.csv"), track(&corners(&boxes[0]), "b.csv"), "a polygon's box starts the same track");
    let eval = |gt: &str| -> serde_json::Value {
        let out = ellitrack().current_dir(d).args(["eval", "--json", "--gt", gt, "--est", "a.csv"]).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice(&out.stdout).unwrap()
    };
    // The same scores; a polygon's corners (x + w) round in the last bit, so numbers to 1e-9.
    fn same(a: &serde_json::Value, b: &serde_json::Value) -> bool {
        use serde_json::Value::*;
        match (a, b) {
            (Number(x), Number(y)) => (x.as_f64().unwrap() - y.as_f64().unwrap()).abs() <= 1e-9,
            (Object(x), Object(y)) => x.len() == y.len() && x.iter().all(|(k, v)| y.get(k).is_some_and(|w| same(v, w))),
            (Array(x), Array(y)) => x.len() == y.len() && x.iter().zip(y).all(|(v, w)| same(v, w)),
            _ => a == b,
        }
    }
    let otb = eval("groundtruth_rect.txt");
    assert!(otb["success_auc"].as_f64().unwrap() > 0.5, "{otb}");
    assert!(same(&otb, &eval("vot.txt")), "{otb}");
    assert_eq!(otb, eval("tlp.txt"), "TLP's boxes are OTB's, bit for bit");
    // A lost row is left out of the score as OTB's nan row is.
    let lost = std::fs::read_to_string(d.join("tlp.txt")).unwrap().replacen(",0\n", ",1\n", 1);
    std::fs::write(d.join("tlp_lost.txt"), lost).unwrap();
    let nan = gt.replacen(first, "nan,nan,nan,nan", 1);
    std::fs::write(d.join("nan.txt"), nan).unwrap();
    let (tlp_lost, nan) = (eval("tlp_lost.txt"), eval("nan.txt"));
    assert_eq!(tlp_lost, nan);
    assert_ne!(tlp_lost, otb, "one frame fewer scored");
}

/// `[world] homography`: the CSV ends with the world columns, and on a still camera (scene =
/// image) with 5 cm a pixel and a shift, they are the image columns mapped by hand: the centre
/// 0.05·x + 2, 0.05·y − 1 (the position set's centre, est_* being the filter's), the shape
/// 0.05² × the ellipse's, the velocity 0.05 × the scene velocity. A homography that flattens the
/// plane is refused naming the key.
#[test]
fn world_columns_on_the_ground_plane() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    still_clip(d, 30, 6);
    std::fs::write(d.join("world.toml"), "[world]\nhomography = [0.05, 0, 2, 0, 0.05, -1, 0, 0, 1]\n").unwrap();
    let gt = std::fs::read_to_string(d.join("groundtruth_rect.txt")).unwrap();
    ellitrack()
        .current_dir(d)
        .args(["track", "clip.avi", "--no-progress", "-q", "--config", "world.toml", "--csv", "w.csv", "--csv-extra"])
        .args(["--init-box", gt.lines().next().unwrap()])
        .assert()
        .success();
    let text = std::fs::read_to_string(d.join("w.csv")).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let world = ["world_x", "world_y", "world_vx", "world_vy", "world_sxx", "world_sxy", "world_syy"];
    assert_eq!(&header[header.len() - 7..], &world, "the world columns come last");
    assert_eq!(header[20], "det_score", "after the contract's and the extra columns");
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let mut checked = 0;
    // The camera's measured motion (a still camera's is a tenth of a pixel or so, and not turned:
    // cam_roll_deg 0), summed: scene = image − its sum; each cam_d is rounded to 0.0005 px.
    let (mut sx, mut sy) = (0.0, 0.0);
    for (k, row) in csv_rows(&d.join("w.csv")).iter().enumerate() {
        let v = |n: &str| row[col(n)].parse::<f64>().unwrap();
        assert_eq!(v("cam_roll_deg"), 0.0, "{row:?}");
        (sx, sy) = (sx + v("cam_dx"), sy + v("cam_dy"));
        if row[col("ell_cx")].is_empty() {
            assert!(row[col("world_x")].is_empty());
            continue;
        }
        let tol = 0.05 * (0.0005 * (k + 1) as f64 + 0.001);
        assert!((v("world_x") - (0.05 * (v("ell_cx") - sx) + 2.0)).abs() < tol, "{row:?}");
        assert!((v("world_y") - (0.05 * (v("ell_cy") - sy) - 1.0)).abs() < tol, "{row:?}");
        for (w, i) in [("world_sxx", "ell_sxx"), ("world_sxy", "ell_sxy"), ("world_syy", "ell_syy")] {
            assert!(
                (v(w) - 0.0025 * v(i)).abs() <= 0.01 * 0.0025 * v("ell_sxx").max(v("ell_syy")) + 1e-6,
                "{w} {row:?}"
            );
        }
        assert!((v("world_vx") - 0.05 * v("est_vx")).abs() < 1e-3 + 0.01 * v("est_vx").abs(), "{row:?}");
        for w in world {
            assert!(v(w) != 0.0 || !row[col(w)].starts_with('-'), "a zero written unsigned: {row:?}");
        }
        checked += 1;
    }
    assert!(checked >= 25, "{checked} rows with an estimate");
    std::fs::write(d.join("flat.toml"), "[world]\nhomography = [1, 2, 3, 2, 4, 6, 0, 0, 1]\n").unwrap();
    ellitrack()
        .current_dir(d)
        .args(["config", "--check", "flat.toml"])
        .assert()
        .failure()
        .stderr(predicate::str::contains("world.homography").and(predicate::str::contains("invertible")));
}

/// `[output] lookahead_s`: the CSV ends with the look-ahead columns (after the world ones when
/// both are asked for). By hand, for the constant-velocity model on a still camera: the set's
/// centre is the state's carried on at its velocity (est + v·L), and it reaches at least
/// ½·a·L² each way (it must hold both extreme accelerations); and it holds where the car is L
/// later (ground truth, within 2 px) on at least 99% of the frames that vouch.
#[test]
fn lookahead_columns_hold_where_the_car_will_be() {
    use ellitrack::geometry::Ellipse2;
    use ellitrack::track::TrackStatus;
    use nalgebra::{Matrix2, Vector2};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let fps = still_clip(d, 90, 8).opts.fps;
    let ahead = 6;
    let horizon = ahead as f64 / fps;
    let cfg = format!("[output]\nlookahead_s = {horizon}\n[world]\nhomography = [1, 0, 0, 0, 1, 0, 0, 0, 1]\n");
    std::fs::write(d.join("ahead.toml"), cfg).unwrap();
    let gt = std::fs::read_to_string(d.join("groundtruth_rect.txt")).unwrap();
    let boxes: Vec<Vec<f64>> =
        gt.lines().map(|l| l.split(',').map(|v| v.trim().parse::<f64>().unwrap()).collect()).collect();
    ellitrack()
        .current_dir(d)
        .args(["track", "clip.avi", "--no-progress", "-q", "--config", "ahead.toml", "--csv", "a.csv"])
        .args(["--init-box", gt.lines().next().unwrap()])
        .assert()
        .success();
    let text = std::fs::read_to_string(d.join("a.csv")).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    assert_eq!(&header[header.len() - 5..], &["ahead_cx", "ahead_cy", "ahead_sxx", "ahead_sxy", "ahead_syy"]);
    assert_eq!(header[header.len() - 12], "world_x", "the world columns before them");
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let rows = csv_rows(&d.join("a.csv"));
    let reach = 0.5 * ellitrack::config::Config::default().filter.accel_bound_px_s2 * horizon * horizon;
    let (mut checked, mut held) = (0, 0);
    for (k, row) in rows.iter().enumerate() {
        let v = |n: &str| row[col(n)].parse::<f64>().unwrap();
        let vouches = TrackStatus::parse(&row[2]).expect("a status").vouches();
        if row[col("est_x")].is_empty() {
            assert!(row[col("ahead_cx")].is_empty());
            continue;
        }
        // A still camera moves the scene by a tenth of a pixel at most here.
        assert!((v("ahead_cx") - (v("est_x") + v("est_vx") * horizon)).abs() < 0.2, "{row:?}");
        assert!((v("ahead_cy") - (v("est_y") + v("est_vy") * horizon)).abs() < 0.2, "{row:?}");
        assert!(v("ahead_sxx").sqrt() >= reach && v("ahead_syy").sqrt() >= reach, "{row:?}");
        let Some(b) = boxes.get(k + ahead).filter(|_| vouches) else { continue };
        let set = Ellipse2 {
            centre: Vector2::new(v("ahead_cx"), v("ahead_cy")),
            shape: Matrix2::new(v("ahead_sxx"), v("ahead_sxy"), v("ahead_sxy"), v("ahead_syy")),
        };
        checked += 1;
        held += (set.radial_distance_outside(&Vector2::new(b[0] + b[2] / 2.0, b[1] + b[3] / 2.0)) <= 2.0) as usize;
    }
    assert!(checked >= 70, "{checked} rows checked");
    assert!(held as f64 >= 0.99 * checked as f64, "held {held} of {checked}");
}

/// Two vehicles at once through the binary: `synth --other` writes the second one's ground
/// truth, `track` with `--init-box` twice writes each vehicle's CSV (the second's with
/// `.target2`) and summary, one MOT file with ids 1 and 2 on every frame, and each CSV's sets
/// hold its own vehicle's true centre within 2 px on at least 99% of the rows that vouch; a
/// vehicle's copy of an output may not replace another output (refused before any work).
#[test]
fn two_vehicles_through_the_binary() {
    use nalgebra::{Matrix2, Vector2};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ellitrack()
        .args(["synth", "s", "--frames", "60", "--seed", "14", "--pan", "lag", "--other", "150,-30,75"])
        .current_dir(d)
        .assert()
        .success();
    let first = |f: &str| std::fs::read_to_string(d.join("s").join(f)).unwrap().lines().next().unwrap().to_string();
    let boxes = [first("groundtruth_rect.txt"), first("groundtruth_rect.vehicle2.txt")];
    ellitrack()
        .current_dir(d)
        .args(["track", "s/clip.avi", "--no-progress", "-q", "--csv", "est.csv", "--mot", "mot.txt"])
        .args(["--summary-json", "sum.json", "--init-box", &boxes[0], "--init-box", &boxes[1]])
        .assert()
        .success();
    for (csv, gt) in [("est.csv", "groundtruth_rect.txt"), ("est.target2.csv", "groundtruth_rect.vehicle2.txt")] {
        let truth = ellitrack::eval::read_groundtruth(&d.join("s").join(gt)).unwrap();
        let rows = csv_rows(&d.join(csv));
        assert_eq!(rows.len(), 60, "{csv}");
        let (mut vouched, mut held) = (0, 0);
        for (row, t) in rows.iter().zip(&truth) {
            if !ellitrack::track::TrackStatus::parse(&row[2]).is_some_and(|s| s.vouches()) {
                continue;
            }
            let f = |i: usize| row[i].parse::<f64>().unwrap();
            let e = ellitrack::geometry::Ellipse2 {
                centre: Vector2::new(f(15), f(16)),
                shape: Matrix2::new(f(17), f(18), f(18), f(19)),
            };
            let (cx, cy) = t.expect("a box on every frame").centre();
            vouched += 1;
            held += (e.radial_distance_outside(&Vector2::new(cx, cy)) <= 2.0) as usize;
        }
        assert!(vouched >= 50, "{csv}: {vouched} rows vouch");
        assert!(held as f64 >= 0.99 * vouched as f64, "{csv}: held {held} of {vouched}");
    }
    let mot = std::fs::read_to_string(d.join("mot.txt")).unwrap();
    for frame in 1..=60 {
        let ids: Vec<&str> = mot
            .lines()
            .filter(|l| l.split(',').next() == Some(&frame.to_string()))
            .map(|l| l.split(',').nth(1).unwrap())
            .collect();
        assert_eq!(ids, ["1", "2"], "frame {frame}");
    }
    assert!(d.join("sum.target2.json").is_file() && !d.join("mot.target2.txt").exists());
    let clash = ellitrack()
        .current_dir(d)
        .args(["track", "s/clip.avi", "--no-progress", "-q", "--csv", "a.csv", "--summary-json", "a.target2.csv"])
        .args(["--init-box", &boxes[0], "--init-box", &boxes[1]])
        .assert()
        .failure();
    let err = String::from_utf8_lossy(&clash.get_output().stderr).to_string();
    assert!(err.contains("a.target2.csv") && err.lines().count() == 1, "{err}");
    assert!(!d.join("a.csv").exists());
    // Standard output cannot hold two CSVs apart; a device takes both.
    let two = ["--init-box", &boxes[0], "--init-box", &boxes[1]];
    let out = ellitrack().current_dir(d).args(["track", "s/clip.avi", "-q", "--csv", "-"]).args(two).assert().failure();
    let err = String::from_utf8_lossy(&out.get_output().stderr).to_string();
    assert!(err.contains("--csv -") && err.lines().count() == 1, "{err}");
    // Into /dev/null (it takes both), succeeding; what it said.
    let to_null = |seeds: [&str; 4]| {
        let out =
            ellitrack().current_dir(d).args(["track", "s/clip.avi", "-q", "--csv", "/dev/null"]).args(seeds).assert();
        String::from_utf8_lossy(&out.success().get_output().stderr).to_string()
    };
    assert!(!to_null(two).contains("overlap"));
    // The same box twice is tracked, with a warning.
    let err = to_null(["--init-box", &boxes[0], "--init-box", &boxes[0]]);
    assert!(err.contains("vehicles 1 and 2 start on boxes that mostly overlap"), "{err}");
}
