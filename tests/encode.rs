//! The H.264 clip encoder (`src/encode.rs`, `[output]` in the config): what it writes plays as
//! H.264 with every frame and the right pixels, with its index first (a browser starts at
//! once); without ffmpeg it falls back, once said; a failing encoder is one line, and leaves no
//! file and no child process behind.

use crate::util::{csv_rows, ellitrack, small_clip};
use ellitrack::config::{ClipEncoder, H264Preset, OutputConfig};
use ellitrack::io::video::{FrameSink, VideoSink};
use ellitrack::synth::{Scenario, SynthOptions};
use opencv::core::{Mat, Size};
use opencv::prelude::*;
use opencv::videoio;
use std::path::{Path, PathBuf};

/// Whether the ffmpeg program is here. CI installs it (`.ci/run`), so there a missing one fails.
fn have_ffmpeg(test: &str) -> bool {
    if ellitrack::io::encode::ffmpeg_usable("ffmpeg").is_ok() {
        return true;
    }
    assert!(std::env::var_os("CI").is_none(), "CI must have ffmpeg with libx264 (.ci/run installs it)");
    eprintln!("skipped {test}: no ffmpeg with libx264 here (apt-get install ffmpeg)");
    false
}

const W: i32 = 320;
const H: i32 = 240;

/// The synthetic turntable scene, `n` frames of 320×240.
fn frames(n: usize) -> Vec<Mat> {
    let mut sc =
        Scenario::new(SynthOptions { frames: n, seed: 4, width: W, height: H, noise: 0.0, ..SynthOptions::default() })
            .unwrap();
    (0..n)
        .map(|k| {
            let mut m = Mat::default();
            sc.render(k, &mut m).unwrap();
            m
        })
        .collect()
}

fn write_clip(path: &Path, frames: &[Mat], cfg: &OutputConfig) -> VideoSink {
    let mut sink = VideoSink::create_with(path, 30.0, Size::new(W, H), cfg).unwrap();
    for f in frames {
        sink.write(f).unwrap();
    }
    sink
}

fn ffmpeg_cfg(preset: H264Preset) -> OutputConfig {
    OutputConfig { encoder: ClipEncoder::Ffmpeg, h264_preset: preset, ..OutputConfig::default() }
}

/// Top-level ISO BMFF boxes of a file, in order, with their bodies.
fn boxes(bytes: &[u8]) -> Vec<(String, &[u8])> {
    let mut out = Vec::new();
    let mut i = 0usize;
    while i + 8 <= bytes.len() {
        let mut size = u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap()) as usize;
        let mut head = 8;
        if size == 1 {
            size = u64::from_be_bytes(bytes[i + 8..i + 16].try_into().unwrap()) as usize;
            head = 16;
        } else if size == 0 {
            size = bytes.len() - i;
        }
        assert!(size >= head && i + size <= bytes.len(), "a broken box at byte {i}");
        out.push((String::from_utf8_lossy(&bytes[i + 4..i + 8]).into_owned(), &bytes[i + head..i + size]));
        i += size;
    }
    out
}

fn contains(hay: &[u8], needle: &[u8]) -> bool {
    hay.windows(needle.len()).any(|w| w == needle)
}

/// Peak signal-to-noise ratio of `b` against `a`, dB.
fn psnr(a: &Mat, b: &Mat) -> f64 {
    opencv::core::psnr(a, b, 255.0).unwrap()
}

/// `m` with red and blue swapped: what a colour-order mix-up would decode to.
fn swapped(m: &Mat) -> Mat {
    let mut out = Mat::default();
    opencv::imgproc::cvt_color(m, &mut out, opencv::imgproc::COLOR_BGR2RGB, 0).unwrap();
    out
}

/// Every decoded frame, with the FourCC OpenCV reports.
fn decode(path: &Path) -> (Vec<Mat>, String) {
    let mut cap = videoio::VideoCapture::from_file(path.to_str().unwrap(), videoio::CAP_ANY).unwrap();
    assert!(cap.is_opened().unwrap(), "{} does not open", path.display());
    let code = cap.get(videoio::CAP_PROP_FOURCC).unwrap() as u32;
    let fourcc: String = code.to_le_bytes().iter().map(|&b| b as char).collect();
    let mut out = Vec::new();
    loop {
        let mut m = Mat::default();
        if !cap.read(&mut m).unwrap() || m.empty() {
            break;
        }
        out.push(m);
    }
    (out, fourcc)
}

fn names_in(d: &Path) -> Vec<String> {
    std::fs::read_dir(d).unwrap().flatten().map(|e| e.file_name().to_string_lossy().into_owned()).collect()
}

