//! flexbeam's integration tests: one binary, a module per area.

mod analytic;
mod auto;
mod cli;
mod environment;
mod common;
mod fuzz;
mod hard;
mod loads;
mod nonlinear;
mod paper;
mod readme;
mod report;
mod references;
mod structures;
mod studies;
