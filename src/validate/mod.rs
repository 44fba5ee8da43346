//! The paper's numerical validations (SPEC §11), runnable as `codim validate NAME`.

pub mod droplet;
pub mod shear_mode;
pub mod sphere_diffusion;
