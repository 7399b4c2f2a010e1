//! No output may replace an input or another output, and a missing output folder fails before
//! any work: each case exits non-zero with one line, and every file is as it was.

use crate::util::{ellitrack, small_clip};
use std::path::Path;

/// Runs `args` in `dir`; checks the refusal and that no file in `dir` changed or appeared.
fn refused(dir: &Path, args: &[&str], must_mention: &str) {
    let before = snapshot(dir);
    let out = ellitrack().current_dir(dir).args(args).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!out.status.success(), "{args:?} succeeded");
    assert_eq!(stderr.trim().lines().count(), 1, "{args:?}: not one line:\n{stderr}");
    assert!(stderr.contains(must_mention), "{args:?}: {stderr:?} does not mention {must_mention:?}");
    assert_eq!(snapshot(dir), before, "{args:?}: files changed");
}

/// Every file under `dir` with its bytes.
fn snapshot(dir: &Path) -> Vec<(std::path::PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((p.clone(), std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn outputs_never_land_on_inputs_or_on_each_other() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    small_clip(d, 6, 4);
    let first = std::fs::read_to_string(d.join("groundtruth_rect.txt")).unwrap().lines().next().unwrap().to_string();
    std::fs::write(d.join("c.toml"), "[filter]\nsigma_px = 1.5\n").unwrap();
    std::fs::create_dir(d.join("o")).unwrap();
    let track = |extra: &[&str]| -> Vec<String> {
        let mut v: Vec<String> =
            ["track", "clip.avi", "--init-box", &first, "-q"].iter().map(|s| s.to_string()).collect();
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    let cases: [(&[&str], &str); 8] = [
        (&["-o", "clip.avi"], "refusing to overwrite an input"),
        (&["--csv", "./clip.avi"], "refusing to overwrite an input"),
        (&["--summary-json", "clip.avi"], "refusing to overwrite an input"),
        (&["--gt", "groundtruth_rect.txt", "--csv", "groundtruth_rect.txt"], "--gt"),
        (&["--config", "c.toml", "--mot", "c.toml"], "--config"),
        (&["-o", "o/same.avi", "--csv", "o/same.avi"], "both write"),
        (&["--mot", "x.csv", "--csv", "x.csv", "--summary-json", "x.csv"], "both write"),
        (&["--csv", "est.csv", "--summary-json", "missing/s.json"], "does not exist"),
    ];
    for (extra, mention) in cases {
        let args = track(extra);
        let args: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        refused(d, &args, mention);
    }
}

#[test]
fn annotated_frames_never_land_in_the_input_frame_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    small_clip(d, 4, 5);
    let first = std::fs::read_to_string(d.join("groundtruth_rect.txt")).unwrap().lines().next().unwrap().to_string();
    let out = ellitrack()
        .current_dir(d)
        .args(["track", "clip.avi", "--init-box", &first, "--frames-dir", "frames", "-q"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    refused(d, &["track", "frames", "--init-box", &first, "--frames-dir", "frames", "-q"], "--frames-dir");
    refused(
        d,
        &["track", "frames/frame_%06d.png", "--init-box", &first, "--frames-dir", "./frames", "-q"],
        "--frames-dir",
    );
}

#[test]
fn eval_and_filter_never_overwrite_their_inputs() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("gt.txt"), "0,0,10,10\n").unwrap();
    std::fs::write(d.join("est.csv"), "frame,status,box_x,box_y,box_w,box_h,ell_cx,ell_cy,ell_sxx,ell_sxy,ell_syy\n")
        .unwrap();
    refused(d, &["eval", "--gt", "gt.txt", "--est", "est.csv", "--plot", "est.csv"], "refusing to overwrite an input");
    std::fs::write(
        d.join("m.toml"),
        "a = [[1.0]]\nc = [[1.0]]\nprocess_shape = [[0.1]]\nsigma = [1.0]\ninit_centre = [0.0]\ninit_shape = [[4.0]]\n",
    )
    .unwrap();
    std::fs::write(d.join("meas.csv"), "k,y0\n0,1\n").unwrap();
    refused(d, &["filter", "meas.csv", "--model", "m.toml", "-o", "meas.csv"], "MEAS");
    refused(d, &["filter", "meas.csv", "--model", "m.toml", "-o", "./m.toml"], "--model");
}

/// Special targets are written in place, never replaced by a rename: `/dev/null` stays a device,
/// and `-` is standard output.
#[test]
fn special_targets_are_written_in_place() {
    use std::os::unix::fs::FileTypeExt;
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    small_clip(d, 5, 4);
    let first = std::fs::read_to_string(d.join("groundtruth_rect.txt")).unwrap().lines().next().unwrap().to_string();
    let base = ["track", "clip.avi", "--init-box", first.as_str(), "-q"];
    ellitrack()
        .current_dir(d)
        .args(base)
        .args(["--csv", "/dev/null", "--summary-json", "/dev/null"])
        .assert()
        .success();
    assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device(), "/dev/null was replaced");
    let out = ellitrack().current_dir(d).args(base).args(["--csv", "-"]).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.starts_with("frame,time_s,status,"), "{text}");
    assert_eq!(text.lines().count(), 6, "header and a row per frame");
    let leftovers: Vec<_> = std::fs::read_dir(d)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".partial"))
        .collect();
    assert!(leftovers.is_empty());
}
