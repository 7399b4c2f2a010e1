//! The vision front end (OpenCV): camera motion, the detectors behind one trait, the long-term
//! appearance memory, and the overlay drawn on annotated frames.

pub mod colour;
pub mod detect;
pub mod egomotion;
pub mod memory;
pub mod ncc;
pub mod overlay;
pub mod pose;