#[test]
fn ffmpeg_clip_is_browser_ready_h264_with_every_frame() {
    if !have_ffmpeg("ffmpeg_clip_is_browser_ready_h264_with_every_frame") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let src = frames(40);
    let path = dir.path().join("out.mp4");
    let sink = write_clip(&path, &src, &ffmpeg_cfg(H264Preset::Superfast));
    assert_eq!((sink.encoder(), sink.fourcc()), ("ffmpeg", "avc1"));
    Box::new(sink).finish().unwrap();
    assert_eq!(names_in(dir.path()), ["out.mp4"], "only the clip, under its name");

    let (decoded, fourcc) = decode(&path);
    assert_eq!(decoded.len(), src.len(), "every frame");
    assert!(["avc1", "h264", "H264"].contains(&fourcc.as_str()), "codec {fourcc:?}");
    for (k, (a, b)) in src.iter().zip(&decoded).enumerate() {
        assert_eq!(b.size().unwrap(), Size::new(W, H));
        // x264 at CRF 23 keeps this noise-free (but detailed) scene near 32 dB; and the decoded frame is far
        // closer to the source than to its colour-swapped self.
        let (p, q) = (psnr(a, b), psnr(&swapped(a), b));
        eprintln!("frame {k}: PSNR {p:.1} dB, {q:.1} dB against the swapped source");
        assert!(p > 28.0 && p > q + 6.0, "frame {k}: PSNR {p:.1} dB, {q:.1} dB against the swapped source");
    }

    // Browser-ready: the index (moov) before the media data, one H.264 (avc1/avcC) track,
    // 4:2:0 at 8 bits (the avcC's chroma_format would say otherwise for High 4:4:4).
    let bytes = std::fs::read(&path).unwrap();
    let top = boxes(&bytes);
    let order: Vec<&str> = top.iter().map(|(k, _)| k.as_str()).collect();
    let moov = order.iter().position(|k| *k == "moov").expect("a moov box");
    let mdat = order.iter().position(|k| *k == "mdat").expect("an mdat box");
    assert!(moov < mdat, "not faststart: {order:?}");
    let moov_body = top[moov].1;
    assert!(contains(moov_body, b"avc1") && contains(moov_body, b"avcC"), "not H.264");
    let avcc = moov_body.windows(4).position(|w| w == b"avcC").unwrap() + 4;
    let profile = moov_body[avcc + 1];
    assert!([66, 77, 100].contains(&profile), "profile_idc {profile}: not Baseline, Main or High (8-bit 4:2:0)");
    assert_eq!(ellitrack::io::streams::video_streams(&path), Some(1));
}

/// Batch re-runs must give the same bytes: the encoder is deterministic.
#[test]
fn ffmpeg_clip_is_the_same_bytes_every_time() {
    if !have_ffmpeg("ffmpeg_clip_is_the_same_bytes_every_time") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let src = frames(30);
    let mut bytes = Vec::new();
    for name in ["a.mp4", "b.mp4"] {
        let p = dir.path().join(name);
        Box::new(write_clip(&p, &src, &ffmpeg_cfg(H264Preset::Superfast))).finish().unwrap();
        bytes.push(std::fs::read(&p).unwrap());
    }
    assert!(bytes[0] == bytes[1], "two encodes of the same frames differ");
    // and the preset is the speed/size choice: ultrafast makes a larger file of the same frames
    let p = dir.path().join("u.mp4");
    Box::new(write_clip(&p, &src, &ffmpeg_cfg(H264Preset::Ultrafast))).finish().unwrap();
    let ultrafast = std::fs::metadata(&p).unwrap().len() as usize;
    assert!(ultrafast > bytes[0].len(), "ultrafast {ultrafast} B vs superfast {} B", bytes[0].len());
}

