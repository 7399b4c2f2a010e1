//! Files in and out: atomic writes, path checks, video sources and sinks, container headers, and
//! the per-frame result sinks (CSV, MOT).

pub mod encode;
pub mod output;
pub mod paths;
pub mod sinks;
pub mod streams;
pub mod video;
