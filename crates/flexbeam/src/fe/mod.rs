//! The finite element models built from a structure: the frame element ([`element`]), the
//! assembled linear system ([`assembly`]) with its motion-induced stiffening ([`stiffening`]),
//! its structural damping ([`damping`]), its modal reduction ([`reduction`]), and the geometrically nonlinear reference model
//! ([`nonlinear`], corotational, with its own Newton time stepping).

pub mod assembly;
pub mod damping;
pub mod element;
pub mod nonlinear;
pub mod reduction;
pub mod stiffening;
