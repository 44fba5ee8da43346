//! The volume half of the method (SPEC §4 codim 0, §5 steps 5 and 8): a staggered MAC grid
//! and particle↔grid transfers behind the [`FluidBackend`] trait.
//!
//! Work in progress (issue 4): the grid storage and the PIC, FLIP and APIC transfers exist;
//! cell labels, the free-surface projection with cut cells, viscosity and advection do not yet.

mod mac;
mod transfer;

pub use mac::{MacGrid, Stencil8};
pub use transfer::{Apic, Flip, FluidBackend, Pic, TransferKind};
