//! The paper's numerical validations (SPEC §11), runnable as `codim validate NAME`.

pub mod sphere_diffusion;
