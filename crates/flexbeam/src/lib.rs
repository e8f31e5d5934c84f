//! flexbeam: planar structures of straight beams (chains and trees, clamped to a hub at any
//! points, carrying point masses) on a hub whose rigid-body motion is prescribed or is a body's
//! own (driven by a torque, floating free, or tracking a slew by a servo), modelled with finite
//! elements that keep the motion-induced stiffening (Choi & Yoo 2000, generalised as in
//! `docs/design.md`), in full and modally reduced form, and with a geometrically nonlinear
//! reference.
//!
//! The folders are layers that follow the data one way; a module imports only from the layers
//! above it in this list (the test `layers_depend_one_way` keeps it so):
//! - [`format`](mod@format), [`solve`]: number formatting and linear algebra (band and block LUs,
//!   eigenproblems), which know nothing of beams;
//! - [`model`]: the scenario file → a validated [`model::scenario::Scenario`], its
//!   [`model::structure::Layout`] meshed into the one [`model::structure::Structure`] every
//!   model reads, and the hub motion;
//! - [`fe`]: element matrices → the assembled [`fe::assembly::LinearSystem`] with its
//!   stiffening, its modal reduction, and the nonlinear model;
//! - [`time`]: the time stepping of the linear and nonlinear models;
//! - [`analysis`]: a run (build, integrate, recover the output points), statics and spectra;
//! - [`output`]: the files a run writes (CSV, JSON, atomic writes);
//! - [`study`]: the studies of many runs (`compare`, `auto`, sweeps, checks) and a hub body's
//!   plant (`linearize`).
//!
//! The command line, its figures and its HTML report are the crate `flexbeam-cli`.
//!
//! What a program embedding flexbeam calls (each with an example checked against a closed form
//! or the reference):
//! - a scenario: [`model::scenario::Scenario::from_file`] or [`from_toml`](model::scenario::Scenario::from_toml),
//!   varied with its `with_*` methods; or a structure in code, [`model::structure::Structure::chain`]
//!   / [`new`](model::structure::Structure::new) from a [`model::structure::Layout`];
//! - a run: [`analysis::simulation::run`] → [`analysis::simulation::RunResult`], whose
//!   [`analysis::simulation::Response`]s hold the sample times, the output points' displacements
//!   and the root section loads as arrays;
//! - the modes and critical speeds: [`analysis::vibration::spectrum`]; statics:
//!   [`analysis::statics::steady`]; the matrices: [`fe::assembly::assemble`],
//!   [`fe::stiffening::with_stiffening`];
//! - the model for a tolerance: [`study::auto::plan`]; a hub body's state-space plant:
//!   [`study::plant::plant`];
//! - the files: [`output::write_run`], [`output::matrices`].
//!
//! A spin-up of a 10 m beam to 6 rad/s in 15 s (the paper's Fig. 2), by the modally reduced
//! model with its motion-induced stiffening:
//!
//! ```
//! use flexbeam::analysis::simulation::run;
//! use flexbeam::model::scenario::Scenario;
//!
//! let text = r#"
//! [[beam]]
//! length = 10.0
//! angle_deg = 0.0
//! elements = 20
//! [motion]
//! profile = "spin-up"
//! omega_s = 6.0
//! t_s = 15.0
//! [simulation]
//! t_end = 30.0
//! dt = 1.0e-2
//! models = ["reduced"]
//! "#;
//! let scenario = Scenario::from_toml(text, "inline.toml".as_ref(), "spin_up").unwrap();
//! let result = run(&scenario, &mut |_, _| {}).unwrap();
//! let tip = &result.responses[0];
//! // The geometrically nonlinear reference (40 elements, dt = 2.5e-4 s; docs/validation.md)
//! // swings the tip by 0.5738 m at its largest.
//! let peak = tip.peak_lateral(0);
//! assert!((peak / 0.5738 - 1.0).abs() < 2e-3, "{peak} m");
//! ```

// `!(x > 0.0)` is the test that also rejects NaN, on purpose.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Index loops over several arrays at once read as the equations they implement.
#![allow(clippy::needless_range_loop)]

pub mod analysis;
pub mod fe;
pub mod format;
pub mod model;
pub mod output;
pub mod solve;
pub mod study;
pub mod time;
