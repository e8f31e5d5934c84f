//! What is computed from a built model: a run of the scenario's models ([`simulation`]), the
//! output points' displacements from the coordinates ([`recovery`]), the section loads at the
//! beam roots ([`loads`]), steady deflections
//! ([`statics`]) and rotating frequencies and critical loads ([`vibration`]).

pub mod loads;
pub mod recovery;
pub mod simulation;
pub mod statics;
pub mod vibration;
