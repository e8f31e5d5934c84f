//! The command line of flexbeam (binary `flexbeam`): arguments and commands ([`cli`]), the
//! studies' tables and figures ([`report`], [`plot`]) and the page a person opens ([`html`]), on
//! top of the library `flexbeam`.

// `!(x > 0.0)` is the test that also rejects NaN, on purpose.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Index loops over several arrays at once read as the equations they implement.
#![allow(clippy::needless_range_loop)]

pub mod cli;
pub mod html;
pub mod plot;
pub mod report;