#[test]
fn without_ffmpeg_auto_falls_back_to_opencv() {
    let dir = tempfile::tempdir().unwrap();
    let src = frames(20);
    let cfg = OutputConfig { ffmpeg_program: "/nonexistent/ffmpeg".into(), ..OutputConfig::default() };
    let path = dir.path().join("out.mp4");
    let sink = write_clip(&path, &src, &cfg);
    assert_eq!(sink.encoder(), "opencv");
    Box::new(sink).finish().unwrap();
    let (decoded, _) = decode(&path);
    assert_eq!(decoded.len(), src.len());
    for (k, (a, b)) in src.iter().zip(&decoded).enumerate() {
        let (p, q) = (psnr(a, b), psnr(&swapped(a), b));
        assert!(p > 28.0 && p > q + 6.0, "frame {k}: PSNR {p:.1} dB, {q:.1} dB against the swapped source");
    }
    // OpenCV writes the index last; it was moved first (and the offsets with it: every frame
    // above decoded right).
    let bytes = std::fs::read(&path).unwrap();
    let order: Vec<String> = boxes(&bytes).into_iter().map(|(k, _)| k).collect();
    let at = |k: &str| order.iter().position(|o| o == k).unwrap();
    assert!(at("moov") < at("mdat"), "{order:?}");
    // `encoder = "ffmpeg"` asks for it: no fallback, an error naming the clip and the way out
    let cfg = OutputConfig { encoder: ClipEncoder::Ffmpeg, ..cfg };
    let e = VideoSink::create_with(&dir.path().join("x.mp4"), 30.0, Size::new(W, H), &cfg).err().unwrap().to_string();
    assert!(e.contains("x.mp4") && e.contains("apt-get install ffmpeg") && !e.contains('\n'), "{e}");
    assert_eq!(names_in(dir.path()), ["out.mp4"]);
}

/// From the command line: the fallback warns once, on one line, and the clip is complete;
/// `encoder = "ffmpeg"` without ffmpeg fails before any work.
#[test]
fn cli_fallback_warns_once_and_required_ffmpeg_fails_up_front() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    small_clip(d, 30, 2);
    let first = std::fs::read_to_string(d.join("groundtruth_rect.txt")).unwrap().lines().next().unwrap().to_string();
    std::fs::write(d.join("auto.toml"), "[output]\nffmpeg_program = \"/nonexistent/ffmpeg\"\n").unwrap();
    let out = ellitrack()
        .current_dir(d)
        .args(["track", "clip.avi", "--init-box", &first, "--config", "auto.toml", "-q", "--csv", "e.csv"])
        .args(["-o", "out.mp4"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(out.status.success(), "{err}");
    let warnings: Vec<&str> = err.lines().filter(|l| l.contains("ffmpeg")).collect();
    assert_eq!(warnings.len(), 1, "{err}");
    assert!(warnings[0].starts_with("warning:") && warnings[0].contains("not installed"), "{err}");
    assert_eq!(crate::util::count_frames(&d.join("out.mp4")), 30);

    std::fs::write(d.join("need.toml"), "[output]\nencoder = \"ffmpeg\"\nffmpeg_program = \"/nonexistent/ffmpeg\"\n")
        .unwrap();
    let out = ellitrack()
        .current_dir(d)
        .args(["track", "clip.avi", "--init-box", &first, "--config", "need.toml", "-q", "--csv", "f.csv"])
        .args(["-o", "need.mp4"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!out.status.success());
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("need.mp4") && err.contains("not installed"), "{err}");
    assert!(!d.join("need.mp4").exists() && !d.join("f.csv").exists(), "failed before any work");
}

/// A stand-in ffmpeg that passes the probe, then talks a lot and fails: after reading `read`
/// bytes of its input (mid-clip), or at the end (`read` = None).
fn fake_ffmpeg(dir: &Path, read: Option<usize>) -> PathBuf {
    let p = dir.join(format!("fake-ffmpeg-{}", read.map(|n| n.to_string()).unwrap_or("end".into())));
    let consume = match read {
        Some(n) => format!("head -c {n} >/dev/null"),
        None => "cat >/dev/null".into(),
    };
    let script = format!(
        "#!/bin/sh\ncase \"$*\" in *encoder=libx264*) echo 'Encoder libx264 [a stand-in]'; exit 0;; esac\n\
         i=0; while [ $i -lt 200 ]; do echo \"[libx264 @ 0x55] chatter line $i\" >&2; i=$((i+1)); done\n\
         {consume}\necho 'out.mp4: simulated encoder failure' >&2\nexit 1\n"
    );
    std::fs::write(&p, script).unwrap();
    let mut perm = std::fs::metadata(&p).unwrap().permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut perm, 0o755);
    std::fs::set_permissions(&p, perm).unwrap();
    p
}

/// Whether process `pid` still exists (running or a zombie).
fn alive(pid: u32) -> bool {
    Path::new(&format!("/proc/{pid}")).exists()
}

