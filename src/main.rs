//! The `ellitrack` binary: parse, run, print the error chain once, map it to an exit code.

mod cli;

use clap::Parser;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

/// SIGINT (Ctrl-C), SIGTERM (a scheduler's or `kill`'s stop) and SIGHUP (a closed terminal) all
/// finish the current frame and close every output for the frames done; a second one aborts
/// (leaving only hidden temporary files, never a final name). Either way the exit code is
/// 128 + the signal's number (130, 143, 129), so a script can tell an interrupted run from a
/// complete one.
fn install_signal_handlers(interrupt: &Arc<AtomicBool>, which: &Arc<AtomicUsize>) -> std::io::Result<()> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    for sig in [SIGINT, SIGTERM, SIGHUP] {
        // Registered first, so it sees the flag as it was before this signal set it.
        signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, interrupt.clone())?;
        signal_hook::flag::register_usize(sig, which.clone(), sig as usize)?;
        signal_hook::flag::register(sig, interrupt.clone())?;
    }
    // The handlers only set flags; this thread says so once, outside the signal context.
    let interrupt = interrupt.clone();
    std::thread::spawn(move || {
        while !interrupt.load(Ordering::SeqCst) {
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        eprintln!("\ninterrupt: finishing the current frame and closing the outputs (again to abort)");
    });
    Ok(())
}

/// The library reports notes and warnings through `log`; here they go to stderr as
/// `note: …` and `warning: …` lines.
struct StderrLog;

impl log::Log for StderrLog {
    fn enabled(&self, m: &log::Metadata) -> bool {
        m.level() <= log::Level::Info && m.target().starts_with("ellitrack")
    }
    fn log(&self, r: &log::Record) {
        if self.enabled(r.metadata()) {
            let prefix = match r.level() {
                log::Level::Error => "error",
                log::Level::Warn => "warning",
                _ => "note",
            };
            eprintln!("{prefix}: {}", r.args());
        }
    }
    fn flush(&self) {}
}

static LOGGER: StderrLog = StderrLog;

/// True when the error is a write to a closed pipe.
fn broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        let io = c.downcast_ref::<std::io::Error>().or(match c.downcast_ref::<ellitrack::Error>() {
            Some(ellitrack::Error::Io(io)) => Some(io),
            _ => None,
        });
        io.is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// glibc returns a freed block of 128 KB or more to the system at once, and trims the heap
/// above 128 KB of free space; OpenCV allocates and frees its temporaries on every call (a
/// whole-frame template match allocates several frame-sized buffers per scale), so each call
/// faulted its pages in afresh: a lost 15 × 9 px car on 1280 × 720 frames spent a fifth of its
/// time in the kernel. Kept instead (freed memory is reused, not returned): the peak stays what
/// the run needs at once. Left as set when the user tunes malloc (`GLIBC_TUNABLES`, `MALLOC_*_`).
fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        let tuned = std::env::var("GLIBC_TUNABLES").is_ok_and(|t| t.contains("malloc"))
            || std::env::vars_os().any(|(k, _)| k.to_string_lossy().starts_with("MALLOC_"));
        if !tuned {
            // SAFETY: mallopt only changes the allocator's thresholds; called before any thread
            // of ours starts.
            unsafe {
                libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
                libc::mallopt(libc::M_TRIM_THRESHOLD, i32::MAX);
            }
        }
    }
}

fn main() -> ExitCode {
    keep_freed_memory();
    // FFmpeg's own log lines ("moov atom not found", …) would repeat our one-line error in its
    // words; keep them off unless the user asked for them.
    if std::env::var_os("OPENCV_FFMPEG_LOGLEVEL").is_none() {
        std::env::set_var("OPENCV_FFMPEG_LOGLEVEL", "-8");
    }
    if log::set_logger(&LOGGER).is_ok() {
        log::set_max_level(log::LevelFilter::Info);
    }
    let cli = cli::Cli::parse();
    let interrupt = Arc::new(AtomicBool::new(false));
    let which = Arc::new(AtomicUsize::new(0));
    if let Err(e) = install_signal_handlers(&interrupt, &which) {
        eprintln!("warning: signals will stop the run at once (cannot install handlers: {e})");
    }
    let result = cli::run(cli, &interrupt);
    let signal = which.load(Ordering::SeqCst);
    match result {
        // A reader that stopped early (`ellitrack filter … | head`) is not a failure of ours.
        Err(e) if broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            if signal != 0 {
                ExitCode::from((128 + signal).min(255) as u8)
            } else {
                ExitCode::FAILURE
            }
        }
        Ok(()) if signal != 0 => ExitCode::from((128 + signal).min(255) as u8),
        Ok(()) => ExitCode::SUCCESS,
    }
}
