//! Linear algebra: band matrices, LUs and eigenproblems ([`linalg`]), the
//! block elimination on a structure's tree of 3 x 3 node blocks ([`blocklu`]), the one
//! factor-and-solve interface of the static solves and Newton iterations ([`solver`]), faer's
//! sparse LU for the patterns the block elimination does not take ([`sparse`]).

pub mod blocklu;
pub mod linalg;
pub mod solver;
pub mod sparse;
