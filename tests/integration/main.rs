//! flexbeam's integration tests: one binary, a module per area.

mod analytic;
mod auto;
mod cli;
mod environment;
mod common;
mod fuzz;
mod hard;
mod nonlinear;
mod paper;
mod readme;
mod references;
mod structures;
mod studies;
