//! The volume half of the method (paper §4 codim 0, Alg. 1 steps 5–8): a staggered MAC grid,
//! particle↔grid transfers, cut-cell labels, the free-surface projection, implicit viscosity,
//! extrapolation and advection, behind the [`FluidBackend`] trait.
//!
//! Contents: the grid storage ([`MacGrid`], [`Lattice`]); PIC, FLIP and APIC transfers
//! ([`GridTransfer`]); cell labels, cut-cell face fractions and the projection ([`projection`]);
//! implicit viscosity ([`viscosity`]); the volume correction ([`volume`]); extrapolation
//! ([`extrapolate`]); advection ([`advect`]); the backend trait and its MAC-grid
//! implementation ([`backend`]); a volume-only step for studies ([`step`]). Nothing here knows
//! of codim-1/2 forces: couplings reach the grid through [`FluidBackend::mac`].

pub mod advect;
pub mod backend;
pub mod extrapolate;
mod mac;
pub mod projection;
pub mod step;
pub mod stress_viscosity;
mod transfer;
pub mod viscosity;
pub mod volume;

pub use backend::{FluidBackend, MacBackend, MacState, VolumeSources, VolumeTarget};
pub use mac::{Lattice, MacGrid, Stencil8, Weights8};
pub use transfer::{Apic, Flip, GridTransfer, Pic, TransferKind};
