//! Frame sources (video file, image folder, printf pattern, camera) and sinks (annotated clip,
//! PNG folder). Sources need not know their length. Everything OpenCV-video-facing is here.

use crate::config::{ClipEncoder, OutputConfig};
use crate::error::{CvContext, Error, Result};
use crate::io::output::{claim_partial, partial_path};
use opencv::core::{Mat, Size};
use opencv::prelude::*;
use opencv::{imgcodecs, imgproc, videoio};
use std::path::{Path, PathBuf};

/// One input frame: 0-based index, time in seconds from the source, BGR 8-bit pixels.
#[derive(Debug, Default)]
pub struct Frame {
    pub index: usize,
    pub time_s: f64,
    pub image: Mat,
}

impl Frame {
    pub fn new(index: usize, time_s: f64, image: Mat) -> Self {
        Self { index, time_s, image }
    }
}

/// Anything that yields frames in order (on its own thread, hence `Send`).
pub trait FrameSource: Send {
    /// Reads the next frame into `frame` (reusing its buffer); `Ok(false)` at the end.
    fn read(&mut self, frame: &mut Frame) -> Result<bool>;
    /// Frames per second (from the source, or given).
    fn fps(&self) -> f64;
    /// Number of frames, when the source knows it.
    fn len_hint(&self) -> Option<usize>;
}

/// Anything that consumes annotated frames; `finish` makes the output complete.
pub trait FrameSink: Send {
    fn write(&mut self, image: &Mat) -> Result<()>;
    fn finish(self: Box<Self>) -> Result<()>;
    /// The codec written, for a clip.
    fn codec(&self) -> Option<&str> {
        None
    }
}

/// Default frame rate for inputs that carry none (image folders, patterns).
pub const DEFAULT_FPS: f64 = 30.0;

/// Opens INPUT as DESIGN.md §6 describes: `camera:N`, a printf pattern, a folder, or a video file.
pub fn open_source(input: &str, fps: Option<f64>) -> Result<Box<dyn FrameSource>> {
    if let Some(n) = input.strip_prefix("camera:") {
        let idx: i32 =
            n.parse().map_err(|_| Error::input(input, "expected camera:N with N a device number, e.g. camera:0"))?;
        return Ok(Box::new(CaptureSource::camera(idx, fps)?));
    }
    if input.contains('%') {
        return Ok(Box::new(ImageListSource::pattern(input, fps)?));
    }
    let path = Path::new(input);
    if !path.exists() {
        return Err(Error::input(input, "no such file or folder"));
    }
    if path.is_dir() {
        return Ok(Box::new(ImageListSource::folder(path, fps)?));
    }
    Ok(Box::new(CaptureSource::file(path, fps)?))
}

/// Video files and cameras through `cv::VideoCapture`.
pub struct CaptureSource {
    cap: videoio::VideoCapture,
    name: String,
    fps: f64,
    len: Option<usize>,
    next_index: usize,
    pending: Option<Mat>,
    /// The user gave the rate: times are index ÷ fps, whatever the container says.
    fps_given: bool,
    /// The previous frame's time, s.
    last_time_s: Option<f64>,
    /// The container's timestamps were missing or not increasing (said once).
    warned_time: bool,
}

impl CaptureSource {
    pub fn file(path: &Path, fps: Option<f64>) -> Result<Self> {
        let name = path.display().to_string();
        let meta = std::fs::metadata(path).map_err(|e| Error::input(&name, format!("cannot read: {e}")))?;
        if meta.len() == 0 {
            return Err(Error::input(&name, "the file is empty"));
        }
        std::fs::File::open(path).map_err(|e| Error::input(&name, format!("cannot read: {e}")))?;
        let cap = quietly(|| videoio::VideoCapture::from_file(&name, videoio::CAP_ANY)).cv(&name)?;
        if !cap.is_opened().cv(&name)? {
            return Err(Error::input(&name, "not a video OpenCV can open (unknown or damaged format)"));
        }
        if let Some(n) = crate::io::streams::video_streams(path).filter(|&n| n > 1) {
            log::info!("{name} holds {n} video streams; reading the first");
        }
        let mut s = Self::from_capture(cap, name.clone(), fps)?;
        // Decode one frame now so that a file that opens but does not decode fails here.
        let mut first = Mat::default();
        let ok = quietly(|| s.cap.read(&mut first)).cv(&name)?;
        if !ok || first.empty() {
            return Err(Error::input(&name, "the video holds no decodable frame"));
        }
        s.pending = Some(first);
        Ok(s)
    }

