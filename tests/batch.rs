//! `ellitrack batch` and `batch-report`: outputs equal to `track`'s, resuming, a bad clip among
//! good ones, shards, kills and signals, the merged report.

use crate::util::{csv_rows, ellitrack, small_clip};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// `n` synthetic clips `s1…sn` of `frames` frames under `dir`, and a manifest listing them as
/// `c1…cn` with their ground truth and its first box (the OTB protocol).
pub fn clips(dir: &Path, n: usize, frames: usize) -> PathBuf {
    let mut m = String::from("input,init_box,gt,name\n");
    for i in 1..=n {
        small_clip(&dir.join(format!("s{i}")), frames, i as u64);
        m.push_str(&format!("s{i}/clip.avi,gt,s{i}/groundtruth_rect.txt,c{i}\n"));
    }
    let path = dir.join("manifest.csv");
    std::fs::write(&path, m).unwrap();
    path
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn stderr(a: &assert_cmd::assert::Assert) -> String {
    String::from_utf8_lossy(&a.get_output().stderr).to_string()
}

/// Clip folders of `out` holding a `.done`.
fn done_count(out: &Path) -> usize {
    std::fs::read_dir(out).map(|rd| rd.flatten().filter(|e| e.path().join(".done").is_file()).count()).unwrap_or(0)
}

/// Waits (no time limit is asserted: the batch itself bounds it) until `out` holds `k` done clips.
fn wait_for_done(out: &Path, k: usize, child: &mut std::process::Child) {
    while done_count(out) < k {
        if let Some(status) = child.try_wait().unwrap() {
            panic!("the batch ended ({status}) before {k} clips were done");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

fn same_outputs(a: &Path, b: &Path, names: &[&str]) {
    for n in names {
        for f in ["estimates.csv", "mot.txt"] {
            assert!(read(&a.join(n).join(f)) == read(&b.join(n).join(f)), "{n}/{f} differs between {a:?} and {b:?}");
        }
    }
}

fn partials(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        if e.path().is_dir() {
            found.extend(partials(&e.path()));
        } else if e.file_name().to_string_lossy().contains(".partial") {
            found.push(e.path());
        }
    }
    found
}

#[test]
fn each_clip_gets_the_outputs_track_would_write() {
    let dir = tempfile::tempdir().unwrap();
    let manifest = clips(dir.path(), 2, 30);
    let out = dir.path().join("out");
    ellitrack().arg("batch").arg(&manifest).arg("--out").arg(&out).args(["--clip", "avi", "-q"]).assert().success();
    for i in 1..=2 {
        let s = dir.path().join(format!("s{i}"));
        let gt = s.join("groundtruth_rect.txt");
        let first = std::fs::read_to_string(&gt).unwrap().lines().next().unwrap().to_string();
        let t = dir.path().join(format!("track{i}"));
        std::fs::create_dir(&t).unwrap();
        ellitrack()
            .arg("track")
            // the path batch opens: the manifest's folder joined with the row's input
            .arg(dir.path().join(format!("s{i}/clip.avi")))
            .args(["--init-box", &first, "-q", "--no-progress", "--gt"])
            .arg(&gt)
            .arg("--csv")
            .arg(t.join("estimates.csv"))
            .arg("--mot")
            .arg(t.join("mot.txt"))
            .arg("--summary-json")
            .arg(t.join("summary.json"))
            .arg("-o")
            .arg(t.join("annotated.avi"))
            .assert()
            .success();
        let b = out.join(format!("c{i}"));
        assert!(read(&b.join("estimates.csv")) == read(&t.join("estimates.csv")), "c{i}: CSV differs from track's");
        assert!(read(&b.join("mot.txt")) == read(&t.join("mot.txt")), "c{i}: MOT differs from track's");
        assert_eq!(csv_rows(&b.join("estimates.csv")).len(), 30);
        assert_eq!(crate::util::count_frames(&b.join("annotated.avi")), 30);
        assert!(read(&b.join("annotated.avi")) == read(&t.join("annotated.avi")), "c{i}: clip differs from track's");
        // the summaries agree but for the wall time
        let json = |p: PathBuf| {
            let mut v: serde_json::Value = serde_json::from_slice(&read(&p)).unwrap();
            let o = v.as_object_mut().unwrap();
            o.remove("elapsed_s");
            o.remove("fps_processing");
            v
        };
        assert_eq!(json(b.join("summary.json")), json(t.join("summary.json")), "c{i}");
        assert!(json(b.join("summary.json"))["metrics"]["success_auc"].as_f64().is_some());
    }
    assert!(partials(&out).is_empty());
}

#[test]
fn a_second_run_skips_what_is_done_and_redoes_what_changed() {
    let dir = tempfile::tempdir().unwrap();
    let manifest = clips(dir.path(), 4, 20);
    let out = dir.path().join("out");
    let run = |extra: &[&str]| {
        let a = ellitrack().arg("batch").arg(&manifest).arg("--out").arg(&out).args(extra).assert().success();
        stderr(&a)
    };
    let e = run(&["--no-progress"]);
    assert!(e.contains("4 clips: 4 done, 0 skipped, 0 failed"), "{e}");
    let reference = dir.path().join("reference");
    std::fs::create_dir(&reference).unwrap();
    for i in 1..=4 {
        let c = format!("c{i}");
        std::fs::create_dir(reference.join(&c)).unwrap();
        for f in ["estimates.csv", "mot.txt"] {
            std::fs::copy(out.join(&c).join(f), reference.join(&c).join(f)).unwrap();
        }
    }
    let e = run(&[]);
    assert!(e.contains("0 done, 4 skipped, 0 failed"), "{e}");
    // c1: its input rewritten (same bytes, new mtime); c2: an output gone; c3: stopped half way
    // (a CSV cut short, no .done); c4 untouched
    let clip1 = dir.path().join("s1/clip.avi");
    let bytes = read(&clip1);
    std::thread::sleep(std::time::Duration::from_millis(20));
    std::fs::write(&clip1, bytes).unwrap();
    std::fs::remove_file(out.join("c2/mot.txt")).unwrap();
    std::fs::remove_file(out.join("c3/.done")).unwrap();
    std::fs::write(out.join("c3/estimates.csv"), "frame,time_s\n1,0\n").unwrap();
    let e = run(&["-v"]);
    assert!(e.contains("3 done, 1 skipped, 0 failed"), "{e}");
    assert!(e.contains("redo c1: its input changed"), "{e}");
    assert!(e.contains("redo c2: its output mot.txt is missing or changed"), "{e}");
    assert!(e.contains("redo c3: no .done"), "{e}");
    assert!(e.contains("skipped c4: up to date"), "{e}");
    same_outputs(&out, &reference, &["c1", "c2", "c3", "c4"]);
    // a changed option redoes every clip, and says which setting changed
    let e = run(&["-v", "--csv-extra"]);
    assert!(e.contains("4 done, 0 skipped") && e.contains("the settings changed (csv_extra)"), "{e}");
    // the contract's 20 columns, then det_score, cam_dx, cam_dy, cam_roll_deg and the premise
    // check's six (premise, mem_score, mem_score_at, mem_dx, mem_dy, colour_dist), then the
    // update's strips (strip_x, strip_y), the size doubt, the anchor's dispute (anchor_dx,
    // anchor_dy), the camera motion's stage (cam_stage) and its own bound (cam_bound_px), the
    // anchor's own match (anchor_score, anchor_score_at, anchor_peak_dx, anchor_peak_dy), what
    // moves around the detection (motion_peak, motion_at, motion_floor, motion_dx, motion_dy),
    // the strip across the travel (strip_across), the colours beside the box (colour_beside)
    assert_eq!(csv_rows(&out.join("c1/estimates.csv"))[0].len(), 48);
}

#[test]
fn a_bad_clip_fails_alone_with_its_reason_and_the_exit_code_says_so() {
    let dir = tempfile::tempdir().unwrap();
    small_clip(&dir.path().join("s1"), 20, 1);
    small_clip(&dir.path().join("s3"), 20, 3);
    std::fs::write(dir.path().join("fake.avi"), "not a video\n").unwrap();
    let manifest = dir.path().join("m.csv");
    std::fs::write(
        &manifest,
        "input,init_box,gt,name\ns1/clip.avi,,,good1\nmissing.avi,,,gone\nfake.avi,,,fake\ns3/clip.avi,,,good3\ns3/clip.avi,gt,no-gt.txt,nogt\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let a = ellitrack().arg("batch").arg(&manifest).arg("--out").arg(&out).arg("--no-progress").assert().failure();
    assert_eq!(a.get_output().status.code(), Some(1));
    let e = stderr(&a);
    assert!(e.contains("5 clips: 2 done, 0 skipped, 3 failed"), "{e}");
    let line = |name: &str| e.lines().find(|l| l.starts_with(&format!("failed {name}: "))).unwrap_or("").to_string();
    assert!(line("gone").contains("missing.avi: no such file"), "{e}");
    assert!(line("fake").contains("fake.avi") && line("fake").contains("not a video"), "{e}");
    assert!(line("nogt").contains("no-gt.txt"), "{e}");
    assert!(e.contains("error: 3 of 5 clips failed"), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    assert!(out.join("good1/.done").is_file() && out.join("good3/.done").is_file());
    assert!(!out.join("fake/.done").exists() && out.join("fake/.failed").is_file());
    // the report has the two good clips and names the failures
    let a = ellitrack().arg("batch-report").arg(&out).assert().success();
    assert!(stderr(&a).contains("failed gone: "), "{}", stderr(&a));
    let rows = csv_rows(&out.join("report.csv"));
    let names: Vec<&str> = rows.iter().map(|r| &r[0]).collect();
    assert_eq!(names, ["good1", "good3", "(mean)"]);
    let json: serde_json::Value = serde_json::from_slice(&read(&out.join("report.json"))).unwrap();
    let failed: Vec<&str> = json["failed"].as_array().unwrap().iter().map(|f| f["name"].as_str().unwrap()).collect();
    assert_eq!(failed, ["fake", "gone", "nogt"]);
    assert!(out.join("report.png").is_file());
}

#[test]
fn name_collisions_and_bad_manifests_are_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let cases = [
        ("input\na/clip.avi\na/clip.mp4\n", "two clips are named \"a-clip\""),
        ("input,speed\na.avi,3\n", "unknown column \"speed\""),
        ("input,init_box\na.avi,\"1,2\"\n", "line 2: init_box \"1,2\""),
    ];
    for (text, want) in cases {
        let m = dir.path().join("m.csv");
        std::fs::write(&m, text).unwrap();
        let a = ellitrack().arg("batch").arg(&m).arg("--out").arg(&out).assert().failure();
        let e = stderr(&a);
        assert!(e.contains(want) && e.contains("m.csv"), "{text:?}: {e}");
        assert_eq!(e.lines().count(), 1, "{e}");
        assert!(!out.exists(), "nothing is created for a refused manifest");
    }
    let a = ellitrack().args(["batch", "no/such.csv", "--out"]).arg(&out).assert().failure();
    assert!(stderr(&a).contains("no/such.csv: cannot read the manifest"), "{}", stderr(&a));
}

#[test]
fn shards_from_flags_and_array_indices_make_the_same_report_as_one_run() {
    let dir = tempfile::tempdir().unwrap();
    let manifest = clips(dir.path(), 5, 20);
    let (sharded, whole) = (dir.path().join("sharded"), dir.path().join("whole"));
    let batch = || {
        let mut c = ellitrack();
        c.arg("batch").arg(&manifest).arg("--out").arg(&sharded).args(["--no-progress", "--jobs", "1"]);
        c.env_remove("SLURM_ARRAY_TASK_ID").env_remove("JOB_COMPLETION_INDEX");
        c
    };
    // 5 clips in 3 shards: c1 c4 | c2 c5 | c3
    let e = stderr(&batch().args(["--shard", "0/3"]).assert().success());
    assert!(e.contains("shard 0/3: 2 of 5 clips: 2 done"), "{e}");
    assert!(sharded.join("c1/.done").is_file() && sharded.join("c4/.done").is_file());
    assert!(!sharded.join("c2").exists());
    // a Slurm array task: index from the environment, count from --shards (never from COUNT)
    let e = stderr(
        &batch()
            .args(["--shards", "3"])
            .env("SLURM_ARRAY_TASK_ID", "1")
            .env("SLURM_ARRAY_TASK_COUNT", "1")
            .assert()
            .success(),
    );
    assert!(e.contains("shard 1/3: 2 of 5 clips: 2 done"), "{e}");
    // a Kubernetes Indexed Job's pod
    let e = stderr(&batch().args(["--shards", "3"]).env("JOB_COMPLETION_INDEX", "2").assert().success());
    assert!(e.contains("shard 2/3: 1 of 5 clips: 1 done"), "{e}");
    // an index without a count is refused
    let e = stderr(&batch().env("SLURM_ARRAY_TASK_ID", "1").assert().failure());
    assert!(e.contains("SLURM_ARRAY_TASK_ID=1 is set but --shards N is not given"), "{e}");
    ellitrack().arg("batch-report").arg(&sharded).assert().success();
    ellitrack()
        .arg("batch")
        .arg(&manifest)
        .arg("--out")
        .arg(&whole)
        .args(["--no-progress", "--jobs", "2", "--report"])
        .assert()
        .success();
    for f in ["report.csv", "report.json"] {
        assert!(read(&sharded.join(f)) == read(&whole.join(f)), "{f} differs");
    }
    same_outputs(&sharded, &whole, &["c1", "c2", "c3", "c4", "c5"]);
    assert_eq!(csv_rows(&whole.join("report.csv")).len(), 6);
}

#[test]
fn report_metrics_agree_with_eval_on_each_clip() {
    let dir = tempfile::tempdir().unwrap();
    let manifest = clips(dir.path(), 2, 30);
    let out = dir.path().join("out");
    ellitrack()
        .arg("batch")
        .arg(&manifest)
        .arg("--out")
        .arg(&out)
        .args(["--report", "--csv-extra", "-q"])
        .assert()
        .success();
    let rows = csv_rows(&out.join("report.csv"));
    let header: Vec<String> =
        csv::Reader::from_path(out.join("report.csv")).unwrap().headers().unwrap().iter().map(String::from).collect();
    let col = |k: &str| header.iter().position(|h| h == k).unwrap();
    let mut aucs = Vec::new();
    for (i, row) in rows.iter().take(2).enumerate() {
        let s = dir.path().join(format!("s{}", i + 1));
        let a = ellitrack()
            .args(["eval", "--json", "--gt"])
            .arg(s.join("groundtruth_rect.txt"))
            .arg("--est")
            .arg(out.join(format!("c{}/estimates.csv", i + 1)))
            .assert()
            .success();
        let m: serde_json::Value = serde_json::from_slice(&a.get_output().stdout).unwrap();
        for k in ["success_auc", "precision_20px", "inside_ellipse"] {
            let want = format!("{:.4}", m[k].as_f64().unwrap());
            assert_eq!(row[col(k)], want, "c{} {k}", i + 1);
        }
        assert_eq!(&row[col("frames")], "30");
        let counted: usize = ["init", "update", "coast", "outlier", "uncertain", "reset", "lost"]
            .iter()
            .map(|k| row[col(k)].parse::<usize>().unwrap())
            .sum();
        assert_eq!(counted, 30, "every frame has one status");
        // Each premise outcome's count is the number of the clip's CSV rows naming it.
        let est = csv_rows(&out.join(format!("c{}/estimates.csv", i + 1)));
        // The outcomes in column order (the header's spelling is checked in src/batch/report.rs).
        for k in ellitrack::batch::report::PREMISE {
            let named = est.iter().filter(|r| r[24].split('+').any(|w| w == k)).count();
            assert_eq!(row[col(&format!("premise_{k}"))], named.to_string(), "c{} {k}", i + 1);
        }
        assert!(row[col("premise_verified")].parse::<usize>().unwrap() > 0, "the synthetic vehicle is verified");
        aucs.push(m["success_auc"].as_f64().unwrap());
    }
    let mean = &rows[2];
    assert_eq!(&mean[0], "(mean)");
    assert_eq!(mean[col("success_auc")], format!("{:.4}", (aucs[0] + aucs[1]) / 2.0));
}

#[test]
fn a_folder_of_clips_runs_in_natural_order() {
    let dir = tempfile::tempdir().unwrap();
    let clips_dir = dir.path().join("clips");
    for (name, seed) in [("10", 1), ("2", 2)] {
        let d = dir.path().join(format!("gen{name}"));
        small_clip(&d, 15, seed);
        std::fs::create_dir_all(&clips_dir).unwrap();
        std::fs::rename(d.join("clip.avi"), clips_dir.join(format!("run{name}.avi"))).unwrap();
    }
    std::fs::write(clips_dir.join("notes.txt"), "not a clip").unwrap();
    // the output folder inside the clips' folder is not taken for a clip
    let out = clips_dir.join("out");
    let a = ellitrack().arg("batch").arg(&clips_dir).arg("--out").arg(&out).args(["-v", "--report"]).assert().success();
    let e = stderr(&a);
    assert!(e.contains("2 clips: 2 done"), "{e}");
    let rows = csv_rows(&out.join("report.csv"));
    let names: Vec<(&str, &str)> = rows.iter().map(|r| (&r[0], &r[1])).collect();
    assert_eq!(names, [("run2", "run2.avi"), ("run10", "run10.avi"), ("(mean)", "")]);
    // no ground truth: the metric columns are empty (useful is the last of them, then the
    // premise outcomes, which need none)
    let useful = rows[0].len() - 1 - ellitrack::batch::report::PREMISE.len();
    assert_eq!(&rows[0][useful], "");
    assert!(rows[0][useful + 1].parse::<usize>().unwrap() > 0, "premise_verified counted without ground truth");
}

#[test]
fn kill_9_then_the_same_command_redoes_only_the_unfinished_clips() {
    let dir = tempfile::tempdir().unwrap();
    let manifest = clips(dir.path(), 5, 60);
    let (killed, whole) = (dir.path().join("killed"), dir.path().join("whole"));
    let bin = assert_cmd::cargo::cargo_bin("ellitrack");
    let mut child = Command::new(&bin)
        .arg("batch")
        .arg(&manifest)
        .arg("--out")
        .arg(&killed)
        .args(["--jobs", "1", "--no-progress", "--clip", "avi"])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_for_done(&killed, 2, &mut child);
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let done = done_count(&killed);
    let a = ellitrack()
        .arg("batch")
        .arg(&manifest)
        .arg("--out")
        .arg(&killed)
        .args(["--jobs", "1", "--clip", "avi"])
        .assert()
        .success();
    let e = stderr(&a);
    assert!(e.contains(&format!("5 clips: {} done, {done} skipped, 0 failed", 5 - done)), "{e}");
    assert!(partials(&killed).is_empty(), "{:?}", partials(&killed));
    ellitrack()
        .arg("batch")
        .arg(&manifest)
        .arg("--out")
        .arg(&whole)
        .args(["--jobs", "1", "-q", "--clip", "avi"])
        .assert()
        .success();
    same_outputs(&killed, &whole, &["c1", "c2", "c3", "c4", "c5"]);
    for d in [&killed, &whole] {
        ellitrack().arg("batch-report").arg(d).assert().success();
    }
    for f in ["report.csv", "report.json"] {
        assert!(read(&killed.join(f)) == read(&whole.join(f)), "{f} differs after kill and re-run");
    }
}

#[test]
fn sigterm_stops_at_a_frame_with_exit_143_and_the_rerun_finishes() {
    let dir = tempfile::tempdir().unwrap();
    let manifest = clips(dir.path(), 4, 60);
    let (stopped, whole) = (dir.path().join("stopped"), dir.path().join("whole"));
    let bin = assert_cmd::cargo::cargo_bin("ellitrack");
    let mut child = Command::new(&bin)
        .arg("batch")
        .arg(&manifest)
        .arg("--out")
        .arg(&stopped)
        .args(["--jobs", "2", "--no-progress"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_done(&stopped, 1, &mut child);
    // SAFETY: signalling our own child process by its pid.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let output = child.wait_with_output().unwrap();
    let e = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(143), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    let done = done_count(&stopped);
    if done < 4 {
        assert!(e.contains("not finished (interrupted: the same command finishes them)"), "{e}");
    }
    let a = ellitrack().arg("batch").arg(&manifest).arg("--out").arg(&stopped).arg("--no-progress").assert().success();
    assert!(stderr(&a).contains(&format!("{} done, {done} skipped", 4 - done)), "{}", stderr(&a));
    ellitrack().arg("batch").arg(&manifest).arg("--out").arg(&whole).arg("-q").assert().success();
    same_outputs(&stopped, &whole, &["c1", "c2", "c3", "c4"]);
}

/// The report's premise columns are the tracker's vocabulary: `verified`, then every finding in
/// its order (batch may not reach the tracker's types, so the names are listed twice).
#[test]
fn report_premise_columns_follow_the_trackers_findings() {
    use ellitrack::batch::report::PREMISE;
    use ellitrack::track::PremiseFinding;
    assert_eq!(PREMISE[0], "verified");
    assert_eq!(PREMISE[1..], PremiseFinding::ALL.map(|f| f.as_str())[..]);
}

/// A manifest row of several vehicles (`init_box` with more boxes after `;`): the clip's folder
/// gets each one's CSV and summary (`estimates.target2.csv`, `summary.target2.json`), equal to
/// what `track` with `--init-box` twice writes, and they are outputs of the clip (one removed
/// redoes it); the row cut back to one vehicle removes the former run's copies.
#[test]
fn a_manifest_row_of_two_vehicles() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ellitrack()
        .args(["synth", "s", "--frames", "30", "--seed", "14", "--other", "150,-30,75"])
        .current_dir(d)
        .assert()
        .success();
    let first = |f: &str| std::fs::read_to_string(d.join("s").join(f)).unwrap().lines().next().unwrap().to_string();
    let (a, b) = (first("groundtruth_rect.txt"), first("groundtruth_rect.vehicle2.txt"));
    let manifest = d.join("m.csv");
    std::fs::write(&manifest, format!("input,init_box,name\ns/clip.avi,\"{a};{b}\",two\n")).unwrap();
    let out = d.join("out");
    let batch = || ellitrack().arg("batch").arg(&manifest).arg("--out").arg(&out).arg("-v").assert().success();
    batch();
    let two = out.join("two");
    ellitrack()
        .current_dir(d)
        .args(["track", "s/clip.avi", "-q", "--csv", "t.csv", "--init-box", &a, "--init-box", &b])
        .assert()
        .success();
    assert_eq!(read(&two.join("estimates.target2.csv")), read(&d.join("t.target2.csv")));
    assert_eq!(read(&two.join("estimates.csv")), read(&d.join("t.csv")));
    assert!(two.join("summary.target2.json").is_file());
    std::fs::remove_file(two.join("summary.target2.json")).unwrap();
    let e = stderr(&batch());
    assert!(e.contains("summary.target2.json is missing or changed"), "{e}");
    std::fs::write(&manifest, format!("input,init_box,name\ns/clip.avi,\"{a}\",two\n")).unwrap();
    let e = stderr(&batch());
    assert!(e.contains("1 done"), "{e}");
    assert!(!two.join("estimates.target2.csv").exists() && !two.join("summary.target2.json").exists());
}
