//! # ellitrack
//!
//! Tracks a vehicle in video from a panning camera and reports, every frame, an ellipse that is
//! **guaranteed** to contain its true centre as long as the stated noise bounds hold
//! (ellipsoidal set-membership estimation; DESIGN.md §3).
//!
//! ```text
//! FrameSource ─Frame─▶ EgoMotion ─scene_from_image─▶ Detector (gated by the predicted set)
//!     ─Option<Detection>─▶ filter step ─Estimate─▶ Overlay ─▶ FrameSink (clip, PNGs)
//!                                               └─▶ CSV, JSON summary
//! ```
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
//! use ellitrack::{config::Config, pipeline::{Tracker, TrackerOptions}, video::{open_source, Frame}};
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

pub mod cli;
pub mod config;
pub mod detect;
pub mod egomotion;
pub mod encode;
pub mod error;
pub mod eval;
pub mod filter;
pub mod geometry;
pub mod offline;
pub mod output;
pub mod overlay;
pub mod paths;
pub mod pipeline;
pub mod plot;
pub mod premise;
pub mod simulate;
pub mod streams;
pub mod synth;
pub mod video;

pub use error::{Error, Result};
