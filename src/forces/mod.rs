//! Forces on codim-1 and codim-2 particles (SPEC §6, paper §6 and App. D): the control areas
//! `S` ([`area`]) and the semi-implicit surface tension, rim and bud tension and MLS
//! viscosity ([`surface_tension`]).

pub mod area;
pub mod surface_tension;
