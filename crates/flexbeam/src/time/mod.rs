//! Time stepping, shared by the models: the generalized-alpha scheme and what a stepper hands
//! out ([`scheme`]), Newmark's scheme for the linear models on the band, block or sparse
//! factorisation that suits the structure ([`linear`]), and the Newton iterations of the
//! nonlinear model ([`nonlinear`]).

mod hub;
pub mod hybrid;
pub mod linear;
pub mod nonlinear;
pub mod scheme;
