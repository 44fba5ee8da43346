//! The paper's numerical validations (paper §10.1), runnable as `codim validate NAME`.

pub mod catenoid;
pub mod droplet;
pub mod filament_breakup;
pub mod fluid_chain;
pub mod shear_mode;
pub mod sphere_deformation;
pub mod sphere_diffusion;
pub mod taylor_culick;
pub mod viscous_drop;
pub mod water_bell;
