//! Every bad input: one clear line (at most six lines of output), a non-zero exit, no panic, and
//! nothing at the output path.

use crate::util::{csv_rows, ellitrack, small_clip};
use std::path::Path;

/// Runs `args` (with `--csv OUT` and `-o CLIP` appended unless `outputs` is false) in `dir` and
/// checks the failure contract; returns stderr.
fn fails(dir: &Path, args: &[&str], must_mention: &str) -> String {
    let csv = dir.join("out.csv");
    let clip = dir.join("out.avi");
    let out = ellitrack().current_dir(dir).args(args).arg("--csv").arg(&csv).arg("-o").arg(&clip).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(!out.status.success(), "{args:?} succeeded: {stderr}");
    assert!(!stderr.contains("panicked") && !stderr.contains("RUST_BACKTRACE"), "{args:?}: {stderr}");
    assert!(stderr.lines().count() + stdout.lines().count() <= 6, "{args:?}: too long:\n{stderr}");
    assert!(stderr.contains(must_mention), "{args:?}: {stderr:?} does not mention {must_mention:?}");
    assert!(!csv.exists() && !clip.exists(), "{args:?}: an output was left");
    let partial: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".partial"))
        .collect();
    assert!(partial.is_empty(), "{args:?}: temporary files left: {partial:?}");
    stderr
}

#[test]
fn bad_inputs_fail_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    small_clip(d, 10, 2);
    let first = std::fs::read_to_string(d.join("groundtruth_rect.txt")).unwrap().lines().next().unwrap().to_string();
    std::fs::write(d.join("text.mp4"), "not a video at all\n").unwrap();
    std::fs::write(d.join("empty.mp4"), "").unwrap();
    std::fs::create_dir(d.join("noframes")).unwrap();
    std::fs::write(d.join("neg.toml"), "[filter]\naccel_bound_px_s2 = -5\n").unwrap();
    std::fs::write(d.join("zero.toml"), "[filter]\nsigma_px = 0\n").unwrap();
    std::fs::write(d.join("unknown.toml"), "[filter]\nsigma = 3\n").unwrap();
    std::fs::write(d.join("broken.toml"), "[filter\nsigma_px = 3\n").unwrap();
    std::fs::write(d.join("afile"), "x").unwrap();

    fails(d, &["track", "missing.mp4"], "missing.mp4");
    fails(d, &["track", "text.mp4"], "text.mp4");
    fails(d, &["track", "empty.mp4"], "empty");
    fails(d, &["track", "noframes"], "no image files");
    fails(d, &["track", "clip.avi", "--init-box", "10,20,30"], "four numbers");
    fails(d, &["track", "clip.avi", "--init-box", "460,200,50,40"], "outside");
    fails(d, &["track", "clip.avi", "--init-box", "10,20,-3,4"], "positive");
    fails(d, &["track", "clip.avi", "--config", "neg.toml", "--init-box", &first], "filter.accel_bound_px_s2");
    fails(d, &["track", "clip.avi", "--config", "zero.toml", "--init-box", &first], "filter.sigma_px");
    fails(d, &["track", "clip.avi", "--config", "unknown.toml"], "unknown field");
    fails(d, &["track", "clip.avi", "--config", "broken.toml"], "broken.toml");
    fails(d, &["track", "clip.avi", "--config", "nofile.toml"], "nofile.toml");
    fails(d, &["track", "clip.avi", "--filter", "bogus"], "bogus");
    fails(d, &["track", "camera:97"], "camera:97");
    fails(d, &["track", "clip.avi", "--fps", "0"], "--fps");
    // an output folder that cannot exist (its parent is a file; permissions do not stop root)
    let out = ellitrack().current_dir(d).args(["track", "clip.avi", "--csv", "afile/est.csv"]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("afile/est.csv"));
    let out = ellitrack().current_dir(d).args(["track", "clip.avi", "-o", "afile/out.mp4"]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("afile/out.mp4"));
}

