//! The floors ellitrack's speed is measured against, on the same clip and machine:
//! `decode INPUT` reads every frame; `transcode INPUT OUT` reads and writes every frame with the
//! same writer ellitrack uses (codec from OUT's extension). Prints `frames seconds fps`.

use ellitrack::io::video::{open_source, Frame, FrameSink, VideoSink};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let (mode, input) = match args.as_slice() {
        [_, m, i, ..] => (m.as_str(), i.as_str()),
        _ => return Err("usage: floor decode INPUT | floor transcode INPUT OUT".into()),
    };
    let start = Instant::now();
    let mut src = open_source(input, None)?;
    let mut frame = Frame::default();
    let mut n = 0usize;
    let mut sink: Option<VideoSink> = None;
    while src.read(&mut frame)? {
        if mode == "transcode" {
            if sink.is_none() {
                let out = args.get(3).ok_or("transcode needs OUT")?;
                let size = opencv::core::Size::new(
                    opencv::prelude::MatTraitConst::cols(&frame.image),
                    opencv::prelude::MatTraitConst::rows(&frame.image),
                );
                sink = Some(VideoSink::create(std::path::Path::new(out), src.fps(), size)?);
            }
            sink.as_mut().expect("opened").write(&frame.image)?;
        }
        n += 1;
    }
    if let Some(s) = sink {
        Box::new(s).finish()?;
    }
    let secs = start.elapsed().as_secs_f64();
    println!("{n} {secs:.3} {:.1}", n as f64 / secs);
    Ok(())
}
