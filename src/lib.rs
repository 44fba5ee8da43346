//! # codim
//!
//! Codimensional surface-tension flow with moving-least-squares particles: volumes, sheets,
//! filaments and droplets in one simulation (Wang et al. 2020, ACM TOG 39(4) 42).
//!
//! The crate is built from small, swappable parts, and a time step is a pipeline of stages
//! they plug into ([`step`], [`sim::Simulation::builder`]); see `docs/architecture.md` for the
//! layers and the map from the paper's sections to modules, and `docs/extending.md` for adding
//! a part of one's own. Policy on errors (after sprs's guidelines): a violated
//! programming contract (mismatched slice lengths inside the crate) panics; anything that can
//! come from user input or a numerical failure returns a typed error.

// Numerical kernels index several arrays with one loop variable; `!(a > b)` is used on purpose
// so that a NaN takes the failure branch.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

pub mod mls;
pub mod neighbors;
pub mod particles;
#[cfg(feature = "proptest")]
pub mod proptest;

pub use particles::{Codim, Particles};
pub mod coupling;
pub mod forces;
pub mod grid;
pub mod integrate;
pub mod io;
pub mod mesh;
pub mod reseed;
pub mod sampling;
pub mod scene;
pub mod sim;
pub mod solver;
pub mod step;
pub mod transitions;
pub mod validate;
pub mod viz;

// The README's code compiles (and runs where it is not marked `no_run`) as doc tests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
