//! H.264 clips through an `ffmpeg` child process: frames are converted to I420 here (OpenCV's
//! `cvtColor` is several times faster than ffmpeg's own BGR conversion) and piped raw to x264 at
//! a chosen preset; the file comes out yuv420p with its index first (`+faststart`), so a
//! browser plays it while it loads. OpenCV 4.6's writer offers no preset (it ignores
//! `OPENCV_FFMPEG_WRITER_OPTIONS` and refuses `VIDEOWRITER_PROP_QUALITY` for FFmpeg) and encodes
//! at x264's medium preset, which is what made the clip the bottleneck (README, *Measuring*).
//!
//! The child gets its own process group, so a Ctrl-C at the terminal reaches ellitrack only:
//! ellitrack finishes the current frame and closes the clip itself. Dropped unfinished (an
//! error, an interrupt, a panic), the child is killed and reaped before the caller removes the
//! temporary file.

use crate::config::OutputConfig;
use crate::error::{CvContext, Error, Result};
use opencv::core::{Mat, Size};
use opencv::imgproc;
use opencv::prelude::*;
use std::collections::HashMap;
use std::io::{Read, Write};
use std::path::Path;
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::{Mutex, OnceLock};
use std::thread::JoinHandle;

/// Whether `program` runs and has the libx264 encoder: `Ok(())` or why not (one line).
/// Asked once per program and process (a batch opens many clips).
pub fn ffmpeg_usable(program: &str) -> std::result::Result<(), String> {
    static SEEN: OnceLock<Mutex<HashMap<String, std::result::Result<(), String>>>> = OnceLock::new();
    let seen = SEEN.get_or_init(Default::default);
    if let Some(r) = seen.lock().expect("not poisoned").get(program) {
        return r.clone();
    }
    let r = probe(program);
    seen.lock().expect("not poisoned").insert(program.to_string(), r.clone());
    r
}

fn probe(program: &str) -> std::result::Result<(), String> {
    let out = Command::new(program)
        .args(["-hide_banner", "-loglevel", "error", "-h", "encoder=libx264"])
        .stdin(Stdio::null())
        .stderr(Stdio::null())
        .output();
    match out {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err(format!("{program} is not installed")),
        Err(e) => Err(format!("{program} does not run: {e}")),
        Ok(o) if String::from_utf8_lossy(&o.stdout).starts_with("Encoder libx264") => Ok(()),
        Ok(_) => Err(format!("{program} has no libx264 encoder")),
    }
}

/// The ffmpeg muxer for a clip extension that holds H.264; `None` for the others.
pub fn h264_container(path: &Path) -> Option<&'static str> {
    let ext = path.extension().map(|e| e.to_string_lossy().to_lowercase()).unwrap_or_default();
    match ext.as_str() {
        "mp4" | "m4v" => Some("mp4"),
        "mov" => Some("mov"),
        "mkv" => Some("matroska"),
        _ => None,
    }
}

/// Bytes of ffmpeg's standard error kept for the error message.
const STDERR_KEEP: usize = 16 * 1024;

/// A running `ffmpeg` that encodes the frames written to it into `out`.
pub struct FfmpegWriter {
    child: Child,
    stdin: Option<ChildStdin>,
    stderr: Option<JoinHandle<String>>,
    size: Size,
    i420: Mat,
    /// The user's target, for messages.
    name: String,
    program: String,
}

