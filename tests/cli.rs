//! CLI tests: exit codes, error text, and the files each command leaves.

use crate::util::{count_frames, csv_rows, ellitrack, small_clip};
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
    // DESIGN.md §6's columns first, in this order; extensions may follow.
    assert!(
        text.lines().next().unwrap().starts_with(
            "frame,time_s,status,det_x,det_y,det_w,det_h,est_x,est_y,est_vx,est_vy,box_x,box_y,box_w,box_h,ell_cx,ell_cy,ell_sxx,ell_sxy,ell_syy"
        ),
        "{}",
        text.lines().next().unwrap()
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