    pub fn camera(index: i32, fps: Option<f64>) -> Result<Self> {
        let name = format!("camera:{index}");
        let cap = quietly(|| videoio::VideoCapture::new(index, videoio::CAP_ANY)).cv(&name)?;
        if !cap.is_opened().cv(&name)? {
            return Err(Error::input(&name, "no such camera device, or it cannot be opened"));
        }
        let mut s = Self::from_capture(cap, name, fps)?;
        s.len = None;
        Ok(s)
    }

    fn from_capture(cap: videoio::VideoCapture, name: String, fps: Option<f64>) -> Result<Self> {
        let src_fps = cap.get(videoio::CAP_PROP_FPS).cv(&name)?;
        let fps_given = fps.is_some();
        let fps =
            fps.unwrap_or(if src_fps.is_finite() && src_fps > 0.0 && src_fps < 1000.0 { src_fps } else { DEFAULT_FPS });
        let n = cap.get(videoio::CAP_PROP_FRAME_COUNT).cv(&name)?;
        let len = (n.is_finite() && n > 0.0).then_some(n as usize);
        Ok(Self { fps_given, cap, name, fps, len, next_index: 0, pending: None, last_time_s: None, warned_time: false })
    }
}

impl CaptureSource {
    /// The frame just read's own time (a variable frame rate is kept), s: the container's
    /// timestamp, unless the user gave the rate; index ÷ fps where timestamps are missing or do
    /// not increase (said once, on standard error).
    fn frame_time(&mut self) -> f64 {
        let nominal = self.next_index as f64 / self.fps;
        if self.fps_given || self.len.is_none() {
            return nominal;
        }
        let ms = self.cap.get(videoio::CAP_PROP_POS_MSEC).unwrap_or(f64::NAN);
        let t = ms / 1000.0;
        let fine = t.is_finite() && t >= 0.0 && self.last_time_s.map(|p| t > p).unwrap_or(true);
        if fine {
            return t;
        }
        if !self.warned_time {
            self.warned_time = true;
            log::warn!(
                "{}: frame {} has no increasing timestamp; times follow {:.3} fps from there",
                self.name,
                self.next_index + 1,
                self.fps
            );
        }
        self.last_time_s.map(|p| p + 1.0 / self.fps).unwrap_or(nominal)
    }
}

impl FrameSource for CaptureSource {
    fn read(&mut self, frame: &mut Frame) -> Result<bool> {
        if let Some(first) = self.pending.take() {
            frame.image = first;
        } else {
            let ok = quietly(|| self.cap.read(&mut frame.image)).cv(&self.name)?;
            if !ok || frame.image.empty() {
                return Ok(false);
            }
        }
        to_bgr8(&mut frame.image, &self.name)?;
        frame.index = self.next_index;
        frame.time_s = self.frame_time();
        self.last_time_s = Some(frame.time_s);
        self.next_index += 1;
        Ok(true)
    }
    fn fps(&self) -> f64 {
        self.fps
    }
    fn len_hint(&self) -> Option<usize> {
        self.len
    }
}

/// Image files read one by one: a folder (in natural order, 2 before 10; OTB's `img/` subfolder is entered)
/// or a printf pattern such as `img/%04d.jpg` (first index 0 or 1, up to the first gap).
pub struct ImageListSource {
    files: Vec<PathBuf>,
    fps: f64,
    next: usize,
}

const IMAGE_EXTENSIONS: [&str; 8] = ["jpg", "jpeg", "png", "bmp", "tif", "tiff", "webp", "pgm"];

