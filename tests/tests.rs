//! Integration tests, one binary (`autotests = false`): modules listed here.

mod architecture;
mod bad_input;
mod batch;
mod cli;
mod detectors;
mod egomotion;
mod encode;
mod otb;
mod paths;
mod pipeline;
mod properties;
mod reacquire;
mod run_loop;
mod slurm;
mod util;
