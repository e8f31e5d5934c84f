//! Files: CSV, JSON and atomic writes ([`output`]), the studies' tables ([`report`]) and
//! figures ([`plot`]), and the page a person opens ([`html`]).

pub mod html;
pub mod output;
pub mod plot;
pub mod report;