impl ImageListSource {
    pub fn folder(dir: &Path, fps: Option<f64>) -> Result<Self> {
        let name = dir.display().to_string();
        let mut dir = dir.to_path_buf();
        let list = |d: &Path| -> Result<Vec<PathBuf>> {
            let mut v: Vec<PathBuf> = std::fs::read_dir(d)
                .map_err(|e| Error::input(d.display(), format!("cannot list the folder: {e}")))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    p.is_file()
                        && p.extension()
                            .map(|e| IMAGE_EXTENSIONS.contains(&e.to_string_lossy().to_lowercase().as_str()))
                            .unwrap_or(false)
                })
                .collect();
            // Natural order: numbers compare as numbers, so 2.png comes before 10.png.
            v.sort_by(|a, b| natord::compare(&a.to_string_lossy(), &b.to_string_lossy()));
            Ok(v)
        };
        let mut files = list(&dir)?;
        if files.is_empty() && dir.join("img").is_dir() {
            dir = dir.join("img");
            files = list(&dir)?;
        }
        if files.is_empty() {
            return Err(Error::input(
                &name,
                format!("the folder holds no image files ({})", IMAGE_EXTENSIONS.join(", ")),
            ));
        }
        Ok(Self { files, fps: fps.unwrap_or(DEFAULT_FPS), next: 0 })
    }

    pub fn pattern(pattern: &str, fps: Option<f64>) -> Result<Self> {
        let fmt = PrintfIndex::parse(pattern)
            .ok_or_else(|| Error::input(pattern, "a pattern must hold exactly one %d or %0Nd, e.g. img/%04d.jpg"))?;
        let start = [0usize, 1].into_iter().find(|&i| Path::new(&fmt.format(i)).is_file());
        let Some(start) = start else {
            return Err(Error::input(
                pattern,
                format!("no frame found ({} or {} missing)", fmt.format(0), fmt.format(1)),
            ));
        };
        let files: Vec<PathBuf> = (start..).map(|i| PathBuf::from(fmt.format(i))).take_while(|p| p.is_file()).collect();
        Ok(Self { files, fps: fps.unwrap_or(DEFAULT_FPS), next: 0 })
    }
}

impl FrameSource for ImageListSource {
    fn read(&mut self, frame: &mut Frame) -> Result<bool> {
        let Some(path) = self.files.get(self.next) else {
            return Ok(false);
        };
        let p = path.display().to_string();
        frame.image = imgcodecs::imread(&p, imgcodecs::IMREAD_COLOR).cv(&p)?;
        if frame.image.empty() {
            return Err(Error::input(&p, "not an image OpenCV can read"));
        }
        frame.index = self.next;
        frame.time_s = self.next as f64 / self.fps;
        self.next += 1;
        Ok(true)
    }
    fn fps(&self) -> f64 {
        self.fps
    }
    fn len_hint(&self) -> Option<usize> {
        Some(self.files.len())
    }
}

/// A printf pattern with one integer conversion (`%d`, `%4d`, `%04d`).
#[derive(Debug, Clone, PartialEq)]
pub struct PrintfIndex {
    prefix: String,
    suffix: String,
    width: usize,
    zero: bool,
}

impl PrintfIndex {
    pub fn parse(p: &str) -> Option<Self> {
        let start = p.find('%')?;
        let rest = &p[start + 1..];
        let zero = rest.starts_with('0');
        let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
        let after = &rest[digits.len()..];
        let suffix = after.strip_prefix('d')?;
        if suffix.contains('%') {
            return None;
        }
        Some(Self {
            prefix: p[..start].to_string(),
            suffix: suffix.to_string(),
            width: digits.parse().unwrap_or(0),
            zero,
        })
    }

    pub fn format(&self, i: usize) -> String {
        if self.zero {
            format!("{}{:0w$}{}", self.prefix, i, self.suffix, w = self.width)
        } else {
            format!("{}{:w$}{}", self.prefix, i, self.suffix, w = self.width)
        }
    }
}

/// Converts grey or BGRA frames to BGR in place.
fn to_bgr8(img: &mut Mat, name: &str) -> Result<()> {
    let code = match img.channels() {
        3 => return Ok(()),
        1 => imgproc::COLOR_GRAY2BGR,
        4 => imgproc::COLOR_BGRA2BGR,
        c => return Err(Error::input(name, format!("frames with {c} channels are not supported"))),
    };
    let mut out = Mat::default();
    imgproc::cvt_color(img, &mut out, code, 0).cv(name)?;
    *img = out;
    Ok(())
}

/// Runs an OpenCV call with its logging silenced (a failed probe of a codec or a file would
/// otherwise print internal warnings); our own error says what went wrong.
pub fn quietly<T>(f: impl FnOnce() -> T) -> T {
    let prev = opencv::core::set_log_level(opencv::core::LogLevel::LOG_LEVEL_SILENT).ok();
    let out = f();
    if let Some(prev) = prev {
        let _ = opencv::core::set_log_level(prev);
    }
    out
}

/// The fourcc codes tried, in order, for an output extension.
pub fn codecs_for(path: &Path) -> Result<&'static [&'static str]> {
    let ext = path.extension().map(|e| e.to_string_lossy().to_lowercase()).unwrap_or_default();
    Ok(match ext.as_str() {
        "mp4" | "m4v" | "mov" => &["avc1", "mp4v"],
        "avi" => &["MJPG"],
        "mkv" => &["avc1", "mp4v", "MJPG"],
        _ => return Err(Error::output(path.display(), "unsupported clip extension; use .mp4, .avi or .mkv")),
    })
}

