//! Many runs with a purpose: the `compare` studies (Table 2, stiffening, convergence, Campbell
//! diagrams, speed against error: [`compare`]) and the nonlinear reference they are measured
//! against ([`reference`](mod@reference)), the choice of a model for a tolerance ([`auto`]), design sweeps
//! ([`sweep`]) and results against golden ones ([`check`]), with the error estimates they share
//! ([`richardson`]); a hub body's plant for control design, sized by its own drive ([`plant`]).

pub mod auto;
pub mod check;
pub mod compare;
pub mod plant;
pub mod reference;
pub mod richardson;
pub mod sweep;
