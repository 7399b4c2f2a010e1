//! Integration tests, one binary (`autotests = false`): modules listed here.

mod cli;
mod egomotion;
mod pipeline;
mod properties;
mod util;