/// Frames between checks of the clip's free disk space.
const DISK_CHECK_EVERY: usize = 16;
/// Free space below which a clip is not written on, bytes.
const MIN_FREE_BYTES: u64 = 64 * 1024;

/// An annotated clip written to a temporary name and renamed into place on `finish`.
pub struct VideoSink {
    /// `None` once closed.
    writer: Option<Writer>,
    target: PathBuf,
    tmp: PathBuf,
    size: Size,
    fourcc: String,
    finished: bool,
    /// Frames handed to the writer.
    written: usize,
}

/// Who encodes: OpenCV's writer, or an `ffmpeg` child for H.264 (`src/encode.rs`).
enum Writer {
    OpenCv(videoio::VideoWriter),
    Ffmpeg(crate::io::encode::FfmpegWriter),
}

/// Checks, before any work, that a clip can be written to `target` with `cfg`: a known
/// extension, and ffmpeg present when `encoder = "ffmpeg"` asks for it.
pub fn check_clip_target(target: &Path, cfg: &OutputConfig) -> Result<()> {
    codecs_for(target)?;
    if cfg.encoder == ClipEncoder::Ffmpeg && crate::io::encode::h264_container(target).is_some() {
        crate::io::encode::ffmpeg_usable(&cfg.ffmpeg_program).map_err(|why| ffmpeg_required(target, &why))?;
    }
    Ok(())
}

fn ffmpeg_required(target: &Path, why: &str) -> Error {
    Error::output(
        target.display(),
        format!("[output] encoder = \"ffmpeg\", but {why}; install it (Debian: apt-get install ffmpeg) or set encoder = \"auto\""),
    )
}

impl VideoSink {
    /// A clip with the default `[output]` settings.
    pub fn create(target: &Path, fps: f64, size: Size) -> Result<Self> {
        Self::create_with(target, fps, size, &OutputConfig::default())
    }

    /// A clip encoded as `cfg` says: H.264 extensions through ffmpeg when `cfg.encoder` allows
    /// it and ffmpeg is there (else OpenCV's writer, said once per run), the rest through OpenCV.
    pub fn create_with(target: &Path, fps: f64, size: Size, cfg: &OutputConfig) -> Result<Self> {
        let codecs = codecs_for(target)?;
        let tmp = claim_partial(target);
        let tmp_s = tmp.display().to_string();
        let name = target.display().to_string();
        if let Some(parent) = target.parent().filter(|p| !p.as_os_str().is_empty()) {
            if !parent.is_dir() {
                return Err(Error::output(&name, "the output folder does not exist"));
            }
        }
        let sink = |writer, fourcc: &str| Self {
            writer: Some(writer),
            target: target.to_path_buf(),
            tmp: tmp.clone(),
            size,
            fourcc: fourcc.to_string(),
            finished: false,
            written: 0,
        };
        if crate::io::encode::h264_container(target).is_some() && cfg.encoder != ClipEncoder::Opencv {
            match crate::io::encode::ffmpeg_usable(&cfg.ffmpeg_program) {
                Ok(()) => {
                    let w = crate::io::encode::FfmpegWriter::spawn(&tmp, target, fps, size, cfg)?;
                    return Ok(sink(Writer::Ffmpeg(w), "avc1"));
                }
                Err(why) if cfg.encoder == ClipEncoder::Ffmpeg => return Err(ffmpeg_required(target, &why)),
                Err(why) => warn_opencv_h264(&why),
            }
        }
        for code in codecs {
            let c: Vec<char> = code.chars().collect();
            let fourcc = videoio::VideoWriter::fourcc(c[0], c[1], c[2], c[3]).cv(&name)?;
            let writer = quietly(|| videoio::VideoWriter::new(&tmp_s, fourcc, fps, size, true)).cv(&name);
            if let Ok(w) = writer {
                if w.is_opened().unwrap_or(false) {
                    return Ok(sink(Writer::OpenCv(w), code));
                }
            }
            let _ = std::fs::remove_file(&tmp);
        }
        Err(Error::output(
            &name,
            format!(
                "cannot open a video writer for {}x{} frames (tried {}): {}",
                size.width,
                size.height,
                codecs.join(", "),
                if size.width < 16 || size.height < 16 || size.width % 2 == 1 || size.height % 2 == 1 {
                    "these codecs refuse frames this small or with odd sides; try .avi (MJPG)"
                } else {
                    "is the folder writable?"
                }
            ),
        ))
    }

