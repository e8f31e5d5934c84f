//! flexbeam: planar chains of straight beams welded at angles, carried by a hub whose rigid-body
//! motion is prescribed, modelled with finite elements that keep the motion-induced stiffening
//! (Choi & Yoo 2000, generalised as in `DESIGN.md`), in full and modally reduced form.
//!
//! Data flows one way: [`scenario`] (file → validated [`scenario::Scenario`]) →
//! [`structure`] (mesh) → [`assembly`] + [`stiffening`] (the [`assembly::LinearSystem`]) →
//! [`reduction`] (modal basis) → [`integrate`] (Newmark) → [`recovery`] (beam-end
//! displacements) → [`output`] (files). [`simulation`] strings the stages together; [`cli`] is
//! the command line on top.

// `!(x > 0.0)` is the test that also rejects NaN, on purpose.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod assembly;
pub mod auto;
pub mod blocklu;
pub mod check;
pub mod cli;
pub mod element;
pub mod integrate;
pub mod linalg;
pub mod motion;
pub mod nonlinear;
pub mod output;
pub mod plot;
pub mod recovery;
pub mod report;
pub mod reduction;
pub mod scenario;
pub mod simulation;
pub mod statics;
pub mod stiffening;
pub mod structure;
pub mod study;
pub mod sweep;
pub mod vibration;
