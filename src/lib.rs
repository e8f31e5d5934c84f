//! flexbeam: planar structures of straight beams (chains and trees, clamped to a hub at any
//! points, carrying point masses) on a hub whose rigid-body motion is prescribed, modelled with
//! finite elements that keep the motion-induced stiffening (Choi & Yoo 2000, generalised as in
//! `DESIGN.md`), in full and modally reduced form, and with a geometrically nonlinear reference.
//!
//! The folders follow the data one way:
//! - [`model`]: the scenario file → a validated [`model::scenario::Scenario`], its
//!   [`model::structure::Layout`] meshed into the one [`model::structure::Structure`] every
//!   model reads, and the hub motion;
//! - [`fe`]: element matrices → the assembled [`fe::assembly::LinearSystem`] with its
//!   stiffening, its modal reduction, and the nonlinear model;
//! - [`solve`]: band and block linear algebra and the Newmark integrator;
//! - [`analysis`]: a run (build, integrate, recover the output points), statics and spectra;
//! - [`study`]: the studies of many runs (`compare`, `auto`, sweeps, checks);
//! - [`io`]: the files written (CSV, JSON, Markdown tables, figures);
//! - [`cli`]: the command line on top.
//!
//! Every module is also reachable at the crate root (`flexbeam::scenario`, ...), the paths
//! scripts and tests use.

// `!(x > 0.0)` is the test that also rejects NaN, on purpose.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod analysis;
pub mod cli;
pub mod fe;
pub mod io;
pub mod model;
pub mod solve;
pub mod study;

pub use analysis::{loads, recovery, simulation, statics, vibration};
pub use fe::{assembly, damping, element, nonlinear, reduction, stiffening};
pub use io::{html, output, plot, report};
pub use model::{motion, scenario, spline, structure, table};
pub use solve::{blocklu, integrate, linalg, solver, sparse};
pub use study::{auto, check, sweep};