    /// The codec that opened.
    pub fn fourcc(&self) -> &str {
        &self.fourcc
    }

    /// The ffmpeg child's process id, when ffmpeg encodes (for diagnostics and tests).
    pub fn encoder_pid(&self) -> Option<u32> {
        match &self.writer {
            Some(Writer::Ffmpeg(w)) => Some(w.pid()),
            _ => None,
        }
    }

    /// Which encoder writes the clip: `ffmpeg` or `opencv`.
    pub fn encoder(&self) -> &'static str {
        match self.writer {
            Some(Writer::Ffmpeg(_)) => "ffmpeg",
            _ => "opencv",
        }
    }
}

/// Says once per process that H.264 falls back to OpenCV's (slower) writer, and why.
fn warn_opencv_h264(why: &str) {
    static SAID: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
    if !SAID.swap(true, std::sync::atomic::Ordering::Relaxed) {
        log::warn!(
            "{why}, so H.264 clips are written by OpenCV's slower encoder (apt-get install ffmpeg, or set [output] encoder = \"opencv\" to silence this)"
        );
    }
}

impl FrameSink for VideoSink {
    fn codec(&self) -> Option<&str> {
        Some(&self.fourcc)
    }

    fn write(&mut self, image: &Mat) -> Result<()> {
        // The writer swallows write errors: look at the disk now and then instead, so a full one
        // stops the run at the frame it filled up, not after the whole clip.
        if self.written.is_multiple_of(DISK_CHECK_EVERY) {
            let folder = self.tmp.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
            if crate::io::output::free_bytes(folder).is_some_and(|b| b < MIN_FREE_BYTES) {
                return Err(Error::output(
                    self.target.display(),
                    format!(
                        "the disk is full (under {} KB free after {} frames); nothing was written",
                        MIN_FREE_BYTES / 1024,
                        self.written
                    ),
                ));
            }
        }
        let s = image.size().cv("frame size")?;
        if s != self.size {
            return Err(Error::output(
                self.target.display(),
                format!("frame size changed from {}x{} to {}x{}", self.size.width, self.size.height, s.width, s.height),
            ));
        }
        match &mut self.writer {
            Some(Writer::OpenCv(w)) => w.write(image).cv(&self.target.display().to_string())?,
            Some(Writer::Ffmpeg(w)) => w.write(image)?,
            None => return Err(Error::output(self.target.display(), "the clip is closed")),
        }
        self.written += 1;
        Ok(())
    }

    fn finish(mut self: Box<Self>) -> Result<()> {
        match self.writer.take() {
            Some(Writer::OpenCv(mut w)) => {
                w.release().cv(&self.target.display().to_string())?;
                self.move_index_first()?;
            }
            Some(Writer::Ffmpeg(w)) => w.finish()?,
            None => {}
        }
        // OpenCV's writer swallows write errors (a full disk gives a clip without its index):
        // the finished file must open and hold every frame before it takes the target's name.
        let readable = readable_frames(&self.tmp);
        if readable < self.written {
            return Err(Error::output(
                self.target.display(),
                format!(
                    "the clip came out incomplete ({readable} of {} frames readable; is the disk full?); nothing was written",
                    self.written
                ),
            ));
        }
        std::fs::rename(&self.tmp, &self.target)
            .map_err(|e| Error::output(self.target.display(), format!("cannot move the clip into place: {e}")))?;
        self.finished = true;
        Ok(())
    }
}

impl VideoSink {
    /// OpenCV writes an mp4/mov index last; move it first, as ffmpeg's `+faststart` does.
    fn move_index_first(&self) -> Result<()> {
        let ext = self.target.extension().map(|e| e.to_string_lossy().to_lowercase()).unwrap_or_default();
        if !matches!(ext.as_str(), "mp4" | "m4v" | "mov") {
            return Ok(());
        }
        // `.NAME.moov.partial-PID.EXT`: a stale one is removed like the clip's own.
        let name = self.tmp.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let moved = self.tmp.with_file_name(name.replacen(".partial-", ".moov.partial-", 1));
        let done = crate::io::encode::faststart(&self.tmp, &moved).map_err(|e| {
            let _ = std::fs::remove_file(&moved);
            Error::output(self.target.display(), format!("cannot move the clip's index first: {e}"))
        })?;
        if done {
            std::fs::rename(&moved, &self.tmp).map_err(|e| {
                let _ = std::fs::remove_file(&moved);
                Error::output(self.target.display(), format!("cannot move the clip's index first: {e}"))
            })?;
        }
        Ok(())
    }
}