#[test]
fn bad_measurement_files_fail_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("m.toml"),
        "a = [[1.0]]\nc = [[1.0]]\nprocess_shape = [[0.1]]\nsigma = [1.0]\ninit_centre = [0.0]\ninit_shape = [[4.0]]\n",
    )
    .unwrap();
    for (name, text, mention) in [
        ("nan.csv", "k,y0\n0,1\n1,NaN\n", "line 3"),
        ("cols.csv", "k\n0\n", "header"),
        ("count.csv", "k,y0\n0,1,2\n", "line 2"),
        ("order.csv", "k,y0\n3,1\n2,1\n", "increase"),
    ] {
        std::fs::write(d.join(name), text).unwrap();
        let out =
            ellitrack().current_dir(d).args(["filter", name, "--model", "m.toml", "-o", "out.csv"]).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert!(!out.status.success(), "{name}");
        assert!(err.contains(mention) && err.contains(name), "{name}: {err}");
        assert!(err.lines().count() <= 6 && !err.contains("panicked"), "{name}: {err}");
        assert!(!d.join("out.csv").exists());
    }
    std::fs::write(d.join("bad.toml"), "a = [[1.0, 0.0]]\nc = [[1.0]]\nprocess_shape = [[0.1]]\nsigma = [1.0]\ninit_centre = [0.0]\ninit_shape = [[4.0]]\n").unwrap();
    std::fs::write(d.join("ok.csv"), "k,y0\n0,1\n").unwrap();
    let out = ellitrack().current_dir(d).args(["filter", "ok.csv", "--model", "bad.toml"]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("bad.toml"));
}

