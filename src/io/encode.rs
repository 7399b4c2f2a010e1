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

/// Largest `moov` box [`faststart`] moves (it is read into memory).
const MAX_MOOV_BYTES: u64 = 64 << 20;

/// Writes `out`: the ISO BMFF file `input` with its index (`moov`) moved before the media data
/// (`mdat`), its chunk offsets (`stco`, `co64`) shifted to match — what ffmpeg's `+faststart`
/// does, for the clips OpenCV's writer makes (index last), so a browser starts playing before
/// the whole file has loaded. `Ok(false)`, and no `out`, when there is nothing to move (or a
/// 32-bit offset would overflow).
pub fn faststart(input: &Path, out: &Path) -> std::io::Result<bool> {
    use std::io::{Seek, SeekFrom};
    let mut f = std::fs::File::open(input)?;
    let len = f.metadata()?.len();
    let (mut pos, mut mdat, mut moov) = (0u64, None, None);
    while pos + 8 <= len {
        f.seek(SeekFrom::Start(pos))?;
        let mut h = [0u8; 16];
        f.read_exact(&mut h[..8])?;
        let mut size = u32::from_be_bytes(h[..4].try_into().expect("4 bytes")) as u64;
        let header = if size == 1 {
            f.read_exact(&mut h[8..])?;
            size = u64::from_be_bytes(h[8..].try_into().expect("8 bytes"));
            16
        } else {
            if size == 0 {
                size = len - pos;
            }
            8
        };
        if size < header || pos + size > len {
            return Ok(false);
        }
        match &h[4..8] {
            b"mdat" if mdat.is_none() => mdat = Some(pos),
            b"moov" => moov = Some((pos, size)),
            _ => {}
        }
        pos += size;
    }
    let (Some(mdat), Some((moov_at, moov_len))) = (mdat, moov) else { return Ok(false) };
    if moov_at < mdat || moov_len > MAX_MOOV_BYTES {
        return Ok(false);
    }
    let mut index = vec![0u8; moov_len as usize];
    f.seek(SeekFrom::Start(moov_at))?;
    f.read_exact(&mut index)?;
    // Everything from the first mdat up to the old index moves down by the index's length.
    let shift = |o: u64| if (mdat..moov_at).contains(&o) { o + moov_len } else { o };
    if !shift_chunk_offsets(&mut index[8..], &shift) {
        return Ok(false);
    }
    let mut w = std::io::BufWriter::new(std::fs::File::create(out)?);
    let copy = |f: &mut std::fs::File, from: u64, to: u64, w: &mut std::io::BufWriter<std::fs::File>| {
        f.seek(SeekFrom::Start(from))?;
        std::io::copy(&mut Read::by_ref(f).take(to - from), w).map(|_| ())
    };
    let written = (|| {
        copy(&mut f, 0, mdat, &mut w)?;
        w.write_all(&index)?;
        copy(&mut f, mdat, moov_at, &mut w)?;
        copy(&mut f, moov_at + moov_len, len, &mut w)?;
        w.into_inner().map_err(|e| e.into_error())?.sync_all()
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_file(out);
        return Err(e);
    }
    Ok(true)
}

/// Rewrites every `stco`/`co64` entry in the boxes of `body` (a container's contents) through
/// `shift`; false when an entry no longer fits its 32 bits or a box is malformed.
fn shift_chunk_offsets(body: &mut [u8], shift: &dyn Fn(u64) -> u64) -> bool {
    let mut i = 0usize;
    while i + 8 <= body.len() {
        let size = u32::from_be_bytes(body[i..i + 4].try_into().expect("4 bytes")) as usize;
        if size < 8 || i + size > body.len() {
            return false;
        }
        let kind: [u8; 4] = body[i + 4..i + 8].try_into().expect("4 bytes");
        let inner = &mut body[i + 8..i + size];
        let ok = match &kind {
            b"trak" | b"mdia" | b"minf" | b"stbl" => shift_chunk_offsets(inner, shift),
            b"stco" | b"co64" => {
                let wide = &kind == b"co64";
                let width = if wide { 8 } else { 4 };
                let n = inner.get(4..8).map(|c| u32::from_be_bytes(c.try_into().expect("4 bytes")) as usize);
                match n.filter(|n| 8 + n * width <= inner.len()) {
                    None => false,
                    Some(n) => (0..n).all(|k| {
                        let e = &mut inner[8 + k * width..8 + (k + 1) * width];
                        let old = if wide {
                            u64::from_be_bytes(e.try_into().expect("8 bytes"))
                        } else {
                            u32::from_be_bytes(e.try_into().expect("4 bytes")) as u64
                        };
                        let v = shift(old);
                        if wide {
                            e.copy_from_slice(&v.to_be_bytes());
                        } else if let Ok(v) = u32::try_from(v) {
                            e.copy_from_slice(&v.to_be_bytes());
                        } else {
                            return false;
                        }
                        true
                    }),
                }
            }
            _ => true,
        };
        if !ok {
            return false;
        }
        i += size;
    }
    true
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
