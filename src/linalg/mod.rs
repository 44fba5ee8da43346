//! Linear algebra kernels shared by the operators and time integrators.
//!
//! For now a compact BiCGSTAB for the small non-symmetric systems of implicit diffusion;
//! the full `LinearSolver` layer (GMRES, CG, ILU, direct) is its own issue and will take over.

pub mod bicgstab;
pub mod spmv;

pub use bicgstab::{bicgstab, BicgstabInfo, SolveError};
pub use spmv::{spmv, spmv_into};
