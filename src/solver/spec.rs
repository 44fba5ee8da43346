//! A linear solver named in a scene file or on the command line, as a typed value.
//!
//! Names are `KRYLOV[-PRECONDITIONER]` with KRYLOV in `bicgstab`, `gmres`, `cg` and
//! PRECONDITIONER in `jacobi`, `ilu0` (not CG), `ic0`, `mic0` (CG only), `mg` (CG only, on
//! grid cells), none meaning the identity; or `direct` (= `direct-lu`) and `direct-cholesky`. The string is parsed once, at
//! the scene/CLI edge ([`std::str::FromStr`], serde); inside the crate a [`SolverSpec`] is a
//! value that builds the solver ([`SolverSpec::build`]).

use super::direct::{DirectCholesky, DirectLu};
use super::krylov::{Bicgstab, Cg, Gmres};
use super::multigrid::{MgPcg, MultigridOptions};
use super::precond::PreconditionerKind;
use super::{LinearSolver, Params, SolveError};
use std::fmt;
use std::str::FromStr;

/// The Krylov method of a [`SolverSpec::Krylov`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Krylov {
    /// BiCGSTAB (any non-singular matrix).
    Bicgstab,
    /// Restarted GMRES(m).
    Gmres,
    /// Conjugate gradients (SPD only).
    Cg,
}

impl Krylov {
    fn name(self) -> &'static str {
        match self {
            Krylov::Bicgstab => "bicgstab",
            Krylov::Gmres => "gmres",
            Krylov::Cg => "cg",
        }
    }
}

/// A built-in linear solver, as named in scene files and on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolverSpec {
    /// An iterative solver with a preconditioner.
    Krylov {
        /// The method.
        method: Krylov,
        /// The preconditioner.
        preconditioner: PreconditionerKind,
    },
    /// Sparse LU through faer.
    DirectLu,
    /// Sparse Cholesky through faer (SPD).
    DirectCholesky,
    /// CG with a geometric multigrid V-cycle (`cg-mg`; Poisson problems on grid cells).
    MgPcg,
}

/// The solver names [`SolverSpec`] parses.
pub const SOLVER_NAMES: &[&str] = &[
    "bicgstab",
    "bicgstab-jacobi",
    "bicgstab-ilu0",
    "gmres",
    "gmres-jacobi",
    "gmres-ilu0",
    "cg",
    "cg-jacobi",
    "cg-ic0",
    "cg-mic0",
    "cg-mg",
    "direct",
    "direct-lu",
    "direct-cholesky",
];

impl SolverSpec {
    /// `cg-mic0`: the default of SPD grid systems (projection, grid viscosity).
    pub const CG_MIC0: SolverSpec = SolverSpec::Krylov {
        method: Krylov::Cg,
        preconditioner: PreconditionerKind::Mic0,
    };
    /// `bicgstab-ilu0`: the paper's solver of the non-symmetric codim-1/2 systems.
    pub const BICGSTAB_ILU0: SolverSpec = SolverSpec::Krylov {
        method: Krylov::Bicgstab,
        preconditioner: PreconditionerKind::Ilu0,
    };

    /// Build the solver with iteration parameters `params` (ignored by direct solvers).
    pub fn build(&self, params: Params) -> Box<dyn LinearSolver> {
        match *self {
            SolverSpec::DirectLu => Box::new(DirectLu::default()),
            SolverSpec::DirectCholesky => Box::new(DirectCholesky::default()),
            SolverSpec::MgPcg => Box::new(MgPcg::new(params, MultigridOptions::default())),
            SolverSpec::Krylov {
                method,
                preconditioner,
            } => match method {
                Krylov::Bicgstab => Box::new(Bicgstab::new(params, preconditioner)),
                Krylov::Gmres => Box::new(Gmres::new(params, preconditioner)),
                Krylov::Cg => Box::new(Cg::new(params, preconditioner)),
            },
        }
    }

    /// The solver of an SPD system whose unknowns are grid faces (the grid viscosity): this
    /// one, except `cg-mg`, whose multigrid is built on cells, becomes `cg-mic0`.
    pub fn for_faces(self) -> SolverSpec {
        match self {
            SolverSpec::MgPcg => SolverSpec::CG_MIC0,
            s => s,
        }
    }

    /// Is this a direct (factorising) solver?
    pub fn is_direct(&self) -> bool {
        matches!(self, SolverSpec::DirectLu | SolverSpec::DirectCholesky)
    }
}

impl fmt::Display for SolverSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SolverSpec::DirectLu => f.write_str("direct-lu"),
            SolverSpec::DirectCholesky => f.write_str("direct-cholesky"),
            SolverSpec::MgPcg => f.write_str("cg-mg"),
            SolverSpec::Krylov {
                method,
                preconditioner,
            } => write!(f, "{}{}", method.name(), preconditioner.suffix()),
        }
    }
}

impl FromStr for SolverSpec {
    type Err = SolveError;

    fn from_str(name: &str) -> Result<Self, SolveError> {
        let unknown = || SolveError::UnknownSolver {
            name: name.to_string(),
            known: SOLVER_NAMES.join(", "),
        };
        if name == "cg-mg" {
            return Ok(SolverSpec::MgPcg);
        }
        let (kry, pc) = name.split_once('-').unwrap_or((name, "none"));
        if kry == "direct" {
            return match pc {
                "none" | "lu" => Ok(SolverSpec::DirectLu),
                "cholesky" => Ok(SolverSpec::DirectCholesky),
                _ => Err(unknown()),
            };
        }
        let preconditioner = match pc {
            "none" | "identity" => PreconditionerKind::Identity,
            "jacobi" => PreconditionerKind::Jacobi,
            "ilu0" => PreconditionerKind::Ilu0,
            "ic0" => PreconditionerKind::Ic0,
            "mic0" => PreconditionerKind::Mic0,
            _ => return Err(unknown()),
        };
        let spd_only = matches!(
            preconditioner,
            PreconditionerKind::Ic0 | PreconditionerKind::Mic0
        );
        let method = match kry {
            "bicgstab" if !spd_only => Krylov::Bicgstab,
            "gmres" if !spd_only => Krylov::Gmres,
            "cg" if preconditioner != PreconditionerKind::Ilu0 => Krylov::Cg,
            _ => return Err(unknown()),
        };
        Ok(SolverSpec::Krylov {
            method,
            preconditioner,
        })
    }
}

impl serde::Serialize for SolverSpec {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for SolverSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        name.parse().map_err(serde::de::Error::custom)
    }
}
