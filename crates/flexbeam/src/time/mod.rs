//! Time stepping, shared by the models: the generalized-alpha scheme, what a stepper hands out
//! and the loop over the grid ([`scheme`]), Newmark's scheme for the linear models on the band,
//! block or sparse factorisation that suits the structure ([`linear`]), the same models with a
//! hub body bordering them ([`hybrid`]), the Newton iterations of the nonlinear model
//! ([`nonlinear`]), and a hub body's coordinates, torque and work, which both of the last carry
//! ([`hub`]).

mod hub;
pub mod hybrid;
pub mod linear;
pub mod nonlinear;
pub mod scheme;
