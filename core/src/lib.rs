#![no_std]
#![deny(missing_docs)]
//! decohere-core: noisy variational quantum circuits simulated exactly, differentiated exactly, and trained
//! as deep-Q agents, without allocation.

pub mod env;
pub mod real;

pub use env::{EnvError, Environment, Step};
pub use real::Real;
