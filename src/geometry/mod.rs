//! Pure geometry: ellipsoids and their outer-bounding operations, 2-D affine maps between the
//! named coordinate spaces, the ground plane's homography, and axis-aligned boxes.
//!
//! This module depends on nalgebra only; it knows nothing about frames, OpenCV or files.

pub mod bbox;
pub mod ellipsoid;
pub mod homography;
pub mod transform;

pub use bbox::{Annotation, BBox};
pub use ellipsoid::{Ellipse2, Ellipsoid, GeometryError, StripOutcome, SumCriterion};
pub use homography::Homography;
pub use transform::{Affine2, CameraMotion, MotionStage};
