//! What a user describes: the scenario file ([`scenario`]) and what it may leave out
//! ([`defaults`]), the structure it holds as one
//! topology every model reads ([`structure`]), and the prescribed hub motion ([`motion`]), which
//! a table ([`table`]) gives as splines ([`spline`]).

pub mod defaults;
pub mod motion;
pub mod scenario;
pub mod spline;
pub mod structure;
pub mod table;
