//! The volume half of the method (SPEC §4 codim 0, §5 steps 5 and 8): a staggered MAC grid
//! and particle↔grid transfers behind the [`FluidBackend`] trait.
//!
//! Work in progress (issue 4): the grid storage, the PIC, FLIP and APIC transfers, cell
//! labels and a free-surface projection with fractional solid faces exist; exact cut-cell
//! fractions and a volume correction do not yet. Implicit grid viscosity is in [`viscosity`].

mod mac;
pub mod projection;
pub mod step;
mod transfer;
pub mod viscosity;

pub use mac::{MacGrid, Stencil8};
pub use transfer::{Apic, Flip, FluidBackend, Pic, TransferKind};
