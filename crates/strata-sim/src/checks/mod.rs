//! Checks that make a study's numbers trustworthy: the integrator's own energy error on
//! the unforced robot ([`integrator_check`]) and the decoupling of the levels
//! ([`decoupling`]).

mod decoupling;
mod integrator;

pub use decoupling::{decoupling, DecouplingCheck};
pub use integrator::integrator_check;
