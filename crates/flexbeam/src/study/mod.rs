//! Many runs with a purpose: the `compare` studies (Table 2, stiffening, convergence, Campbell
//! diagrams, speed against error: [`compare`]) and the nonlinear reference they are measured
//! against ([`reference`]), the choice of a model for a tolerance ([`auto`]), design sweeps
//! ([`sweep`]) and results against golden ones ([`check`]), with the error estimates they share
//! ([`richardson`]).

pub mod auto;
pub mod check;
pub mod compare;
pub mod reference;
pub mod richardson;
pub mod sweep;
