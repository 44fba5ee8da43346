//! The volume half of the method (SPEC §4 codim 0, §5 steps 5 and 8): a staggered MAC grid
//! and particle↔grid transfers behind the [`FluidBackend`] trait.
//!
//! Contents: the grid storage ([`MacGrid`]); PIC, FLIP and APIC transfers; cell labels, cut-cell
//! face fractions and the free-surface projection ([`projection`]); implicit viscosity
//! ([`viscosity`]); and one volume step with a particle-volume correction and CFL-limited
//! RK2 advection ([`step`]).

mod mac;
pub mod projection;
pub mod step;
mod transfer;
pub mod viscosity;

pub use mac::{MacGrid, Stencil8};
pub use transfer::{Apic, Flip, FluidBackend, Pic, TransferKind};
