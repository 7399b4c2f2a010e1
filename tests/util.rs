//! Shared helpers for the integration tests.

use ellitrack::synth::{PanBehaviour, Scenario, SynthOptions};
use std::path::Path;

/// The `ellitrack` binary built for this test run.
pub fn ellitrack() -> assert_cmd::Command {
    assert_cmd::Command::cargo_bin("ellitrack").expect("binary built")
}

/// A short synthetic turntable clip written to `dir` (clip.avi, groundtruth_rect.txt, state.csv).
pub fn small_clip(dir: &Path, frames: usize, seed: u64) -> Scenario {
    let mut sc = Scenario::new(SynthOptions { frames, seed, ..SynthOptions::default() }).expect("scenario");
    sc.write_all(dir, "clip.avi").expect("clip written");
    sc
}

/// As [`small_clip`], filmed by a camera that does not move (the scene is the image).
pub fn still_clip(dir: &Path, frames: usize, seed: u64) -> Scenario {
    let mut sc = Scenario::new(SynthOptions { frames, seed, pan: PanBehaviour::Static, ..SynthOptions::default() })
        .expect("scenario");
    sc.write_all(dir, "clip.avi").expect("clip written");
    sc
}

/// Number of frames OpenCV decodes from a clip.
pub fn count_frames(path: &Path) -> usize {
    use opencv::prelude::*;
    let mut cap = opencv::videoio::VideoCapture::from_file(path, opencv::videoio::CAP_ANY).unwrap();
    assert!(cap.is_opened().unwrap(), "{} does not open", path.display());
    let mut m = opencv::core::Mat::default();
    let mut n = 0;
    while cap.read(&mut m).unwrap() && !m.empty() {
        n += 1;
    }
    n
}

/// Data rows of a CSV file.
pub fn csv_rows(path: &Path) -> Vec<csv::StringRecord> {
    csv::Reader::from_path(path).unwrap().records().map(|r| r.unwrap()).collect()
}