impl FfmpegWriter {
    /// Starts `ffmpeg` writing `out` (a temporary file; `target` names the clip in messages).
    /// Sides must be even (yuv420p).
    pub fn spawn(out: &Path, target: &Path, fps: f64, size: Size, cfg: &OutputConfig) -> Result<Self> {
        let name = target.display().to_string();
        let container = h264_container(target)
            .ok_or_else(|| Error::output(&name, "ffmpeg writes H.264 clips only (.mp4, .m4v, .mov, .mkv)"))?;
        if size.width < 2 || size.height < 2 || size.width % 2 == 1 || size.height % 2 == 1 {
            return Err(Error::output(
                &name,
                format!("H.264 (yuv420p) needs even frame sides, got {}x{}; try .avi (MJPG)", size.width, size.height),
            ));
        }
        let program = cfg.ffmpeg_program.clone();
        let mut cmd = Command::new(&program);
        cmd.args(["-hide_banner", "-nostdin", "-nostats", "-loglevel", "error", "-y"])
            .args(["-f", "rawvideo", "-pix_fmt", "yuv420p", "-video_size"])
            .arg(format!("{}x{}", size.width, size.height))
            .arg("-framerate")
            .arg(format!("{fps}"))
            .args(["-i", "pipe:0", "-an", "-c:v", "libx264", "-preset", cfg.h264_preset.name(), "-crf"])
            .arg(cfg.h264_crf.to_string())
            // OpenCV's BGR→I420 is BT.601 at TV range: say so, or a player may guess BT.709.
            .args(["-pix_fmt", "yuv420p", "-color_range", "tv", "-colorspace", "smpte170m"])
            .args(["-color_primaries", "smpte170m", "-color_trc", "smpte170m"]);
        if container != "matroska" {
            cmd.args(["-movflags", "+faststart"]);
        }
        cmd.args(["-f", container]).arg(out);
        cmd.stdin(Stdio::piped()).stdout(Stdio::null()).stderr(Stdio::piped());
        // Its own process group: a terminal's Ctrl-C goes to ellitrack, which closes the clip.
        std::os::unix::process::CommandExt::process_group(&mut cmd, 0);
        let mut child =
            cmd.spawn().map_err(|e| Error::output(&name, format!("cannot start the encoder {program}: {e}")))?;
        let stdin = child.stdin.take();
        let mut err = child.stderr.take().expect("piped");
        let stderr = std::thread::Builder::new()
            .name("ffmpeg-stderr".into())
            .spawn(move || {
                // Keep the tail only: the reason is the last thing ffmpeg says.
                let mut kept = Vec::new();
                let mut buf = [0u8; 4096];
                while let Ok(n) = err.read(&mut buf) {
                    if n == 0 {
                        break;
                    }
                    kept.extend_from_slice(&buf[..n]);
                    if kept.len() > 2 * STDERR_KEEP {
                        kept.drain(..kept.len() - STDERR_KEEP);
                    }
                }
                String::from_utf8_lossy(&kept).into_owned()
            })
            .ok();
        Ok(Self { child, stdin, stderr, size, i420: Mat::default(), name, program })
    }

    /// The child's process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Sends one BGR frame of the clip's size.
    pub fn write(&mut self, bgr: &Mat) -> Result<()> {
        debug_assert_eq!(bgr.size().ok(), Some(self.size));
        imgproc::cvt_color(bgr, &mut self.i420, imgproc::COLOR_BGR2YUV_I420, 0).cv(&self.name)?;
        let bytes = self.i420.data_bytes().cv(&self.name)?;
        let Some(stdin) = self.stdin.as_mut() else {
            return Err(Error::output(&self.name, "the encoder is closed"));
        };
        if let Err(e) = stdin.write_all(bytes) {
            // ffmpeg stopped reading: it has exited (or is about to); its reason beats EPIPE.
            self.stdin = None;
            let status = self.child.wait().ok();
            return Err(self.failure(status, &format!("the pipe to it broke ({e})")));
        }
        Ok(())
    }

    /// Closes the input and waits for ffmpeg to finish the file.
    pub fn finish(mut self) -> Result<()> {
        drop(self.stdin.take());
        let status =
            self.child.wait().map_err(|e| Error::output(&self.name, format!("waiting for the encoder: {e}")))?;
        if status.success() {
            if let Some(h) = self.stderr.take() {
                let _ = h.join();
            }
            return Ok(());
        }
        Err(self.failure(Some(status), "it failed"))
    }

    /// One line: what ffmpeg said last (its error), else how it ended.
    fn failure(&mut self, status: Option<std::process::ExitStatus>, fallback: &str) -> Error {
        let said = self.stderr.take().and_then(|h| h.join().ok()).unwrap_or_default();
        let reason = last_line(&said).map(str::to_string).unwrap_or_else(|| match status {
            Some(s) => format!("{fallback}: {s}"),
            None => fallback.to_string(),
        });
        Error::output(&self.name, format!("the H.264 encoder ({}) failed: {reason}", self.program))
    }
}

/// The last non-empty line of `text`, trimmed.
fn last_line(text: &str) -> Option<&str> {
    text.lines().map(str::trim).rfind(|l| !l.is_empty())
}

impl Drop for FfmpegWriter {
    fn drop(&mut self) {
        drop(self.stdin.take());
        // Unfinished (or finished: then this is a no-op): never leave a running or zombie child.
        if self.child.try_wait().ok().flatten().is_none() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
        if let Some(h) = self.stderr.take() {
            let _ = h.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn containers_and_last_lines() {
        assert_eq!(h264_container(Path::new("a.MP4")), Some("mp4"));
        assert_eq!(h264_container(Path::new("a.mkv")), Some("matroska"));
        assert_eq!(h264_container(Path::new("a.avi")), None);
        assert_eq!(last_line("a\n  b: no space left  \n\n"), Some("b: no space left"));
        assert_eq!(last_line("\n \n"), None);
    }

    #[test]
    fn a_missing_program_is_said_in_one_line() {
        let e = ffmpeg_usable("/nonexistent/ffmpeg-for-a-test").unwrap_err();
        assert!(e.contains("not installed") && !e.contains('\n'), "{e}");
    }
}
