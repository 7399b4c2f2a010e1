//! A real Slurm: `deploy/slurm/ellitrack-batch.sbatch` as a 4-task array over 8 clips on the
//! one-node cluster of `scripts/slurm.sh`, one task made to fail and re-submitted alone, and the
//! merged report compared with a local `batch --jobs 1`, byte for byte.
//!
//! `.ci/run` starts the cluster before the tests (and stops it after). Run alone, the test uses
//! a running cluster, or starts one when it can (root, slurm-wlm and munge installed) and stops
//! it after; when it cannot, it says why and passes.

use crate::batch::clips;
use crate::util::ellitrack;
use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn slurm_dir() -> PathBuf {
    std::env::var_os("ELLITRACK_SLURM_DIR").map(PathBuf::from).unwrap_or_else(|| PathBuf::from("/tmp/ellitrack-slurm"))
}

fn slurm_sh(arg: &str) -> std::process::Output {
    Command::new("bash").arg(repo().join("scripts/slurm.sh")).arg(arg).output().expect("bash runs")
}

/// Stops the cluster on drop when this test started it.
struct Cluster {
    started_here: bool,
}

impl Drop for Cluster {
    fn drop(&mut self) {
        if self.started_here {
            let _ = slurm_sh("stop");
        }
    }
}

/// The cluster, or why there is none.
fn cluster() -> Result<Cluster, String> {
    if slurm_sh("status").status.success() {
        return Ok(Cluster { started_here: false });
    }
    if unsafe { libc::geteuid() } != 0 {
        return Err("not root (slurmd must start jobs as their users); `.ci/run` runs it as root".into());
    }
    let have = ["sbatch", "slurmctld", "slurmd", "munged"].iter().all(|b| {
        Command::new("sh").arg("-c").arg(format!("command -v {b}")).output().is_ok_and(|o| o.status.success())
    });
    if !have {
        return Err("slurm-wlm and munge are not installed (`bash scripts/slurm.sh start` installs them)".into());
    }
    let out = slurm_sh("start");
    if !out.status.success() {
        return Err(format!("scripts/slurm.sh start failed: {}", String::from_utf8_lossy(&out.stderr).trim()));
    }
    Ok(Cluster { started_here: true })
}

fn slurm(cmd: &str) -> Command {
    let mut c = Command::new(cmd);
    c.env("SLURM_CONF", slurm_dir().join("slurm.conf"));
    c
}

