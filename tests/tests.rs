//! Integration tests, one binary (`autotests = false`): modules listed here.

mod bad_input;
mod cli;
mod detectors;
mod egomotion;
mod encode;
mod otb;
mod paths;
mod pipeline;
mod properties;
mod util;