/// Frames a finished clip says it holds (its index, so no decoding); 0 when it does not open.
fn readable_frames(path: &Path) -> usize {
    let Ok(mut cap) = quietly(|| videoio::VideoCapture::from_file(path, videoio::CAP_ANY)) else {
        return 0;
    };
    if !cap.is_opened().unwrap_or(false) {
        return 0;
    }
    let n = cap.get(videoio::CAP_PROP_FRAME_COUNT).unwrap_or(0.0);
    let n = if n.is_finite() && n > 0.0 { n.round() as usize } else { 0 };
    // An index without frames behind it: the last one must decode.
    if n > 0 {
        let mut m = Mat::default();
        let _ = cap.set(videoio::CAP_PROP_POS_FRAMES, (n - 1) as f64);
        if !cap.read(&mut m).unwrap_or(false) || m.empty() {
            return n - 1;
        }
    }
    n
}

impl Drop for VideoSink {
    fn drop(&mut self) {
        if !self.finished {
            match self.writer.take() {
                Some(Writer::OpenCv(mut w)) => {
                    let _ = w.release();
                }
                // Dropping it kills and reaps the child before its file is removed.
                Some(Writer::Ffmpeg(w)) => drop(w),
                None => {}
            }
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// PNG frames `frame_000001.png…` (1-based, like the CSV), written with the `image` crate; each
/// file is written under a temporary name and renamed.
pub struct PngDirSink {
    dir: PathBuf,
    next: usize,
    rgb: Mat,
}

impl PngDirSink {
    pub fn create(dir: &Path) -> Result<Self> {
        std::fs::create_dir_all(dir)
            .map_err(|e| Error::output(dir.display(), format!("cannot create the folder: {e}")))?;
        crate::io::output::remove_stale_partials(dir, "frame_", ".png");
        Ok(Self { dir: dir.to_path_buf(), next: 1, rgb: Mat::default() })
    }
}

/// Copies a BGR `Mat` into an RGB image buffer.
pub fn mat_to_rgb_image(bgr: &Mat, scratch: &mut Mat) -> Result<image::RgbImage> {
    imgproc::cvt_color(bgr, scratch, imgproc::COLOR_BGR2RGB, 0).cv("converting a frame to RGB")?;
    let (w, h) = (scratch.cols() as u32, scratch.rows() as u32);
    let bytes = if scratch.is_continuous() {
        scratch.data_bytes().cv("reading frame pixels")?.to_vec()
    } else {
        scratch.try_clone().cv("copying a frame")?.data_bytes().cv("reading frame pixels")?.to_vec()
    };
    image::RgbImage::from_raw(w, h, bytes).ok_or_else(|| Error::Internal("frame buffer size mismatch".into()))
}

impl FrameSink for PngDirSink {
    fn write(&mut self, image: &Mat) -> Result<()> {
        let img = mat_to_rgb_image(image, &mut self.rgb)?;
        let target = self.dir.join(format!("frame_{:06}.png", self.next));
        let tmp = partial_path(&target);
        if let Err(e) = img.save_with_format(&tmp, image::ImageFormat::Png) {
            // A full disk must not leave a half-written frame behind.
            let _ = std::fs::remove_file(&tmp);
            let msg = match e {
                image::ImageError::IoError(io) => io.to_string(),
                other => other.to_string(),
            };
            return Err(Error::output(target.display(), format!("cannot write the frame: {msg}")));
        }
        std::fs::rename(&tmp, &target).map_err(|e| Error::output(target.display(), e.to_string()))?;
        self.next += 1;
        Ok(())
    }
    fn finish(self: Box<Self>) -> Result<()> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn printf_patterns() {
        let p = PrintfIndex::parse("img/%04d.jpg").unwrap();
        assert_eq!(p.format(7), "img/0007.jpg");
        let p = PrintfIndex::parse("f%d.png").unwrap();
        assert_eq!(p.format(12), "f12.png");
        assert!(PrintfIndex::parse("img/%s.jpg").is_none());
        assert!(PrintfIndex::parse("a%d%d").is_none());
    }

    #[test]
    fn codec_from_extension() {
        assert_eq!(codecs_for(Path::new("a.avi")).unwrap(), &["MJPG"]);
        assert_eq!(codecs_for(Path::new("a.MP4")).unwrap()[0], "avc1");
        assert!(codecs_for(Path::new("a.gif")).is_err());
    }
}