/// Submits the project's array script; returns the job id.
fn submit(array: &str, logs: &Path, manifest: &Path, out: &Path) -> String {
    let o = slurm("sbatch")
        .args(["--parsable", "--array", array, "--cpus-per-task", "1", "--mem", "500M"])
        .arg(format!("--output={}/slurm-%A_%a.log", logs.display()))
        .arg(repo().join("deploy/slurm/ellitrack-batch.sbatch"))
        .arg(manifest)
        .arg(out)
        .arg("4")
        .env("ELLITRACK", assert_cmd::cargo::cargo_bin("ellitrack"))
        .output()
        .expect("sbatch runs");
    assert!(o.status.success(), "sbatch: {}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).trim().split(';').next().unwrap().to_string()
}

/// Polls `squeue` until the job has left the queue (`sbatch --wait` polls at 2, 10, 42 … s).
/// The bound only keeps a broken cluster from hanging the suite.
fn wait(job: &str, logs: &Path) {
    let start = std::time::Instant::now();
    loop {
        let o = slurm("squeue").args(["-h", "-j", job]).output().expect("squeue runs");
        if o.status.success() && o.stdout.iter().all(|b| b.is_ascii_whitespace()) {
            return;
        }
        if start.elapsed().as_secs() > 600 {
            let logs: Vec<String> = std::fs::read_dir(logs)
                .map(|rd| rd.flatten().map(|e| std::fs::read_to_string(e.path()).unwrap_or_default()).collect())
                .unwrap_or_default();
            panic!("job {job} still queued after 600 s: {}\n{}", String::from_utf8_lossy(&o.stdout), logs.join("\n"));
        }
        std::thread::sleep(std::time::Duration::from_millis(250));
    }
}

/// Exit codes of the array's tasks, by task index, from jobcomp/filetxt (accounting is off).
fn exit_codes(job: &str) -> Vec<(usize, String)> {
    let text = std::fs::read_to_string(slurm_dir().join("jobcomp.txt")).unwrap_or_default();
    let field = |line: &str, k: &str| {
        line.split_whitespace().find_map(|f| f.strip_prefix(&format!("{k}=")).map(str::to_string))
    };
    let mut v: Vec<(usize, String)> = text
        .lines()
        .filter(|l| field(l, "ArrayJobId").as_deref() == Some(job))
        .filter_map(|l| Some((field(l, "ArrayTaskId")?.parse().ok()?, field(l, "ExitCode")?)))
        .collect();
    v.sort();
    v
}

#[test]
fn a_slurm_array_makes_the_report_a_local_batch_makes() {
    let _cluster = match cluster() {
        Ok(c) => c,
        Err(why) => {
            eprintln!("SKIPPED a_slurm_array_makes_the_report_a_local_batch_makes: no Slurm cluster: {why}");
            return;
        }
    };
    let dir = tempfile::tempdir().unwrap();
    let manifest = clips(dir.path(), 8, 20);
    // c8 (shard 3 with c4) is not there yet: that task fails, the others succeed
    let held = dir.path().join("held.avi");
    std::fs::rename(dir.path().join("s8/clip.avi"), &held).unwrap();
    let (out, local, logs) = (dir.path().join("out"), dir.path().join("local"), dir.path().join("logs"));
    std::fs::create_dir(&logs).unwrap();

    let job = submit("0-3", &logs, &manifest, &out);
    wait(&job, &logs);
    let codes = exit_codes(&job);
    assert_eq!(
        codes,
        [(0, "0:0".to_string()), (1, "0:0".to_string()), (2, "0:0".to_string()), (3, "1:0".to_string())],
        "task 3 fails on the missing clip, the others succeed"
    );
    let log3 = std::fs::read_to_string(logs.join(format!("slurm-{job}_3.log"))).unwrap();
    assert!(log3.contains("shard 3/4: 2 of 8 clips: 1 done, 0 skipped, 1 failed"), "{log3}");
    assert!(log3.contains("failed c8: ") && log3.contains("s8/clip.avi: no such file"), "{log3}");
    assert!(out.join("c4/.done").is_file() && !out.join("c8/.done").exists());

    // the clip arrives; index 3 alone is re-submitted (it sees SLURM_ARRAY_TASK_COUNT=1)
    std::fs::rename(&held, dir.path().join("s8/clip.avi")).unwrap();
    let again = submit("3", &logs, &manifest, &out);
    wait(&again, &logs);
    assert_eq!(exit_codes(&again), [(3, "0:0".to_string())]);
    let log = std::fs::read_to_string(logs.join(format!("slurm-{again}_3.log"))).unwrap();
    assert!(log.contains("shard 3/4: 2 of 8 clips: 1 done, 1 skipped, 0 failed"), "{log}");

    ellitrack().arg("batch-report").arg(&out).assert().success();
    ellitrack()
        .arg("batch")
        .arg(&manifest)
        .arg("--out")
        .arg(&local)
        .args(["--jobs", "1", "--report", "-q"])
        .assert()
        .success();
    for f in ["report.csv", "report.json"] {
        let (a, b) = (std::fs::read(out.join(f)).unwrap(), std::fs::read(local.join(f)).unwrap());
        assert!(a == b, "{f}: the Slurm array's differs from the local batch's");
    }
    assert_eq!(crate::util::csv_rows(&out.join("report.csv")).len(), 9, "8 clips and the means");
}