/// A truncated video is processed as far as it decodes, with a warning, and the outputs are
/// complete for those frames.
#[test]
fn truncated_video_is_processed_as_far_as_it_decodes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    small_clip(d, 60, 3);
    let bytes = std::fs::read(d.join("clip.avi")).unwrap();
    std::fs::write(d.join("cut.avi"), &bytes[..bytes.len() * 2 / 3]).unwrap();
    let first = std::fs::read_to_string(d.join("groundtruth_rect.txt")).unwrap().lines().next().unwrap().to_string();
    let out = ellitrack()
        .current_dir(d)
        .args(["track", "cut.avi", "--init-box", &first, "--csv", "est.csv", "-o", "out.avi", "-q"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(out.status.success(), "{err}");
    assert!(err.contains("warning") && err.contains("cut.avi"), "{err}");
    let rows = csv_rows(&d.join("est.csv")).len();
    assert!((11..60).contains(&rows), "{rows} rows");
    assert_eq!(crate::util::count_frames(&d.join("out.avi")), rows);
}

/// Ctrl-C (SIGINT), SIGTERM and SIGHUP finish the current frame, close the clip so it plays,
/// write the CSV for the frames done, say so, and exit 128 + the signal (not 0).
#[test]
fn interrupt_closes_every_output_for_the_frames_done() {
    for (sig, code) in [(libc::SIGINT, 130), (libc::SIGTERM, 143), (libc::SIGHUP, 129)] {
        interrupted_run(sig, code);
    }
}

fn interrupted_run(sig: libc::c_int, code: i32) {
    use ellitrack::synth::{Scenario, SynthOptions};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut sc = Scenario::new(SynthOptions { frames: 400, seed: 9, ..SynthOptions::default() }).unwrap();
    sc.write_all(d, "clip.avi").unwrap();
    let first = std::fs::read_to_string(d.join("groundtruth_rect.txt")).unwrap().lines().next().unwrap().to_string();
    let bin = assert_cmd::cargo::cargo_bin("ellitrack");
    let child = std::process::Command::new(bin)
        .current_dir(d)
        .args([
            "track",
            "clip.avi",
            "--init-box",
            &first,
            "--csv",
            "est.csv",
            "-o",
            "out.avi",
            "--frames-dir",
            "png",
            "-q",
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // wait until it is well under way (PNG frames appear), then interrupt
    let start = std::time::Instant::now();
    while std::fs::read_dir(d.join("png")).map(|r| r.count()).unwrap_or(0) < 20 {
        assert!(start.elapsed().as_secs() < 60, "no progress");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // SAFETY: sending a signal to our own child process.
    let rc = unsafe { libc::kill(child.id() as libc::pid_t, sig) };
    assert_eq!(rc, 0);
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(code), "signal {sig}: {err}");
    assert!(err.contains("interrupted at frame"), "{err}");
    let partial: Vec<_> = std::fs::read_dir(d)
        .unwrap()
        .chain(std::fs::read_dir(d.join("png")).unwrap())
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".partial"))
        .collect();
    assert!(partial.is_empty(), "signal {sig}: temporary files left: {partial:?}");
    let rows = csv_rows(&d.join("est.csv")).len();
    assert!((20..400).contains(&rows), "{rows} rows");
    assert_eq!(crate::util::count_frames(&d.join("out.avi")), rows, "the clip holds every frame done");
    assert_eq!(
        std::fs::read_dir(d.join("png"))
            .unwrap()
            .filter(|e| e.as_ref().unwrap().file_name().to_string_lossy().ends_with(".png")
                && !e.as_ref().unwrap().file_name().to_string_lossy().starts_with('.'))
            .count(),
        rows
    );
}

/// `kill -9` leaves hidden temporary files; the next run on the same targets removes them.
#[test]
fn the_next_run_removes_what_a_killed_one_left() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    small_clip(d, 200, 3);
    let first = std::fs::read_to_string(d.join("groundtruth_rect.txt")).unwrap().lines().next().unwrap().to_string();
    let args =
        ["track", "clip.avi", "--init-box", &first, "--csv", "est.csv", "-o", "out.avi", "--frames-dir", "png", "-q"];
    let bin = assert_cmd::cargo::cargo_bin("ellitrack");
    let mut child = std::process::Command::new(&bin).current_dir(d).args(args).spawn().unwrap();
    let start = std::time::Instant::now();
    while std::fs::read_dir(d.join("png")).map(|r| r.count()).unwrap_or(0) < 10 {
        assert!(start.elapsed().as_secs() < 60, "no progress");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let partials = |d: &Path| -> Vec<String> {
        std::fs::read_dir(d)
            .unwrap()
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(".partial-"))
            .collect()
    };
    assert!(!partials(d).is_empty(), "a killed run leaves its temporary files");
    assert!(!d.join("est.csv").exists() && !d.join("out.avi").exists(), "and no final name");
    ellitrack().current_dir(d).args(args).assert().success();
    assert!(partials(d).is_empty(), "left: {:?}", partials(d));
    assert!(partials(&d.join("png")).is_empty(), "left: {:?}", partials(&d.join("png")));
    assert_eq!(csv_rows(&d.join("est.csv")).len(), 200);
}

/// A full disk: every output fails with the reason and a non-zero exit, and leaves neither a
/// broken file under its name nor a temporary one. Needs a 32 KB tmpfs (root); skipped otherwise.
#[test]
fn a_full_disk_fails_loudly_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    small_clip(d, 60, 2);
    let first = std::fs::read_to_string(d.join("groundtruth_rect.txt")).unwrap().lines().next().unwrap().to_string();
    let full = d.join("full");
    std::fs::create_dir(&full).unwrap();
    let mounted = std::process::Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=32k", "tmpfs"])
        .arg(&full)
        .stderr(std::process::Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    if !mounted {
        eprintln!("skipped: cannot mount a small tmpfs here (needs root)");
        return;
    }
    // Leave (almost) nothing: tmpfs counts whole 4 KB pages.
    std::fs::write(full.join("filler"), vec![0u8; 30 * 1024]).unwrap();
    let cases: [&[&str]; 5] = [
        &["-o", "full/out.mp4"],
        &["-o", "full/out.avi"],
        &["--frames-dir", "full/png"],
        &["--csv", "full/out.csv", "--csv-extra"],
        &["--mot", "full/out.txt"],
    ];
    let mut failures = Vec::new();
    for extra in cases {
        let out = ellitrack()
            .current_dir(d)
            .args(["track", "clip.avi", "--init-box", &first, "-q"])
            .args(extra)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        let names: Vec<String> = walk(&full);
        if out.status.success() || names.iter().any(|n| n.contains(".partial") || n.starts_with("out.")) {
            failures.push(format!("{extra:?}: exit {:?}, {err:?}, left {names:?}", out.status.code()));
        }
        let _ = std::fs::remove_dir_all(full.join("png"));
    }
    let _ = std::process::Command::new("umount").arg(&full).status();
    assert!(failures.is_empty(), "{failures:#?}");
}

