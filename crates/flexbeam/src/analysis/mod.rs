//! What is computed from a built model: a run of the scenario's models ([`simulation`]), the
//! output points' displacements from the coordinates ([`recovery`]), the section loads at the
//! beam roots ([`loads`]), steady deflections
//! ([`statics`]), rotating frequencies and critical loads ([`vibration`]), and the state-space
//! model of a structure on a free hub ([`statespace`]).

pub mod loads;
pub mod recovery;
pub mod simulation;
pub mod statespace;
pub mod statics;
pub mod vibration;
