//! Pictures of a run without ParaView: particle splats coloured by codimension
//! ([`render`]) and plots of `stats.jsonl` ([`plot`]). Pure Rust.

pub mod plot;
pub mod png;
pub mod render;