fn walk(d: &Path) -> Vec<String> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(d).unwrap().flatten() {
        if e.path().is_dir() {
            out.extend(walk(&e.path()));
        } else {
            out.push(e.file_name().to_string_lossy().into_owned());
        }
    }
    out
}

/// Messages a user can act on: a plot into a folder that cannot hold it names the file and the
/// system's reason (not the backend's nested error types); a reader closing the pipe early is
/// not an error.
#[test]
fn plot_path_errors_and_closed_pipes_read_well() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("gt.txt"), "0,0,10,10\n").unwrap();
    std::fs::write(
        d.join("est.csv"),
        "frame,status,box_x,box_y,box_w,box_h,ell_cx,ell_cy,ell_sxx,ell_sxy,ell_syy\n1,update,0,0,10,10,5,5,1,0,1\n",
    )
    .unwrap();
    let out = ellitrack()
        .current_dir(d)
        .args(["eval", "--gt", "gt.txt", "--est", "est.csv", "--plot", "/proc/x.png"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!out.status.success());
    assert!(
        err.contains("/proc/x.png") && err.contains("cannot create the file") && !err.contains("ImageError"),
        "{err}"
    );

    std::fs::write(
        d.join("m.toml"),
        "a = [[1.0]]\nc = [[1.0]]\nprocess_shape = [[0.1]]\nsigma = [1.0]\ninit_centre = [0.0]\ninit_shape = [[4.0]]\n",
    )
    .unwrap();
    let rows: String = (0..200_000).map(|k| format!("{k},0.5\n")).collect();
    std::fs::write(d.join("meas.csv"), format!("k,y0\n{rows}")).unwrap();
    let bin = assert_cmd::cargo::cargo_bin("ellitrack");
    let mut child = std::process::Command::new(bin)
        .current_dir(d)
        .args(["filter", "meas.csv", "--model", "m.toml"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = [0u8; 64];
    std::io::Read::read_exact(child.stdout.as_mut().unwrap(), &mut first).unwrap();
    drop(child.stdout.take()); // the reader goes away, as `head` does
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(out.status.success() && !err.contains("Broken pipe"), "exit {:?}: {err}", out.status);
}

/// `synth` checks its limits up front (no OpenCV assertion, no runaway memory), keeps the clip
/// inside OUTDIR, and stops on Ctrl-C with nothing written and exit 130.
#[test]
fn synth_limits_paths_and_interrupt() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (args, mention) in [
        (&["--frames", "100000"][..], "lower --speed or --frames"),
        (&["--speed", "1e5"][..], "lower --speed or --frames"),
        (&["--speed", "1e7", "--frames", "20"][..], "lower --speed or --frames"),
        (&["--clip-name", "../../x.avi"][..], "must be a file name inside OUTDIR"),
    ] {
        let out = ellitrack().current_dir(d).args(["synth", "out"]).args(args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert!(!out.status.success() && err.contains(mention) && err.lines().count() == 1, "{args:?}: {err}");
    }
    assert!(!d.join("x.avi").exists() && !d.parent().unwrap().join("x.avi").exists());
    let bin = assert_cmd::cargo::cargo_bin("ellitrack");
    let child = std::process::Command::new(bin)
        .current_dir(d)
        .args(["synth", "long", "--frames", "8000"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    // the clip's temporary file appears once rendering has begun
    while !std::fs::read_dir(d.join("long")).map(|r| r.count() > 0).unwrap_or(false) {
        assert!(start.elapsed().as_secs() < 60, "no progress");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    assert_eq!(unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) }, 0);
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted at frame"), "{err}");
    assert!(start.elapsed().as_secs() < 30, "Ctrl-C was not honoured");
    let left: Vec<_> = std::fs::read_dir(d.join("long")).unwrap().flatten().map(|e| e.file_name()).collect();
    assert!(left.is_empty(), "left: {left:?}");
}

/// A filter that fails mid-run names the model and the step, once; with `-o` nothing is left.
#[test]
fn filter_failure_names_the_step_and_leaves_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A = 1e200 overflows the predicted set at the first prediction (step k = 1).
    std::fs::write(d.join("big.toml"), "a = [[1e200]]\nc = [[1.0]]\nprocess_shape = [[0.1]]\nsigma = [1.0]\ninit_centre = [0.0]\ninit_shape = [[4.0]]\n").unwrap();
    std::fs::write(d.join("m.csv"), "k,y0\n0,\n1,\n2,\n").unwrap();
    let out =
        ellitrack().current_dir(d).args(["filter", "m.csv", "--model", "big.toml", "-o", "out.csv"]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!out.status.success());
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("big.toml: step k = 1:"), "{err}");
    assert_eq!(err.matches("big.toml").count(), 1, "{err}");
    let left: Vec<_> = std::fs::read_dir(d)
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .filter(|n| n.to_string_lossy().contains("out"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

/// `eval` on estimates that cover fewer frames than the ground truth (an interrupted run writes
/// the frames it did) or more: it scores them, and says on stderr which frames are not covered.
/// The missing frames count as frames without an estimate: of three true boxes, the one frame
/// estimated exactly counts once and the others not at all (an exact box's IoU of 1 passes 20 of
/// the success curve's 21 thresholds, IoU > 0, 0.05, …, 1: AUC 20/21 ÷ 3), with 2 frames
/// without an estimate.
#[test]
fn eval_says_when_the_estimates_and_the_truth_differ_in_length() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("gt.txt"), "0,0,10,10\n0,0,10,10\n0,0,10,10\n").unwrap();
    let head = "frame,status,box_x,box_y,box_w,box_h,ell_cx,ell_cy,ell_sxx,ell_sxy,ell_syy\n";
    let row = |k: usize| format!("{k},update,0,0,10,10,5,5,1,0,1\n");
    std::fs::write(d.join("short.csv"), format!("{head}{}", row(1))).unwrap();
    let out =
        ellitrack().current_dir(d).args(["eval", "--json", "--gt", "gt.txt", "--est", "short.csv"]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("short.csv has 1 frames") && err.contains("frames 2–3 are scored as having no estimate"),
        "{err}"
    );
    let m: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!((m["success_auc"].as_f64().unwrap() - 20.0 / 21.0 / 3.0).abs() < 1e-9, "{m}");
    assert_eq!(m["no_estimate"].as_u64(), Some(2), "{m}");
    std::fs::write(d.join("long.csv"), format!("{head}{}{}{}{}", row(1), row(2), row(3), row(4))).unwrap();
    let out = ellitrack().current_dir(d).args(["eval", "--gt", "gt.txt", "--est", "long.csv"]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success() && err.contains("frames 4–4 are not scored"), "{err}");
    std::fs::write(d.join("even.csv"), format!("{head}{}{}{}", row(1), row(2), row(3))).unwrap();
    let out = ellitrack().current_dir(d).args(["eval", "--gt", "gt.txt", "--est", "even.csv"]).output().unwrap();
    assert!(out.status.success() && out.stderr.is_empty(), "{}", String::from_utf8_lossy(&out.stderr));
}