#[test]
fn a_failing_encoder_is_one_line_and_leaves_nothing() {
    let tools = tempfile::tempdir().unwrap();
    let src = frames(12);
    for read in [Some(200_000), None] {
        let dir = tempfile::tempdir().unwrap();
        let prog = fake_ffmpeg(tools.path(), read);
        let cfg = OutputConfig { ffmpeg_program: prog.display().to_string(), ..ffmpeg_cfg(H264Preset::Superfast) };
        let path = dir.path().join("out.mp4");
        let mut sink = VideoSink::create_with(&path, 30.0, Size::new(W, H), &cfg).unwrap();
        let pid = sink.encoder_pid().expect("an ffmpeg child");
        let mut failed = None;
        for f in &src {
            if let Err(e) = sink.write(f) {
                failed = Some(e);
                break;
            }
        }
        let in_write = failed.is_some();
        let e = match failed {
            Some(e) => {
                drop(sink);
                e
            }
            None => Box::new(sink).finish().unwrap_err(),
        };
        let e = e.to_string();
        assert_eq!(in_write, read.is_some(), "a mid-clip failure stops the run at that frame: {e}");
        assert!(
            e.contains("out.mp4")
                && e.contains("simulated encoder failure")
                && !e.contains('\n')
                && !e.contains("chatter"),
            "{read:?}: {e}"
        );
        assert!(!alive(pid), "{read:?}: the ffmpeg child {pid} is still there (running or a zombie)");
        assert!(names_in(dir.path()).is_empty(), "{read:?}: left {:?}", names_in(dir.path()));
    }
}

/// An unfinished clip (an error elsewhere, an interrupt): the child is killed and reaped, and
/// neither the clip nor its temporary file is left.
#[test]
fn a_dropped_ffmpeg_clip_leaves_no_file_and_no_child() {
    if !have_ffmpeg("a_dropped_ffmpeg_clip_leaves_no_file_and_no_child") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let src = frames(10);
    let sink = write_clip(&dir.path().join("out.mp4"), &src, &ffmpeg_cfg(H264Preset::Superfast));
    let pid = sink.encoder_pid().unwrap();
    assert!(alive(pid));
    drop(sink);
    assert!(!alive(pid), "ffmpeg {pid} outlived its clip");
    assert!(names_in(dir.path()).is_empty(), "left {:?}", names_in(dir.path()));
}

/// Ctrl-C at a terminal signals the whole foreground process group: ffmpeg, in a group of its
/// own, keeps encoding while ellitrack finishes the frame and closes the clip, which then holds
/// every frame done; no ffmpeg is left running.
#[test]
fn ctrl_c_closes_an_ffmpeg_clip_with_every_frame_done() {
    if !have_ffmpeg("ctrl_c_closes_an_ffmpeg_clip_with_every_frame_done") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut sc = Scenario::new(SynthOptions { frames: 400, seed: 9, ..SynthOptions::default() }).unwrap();
    sc.write_all(d, "clip.avi").unwrap();
    let first = std::fs::read_to_string(d.join("groundtruth_rect.txt")).unwrap().lines().next().unwrap().to_string();
    let mut cmd = std::process::Command::new(assert_cmd::cargo::cargo_bin("ellitrack"));
    cmd.current_dir(d)
        .args(["track", "clip.avi", "--init-box", &first, "--csv", "est.csv", "-o", "out.mp4", "-q"])
        .args(["--frames-dir", "png"])
        .stderr(std::process::Stdio::piped());
    std::os::unix::process::CommandExt::process_group(&mut cmd, 0);
    let child = cmd.spawn().unwrap();
    let start = std::time::Instant::now();
    while std::fs::read_dir(d.join("png")).map(|r| r.count()).unwrap_or(0) < 20 {
        assert!(start.elapsed().as_secs() < 60, "no progress");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // SAFETY: signalling the process group of our own child (it leads it).
    assert_eq!(unsafe { libc::kill(-(child.id() as libc::pid_t), libc::SIGINT) }, 0);
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(130), "{err}");
    let rows = csv_rows(&d.join("est.csv")).len();
    assert!((20..400).contains(&rows), "{rows} rows");
    let (decoded, _) = decode(&d.join("out.mp4"));
    assert_eq!(decoded.len(), rows, "the clip holds every frame done");
    assert!(!names_in(d).iter().any(|n| n.contains(".partial")), "left {:?}", names_in(d));
    // no process still has this folder's clip on its command line
    let marker = d.display().to_string();
    let stragglers: Vec<String> = std::fs::read_dir("/proc")
        .unwrap()
        .flatten()
        .filter_map(|e| std::fs::read(e.path().join("cmdline")).ok())
        .map(|c| String::from_utf8_lossy(&c).replace('\0', " "))
        .filter(|c| c.contains(&marker) && c.contains("libx264"))
        .collect();
    assert!(stragglers.is_empty(), "{stragglers:?}");
}
