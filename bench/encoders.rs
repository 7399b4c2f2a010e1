//! Candidate clip encoders, each after the same decode, for `bench/encode.sh`. Prints
//! `frames seconds fps`.
//!   encoders decode INPUT
//!   encoders cv INPUT OUT FOURCC [QUALITY]      OpenCV's writer (VIDEOWRITER_PROP_QUALITY if given)
//!   encoders pipe INPUT OUT PRESET [bgr|i420 [TUNE]]   an ffmpeg child fed raw frames over a pipe
//!   encoders sink INPUT OUT [ENCODER [PRESET]]  ellitrack's own clip writer with `[output]` settings

use ellitrack::io::video::{open_source, Frame, FrameSink, VideoSink};
use opencv::core::{Mat, Size, Vector};
use opencv::prelude::*;
use opencv::{imgproc, videoio};
use std::io::Write;
use std::process::{Command, Stdio};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let arg = |i: usize| args.get(i).map(String::as_str).ok_or(format!("missing argument {i}; see the file's header"));
    let mode = arg(1)?;
    let start = Instant::now();
    let mut src = open_source(arg(2)?, None)?;
    let fps = src.fps();
    let mut frame = Frame::default();
    let mut n = 0usize;
    let mut first = true;
    let mut cv: Option<videoio::VideoWriter> = None;
    let mut sink: Option<VideoSink> = None;
    let mut child: Option<std::process::Child> = None;
    let mut i420 = Mat::default();
    let raw_i420 = args.get(5).map(String::as_str) == Some("i420");
    while src.read(&mut frame)? {
        let size = Size::new(frame.image.cols(), frame.image.rows());
        if first {
            first = false;
            match mode {
                "decode" => {}
                "cv" => {
                    let c: Vec<char> = arg(4)?.chars().collect();
                    let fourcc = videoio::VideoWriter::fourcc(c[0], c[1], c[2], c[3])?;
                    let mut params = Vector::<i32>::new();
                    if args.get(6).map(String::as_str) == Some("hw") {
                        params.push(videoio::VIDEOWRITER_PROP_HW_ACCELERATION);
                        params.push(videoio::VIDEO_ACCELERATION_ANY);
                    }
                    let mut w = videoio::VideoWriter::new_with_params(arg(3)?, fourcc, fps, size, &params)?;
                    if !w.is_opened()? {
                        return Err("the OpenCV writer did not open".into());
                    }
                    if let Some(q) = args.get(5).filter(|q| *q != "-") {
                        let took = w.set(videoio::VIDEOWRITER_PROP_QUALITY, q.parse()?)?;
                        eprintln!("VIDEOWRITER_PROP_QUALITY={q} accepted: {took}");
                    }
                    if !params.is_empty() {
                        eprintln!("hw acceleration: {}", w.get(videoio::VIDEOWRITER_PROP_HW_ACCELERATION)?);
                    }
                    cv = Some(w);
                }
                "pipe" => {
                    let pix = if raw_i420 { "yuv420p" } else { "bgr24" };
                    let tune: &[&str] = match args.get(6) {
                        Some(t) => &["-tune", t],
                        None => &[],
                    };
                    let c = Command::new("ffmpeg")
                        .args(["-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", pix])
                        .args(["-s", &format!("{}x{}", size.width, size.height), "-r", &format!("{fps}")])
                        .args(["-i", "pipe:0", "-c:v", "libx264", "-preset", arg(4)?, "-pix_fmt", "yuv420p"])
                        .args(tune)
                        .args(["-movflags", "+faststart", arg(3)?])
                        .stdin(Stdio::piped())
                        .spawn()?;
                    child = Some(c);
                }
                "sink" => {
                    let mut cfg = ellitrack::config::OutputConfig::default();
                    if let Some(e) = args.get(4) {
                        cfg.encoder = toml::Value::String(e.clone()).try_into()?;
                    }
                    if let Some(p) = args.get(5) {
                        cfg.h264_preset = p.parse()?;
                    }
                    sink = Some(VideoSink::create_with(std::path::Path::new(arg(3)?), fps, size, &cfg)?);
                }
                m => return Err(format!("unknown mode {m}").into()),
            }
        }
        if let Some(w) = cv.as_mut() {
            w.write(&frame.image)?;
        }
        if let Some(c) = child.as_mut() {
            let stdin = c.stdin.as_mut().expect("piped");
            if raw_i420 {
                imgproc::cvt_color(&frame.image, &mut i420, imgproc::COLOR_BGR2YUV_I420, 0)?;
                stdin.write_all(i420.data_bytes()?)?;
            } else {
                stdin.write_all(frame.image.data_bytes()?)?;
            }
        }
        if let Some(s) = sink.as_mut() {
            s.write(&frame.image)?;
        }
        n += 1;
    }
    if let Some(mut w) = cv {
        w.release()?;
    }
    if let Some(mut c) = child {
        drop(c.stdin.take());
        let st = c.wait()?;
        if !st.success() {
            return Err(format!("ffmpeg failed: {st}").into());
        }
    }
    if let Some(s) = sink {
        Box::new(s).finish()?;
    }
    let secs = start.elapsed().as_secs_f64();
    println!("{n} {secs:.3} {:.1}", n as f64 / secs);
    Ok(())
}
