//! Integration tests, one binary (`autotests = false`): modules listed here.

mod bad_input;
mod batch;
mod cli;
mod detectors;
mod egomotion;
mod otb;
mod paths;
mod pipeline;
mod properties;
mod slurm;
mod util;
