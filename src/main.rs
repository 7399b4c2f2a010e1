//! The `ellitrack` binary: parse, run, print the error chain once, map it to an exit code.

use clap::Parser;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

fn main() -> ExitCode {
    // FFmpeg's own log lines ("moov atom not found", …) would repeat our one-line error in its
    // words; keep them off unless the user asked for them.
    if std::env::var_os("OPENCV_FFMPEG_LOGLEVEL").is_none() {
        std::env::set_var("OPENCV_FFMPEG_LOGLEVEL", "-8");
    }
    let cli = ellitrack::cli::Cli::parse();
    let interrupt = Arc::new(AtomicBool::new(false));
    let presses = Arc::new(AtomicUsize::new(0));
    {
        let interrupt = interrupt.clone();
        let _ = ctrlc::set_handler(move || {
            if presses.fetch_add(1, Ordering::SeqCst) == 0 {
                eprintln!("\ninterrupt: finishing the current frame and closing the outputs (Ctrl-C again to abort)");
                interrupt.store(true, Ordering::SeqCst);
            } else {
                // Only temporary (hidden .partial) files can be left; no final name is written.
                std::process::exit(130);
            }
        });
    }
    match ellitrack::cli::run(cli, &interrupt) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
