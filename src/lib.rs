//! # ellitrack
//!
//! Tracks a vehicle in video from a panning camera and reports, every frame, an ellipse that is
//! **guaranteed** to contain its true centre as long as the stated noise bounds hold
//! (ellipsoidal set-membership estimation; DESIGN.md §3).
//!
//! ```text
//! FrameSource ─Frame─▶ EgoMotion ─scene_from_image─▶ Detector (gated by the predicted set)
//!     ─Option<Detection>─▶ Lifecycle (filter step, premise) ─FrameResult─▶ Overlay ─▶ FrameSink
//!                                                            └─▶ ResultSink (CSV, MOT, JSON)
//! ```
//!
//! ## Layers
//! Each module uses only the ones above it in this list (`tests/architecture.rs` checks it):
//!
//! | layer | modules | what |
//! |---|---|---|
//! | maths | [`geometry`], [`filter`] | ellipsoids, affine maps, boxes; the estimators |
//! | settings | [`config`], [`error`] | the TOML configuration; the error type |
//! | results | [`track::result`] | statuses, estimates, detections: the leaf every layer reads |
//! | lifecycle | [`track::premise`], [`track::lifecycle`] | pure tracking decisions, no OpenCV |
//! | vision, io | [`vision`], [`io`] | OpenCV front end and overlay; files, videos, result sinks |
//! | analysis | [`plot`], [`eval`] | charts; OTB metrics |
//! | tracker | [`track`] (`Tracker`) | the vision front end around the lifecycle |
//! | runs | [`run`], [`offline`], [`simulate`], [`synth`] | the run loop; the other commands' work |
//!
//! The command line (clap, anyhow, the demo asset) is the binary's, in `src/cli/`.
//!
//! ## Coordinate spaces
//! - **image**: pixels of the current frame, origin top-left, x right, y down; a box's centre is
//!   `x + w/2` (OTB).
//! - **scene**: pixels of the first frame; `scene_from_image` composes the camera's
//!   frame-to-frame motion. The filter runs here, so a pan is not mistaken for acceleration.
//!
//! ## Symbols
//! | DESIGN.md | code | meaning |
//! |---|---|---|
//! | E(c, P) | [`geometry::Ellipsoid`] | {x : (x−c)ᵀP⁻¹(x−c) ≤ 1} |
//! | A, C, Q, σ | [`filter::LinearModel`] | dynamics, output, process set, strip half-widths |
//! | p | [`geometry::ellipsoid::minkowski_weight`] | Minkowski-sum weight |
//! | q | [`geometry::ellipsoid::volume_strip_weight`] | strip-update weight |
//!
//! ## The per-frame API
//! ```no_run
//! use ellitrack::{config::Config, io::video::{open_source, Frame}, track::{Tracker, TrackerOptions}};
//! let mut source = open_source("clip.mp4", None)?;
//! let opts = TrackerOptions { fps: source.fps(), init_box: Some("100,80,56,26".parse()?), compare: false };
//! let mut tracker = Tracker::new(Config::default(), opts)?;
//! let mut frame = Frame::default();
//! while source.read(&mut frame)? {
//!     let r = tracker.process(&frame)?;
//!     println!("{} {:?}", r.status.as_str(), r.estimate.map(|e| e.centre_in_image));
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod batch;
pub mod config;
pub mod error;
pub mod eval;
pub mod filter;
pub mod geometry;
pub mod io;
pub mod offline;
pub mod plot;
pub mod run;
pub mod simulate;
pub mod synth;
pub mod track;
pub mod vision;

pub use error::{Error, Result};
