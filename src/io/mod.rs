//! Files: CSV, JSON and atomic writes ([`output`]), the studies' tables ([`report`]) and
//! figures ([`plot`]).

pub mod output;
pub mod plot;
pub mod report;
