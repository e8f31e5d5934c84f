//! flexbeam's integration tests: one binary, a module per area.

mod analytic;
mod auto;
mod cli;
mod common;
mod environment;
mod fuzz;
mod hard;
mod hub_body;
mod layers;
mod loads;
mod nonlinear;
mod paper;
mod readme;
mod references;
mod report;
mod structures;
mod studies;
