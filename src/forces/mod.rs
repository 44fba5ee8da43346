//! Forces on codim-1 and codim-2 particles (SPEC §6, paper §6 and App. D). So far: the control
//! areas `S` that surface tension (eq. 14–17), rim and bud tension need ([`area`]). The
//! semi-implicit surface tension and the coupling are issue 6's remaining work.

pub mod area;
