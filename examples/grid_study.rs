//! What the grid backend's choices cost (DEVELOPERS.md demand 1): kinetic-energy loss per
//! second for PIC, FLIP 0.95, FLIP 0.99 and APIC beside time per step (a freely rotating blob,
//! zero gravity); the hydrostatic error of a tank at rest against resolution; the viscous
//! decay-rate error against resolution and what viscosity adds to a step; and a dam break's
//! volume drift against resolution and the volume-correction stiffness — each beside time
//! per step. Prints markdown.
//!
//! ```text
//! cargo run --release --example grid_study
//! cargo run --release --example grid_study -- --short
//! ```

use codim::grid::step::{step, FluidParams};
use codim::grid::viscosity::ViscosityForm;
use codim::grid::volume::{cell_fill, volume_estimate};
use codim::grid::{Apic, Flip, GridTransfer, MacGrid, Pic};
use nalgebra::Vector3;
use std::time::Instant;

/// `per`³ particles per cell of an `nc³` grid on the unit box, those that `keep` accepts.
fn lattice_of(nc: usize, per: usize, keep: impl Fn(&Vector3<f64>) -> bool) -> Vec<Vector3<f64>> {
    let h = 1.0 / (per * nc) as f64;
    let mut x = Vec::new();
    for k in 0..per * nc {
        for j in 0..per * nc {
            for i in 0..per * nc {
                let p = Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * h;
                if keep(&p) {
                    x.push(p);
                }
            }
        }
    }
    x
}

fn lattice(nc: usize, keep: impl Fn(&Vector3<f64>) -> bool) -> Vec<Vector3<f64>> {
    lattice_of(nc, 2, keep)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let short = args.iter().any(|a| a == "--short");
    let threads = rayon::current_num_threads();
    println!("Measured with `cargo run --release --example grid_study` on {threads} threads.\n");
    // `--only sampling` or `--only viscosity` runs that section alone.
    let only = |name: &str| args.windows(2).any(|w| w[0] == "--only" && w[1] == name);
    if only("sampling") {
        sampling(short);
        return;
    }
    if only("viscosity") {
        viscosity_cost(short);
        return;
    }
    if only("volume-budget") {
        volume_budget(short);
        return;
    }
    let nc = if short { 12 } else { 32 };
    let steps = if short { 10 } else { 60 };
    let dt = 1.0 / 60.0;
    let c = Vector3::repeat(0.5);
    let omega = Vector3::new(0.0, 0.0, 2.0);
    let x0 = lattice(nc, |p| (p - c).norm() < 0.25);
    let dx = 1.0 / nc as f64;
    let m = vec![1000.0 * (dx / 2.0).powi(3); x0.len()];
    println!("## Kinetic energy of a freely rotating blob (r 0.25 m, 2 rad/s, zero gravity, {nc}³, {} particles, {:.2} s)\n", x0.len(), steps as f64 * dt);
    println!("| transfer | KE kept | KE loss per second | angular momentum kept | ms per step |");
    println!("|---|---:|---:|---:|---:|");
    let params = FluidParams {
        gravity: None,
        ..FluidParams::default()
    };
    let backends: Vec<(&str, Box<dyn GridTransfer>)> = vec![
        ("PIC", Box::new(Pic)),
        ("FLIP 0.95", Box::new(Flip { pic_ratio: 0.05 })),
        ("FLIP 0.99", Box::new(Flip { pic_ratio: 0.01 })),
        ("APIC", Box::new(Apic::default())),
    ];
    for (name, mut b) in backends {
        let mut g = MacGrid::new([nc, nc, nc], 1.0 / nc as f64, Vector3::zeros());
        let mut x = x0.clone();
        let mut u: Vec<Vector3<f64>> = x.iter().map(|p| omega.cross(&(p - c))).collect();
        let ke = |u: &[Vector3<f64>]| -> f64 {
            u.iter()
                .zip(&m)
                .map(|(v, m)| 0.5 * m * v.norm_squared())
                .sum()
        };
        let lz = |x: &[Vector3<f64>], u: &[Vector3<f64>]| -> f64 {
            x.iter()
                .zip(u)
                .zip(&m)
                .map(|((p, v), m)| m * (p - c).cross(v).z)
                .sum()
        };
        let (k0, l0) = (ke(&u), lz(&x, &u));
        let t = Instant::now();
        for _ in 0..steps {
            step(&mut g, b.as_mut(), &mut x, &mut u, &m, dt, &params, None).expect("step");
        }
        let ms = t.elapsed().as_secs_f64() * 1e3 / steps as f64;
        let (k1, l1) = (ke(&u), lz(&x, &u));
        let tt = steps as f64 * dt;
        println!(
            "| {name} | {:.1}% | {:.1}%/s | {:.1}% | {ms:.1} |",
            100.0 * k1 / k0,
            100.0 * (1.0 - (k1 / k0).powf(1.0 / tt)),
            100.0 * l1 / l0
        );
    }
    println!("\n## Hydrostatic error of a tank at rest against resolution (water to half height, APIC, {steps} steps of 1/60 s)\n");
    println!("| grid | particles | largest speed (m/s) | ms per step |");
    println!("|---|---:|---:|---:|");
    let sizes: Vec<usize> = if short {
        vec![8, 12]
    } else {
        vec![8, 16, 32, 48]
    };
    for n in sizes {
        let dx = 1.0 / n as f64;
        let mut g = MacGrid::new([n, n, n], dx, Vector3::zeros());
        let mut x = lattice(n, |p| p.z < 0.5);
        let mut u = vec![Vector3::zeros(); x.len()];
        let mm = vec![1000.0 * (dx / 2.0).powi(3); x.len()];
        let mut apic = Apic::default();
        let mut worst = 0.0f64;
        let t = Instant::now();
        for _ in 0..steps {
            let r = step(
                &mut g,
                &mut apic,
                &mut x,
                &mut u,
                &mm,
                dt,
                &FluidParams::default(),
                None,
            )
            .expect("step");
            worst = worst.max(r.max_speed);
        }
        let ms = t.elapsed().as_secs_f64() * 1e3 / steps as f64;
        println!("| {n}³ | {} | {worst:.2e} | {ms:.1} |", x.len());
    }
    viscosity(short);
    volume(short);
    sampling(short);
}

/// Decay of `u_x = sin πx sin πy sin πz` under viscosity alone (exact rate `3π²ν`), and the
/// share of a dam-break step that viscosity takes.
fn viscosity(short: bool) {
    println!("\n## Viscosity: decay rate of a shear mode against resolution (ν 0.05 m²/s, Δt 0.01 s, 50 steps, backward Euler, cg-mic0 1e-12)\n");
    println!("| grid | unknowns per component | rate error | ms per viscosity solve |");
    println!("|---|---:|---:|---:|");
    let sizes: Vec<usize> = if short { vec![8] } else { vec![8, 16, 32, 48] };
    for nc in sizes {
        let r = codim::validate::shear_mode::run(
            nc,
            0.05,
            0.01,
            50,
            codim::solver::SolverSpec::CG_MIC0,
            1e-12,
        )
        .expect("viscosity");
        println!(
            "| {nc}³ | {} | {:+.2}% | {:.1} |",
            (nc - 1) * nc * nc,
            100.0 * (r.measured / r.exact - 1.0),
            r.seconds_per_solve * 1e3
        );
    }
    viscosity_cost(short);
}

/// What viscosity adds to a dam-break step, each form of the viscous term at two viscosities.
fn viscosity_cost(short: bool) {
    let nc = if short { 12 } else { 32 };
    let steps = if short { 5 } else { 30 };
    println!("\n## What viscosity adds to a step (dam break, {nc}³, FLIP 0.95, {steps} steps of 1/60 s)\n");
    println!("| viscosity | ms per step | transfer | projection | viscosity | advection |");
    println!("|---|---:|---:|---:|---:|---:|");
    for (nu, form) in [
        (None, ViscosityForm::Decoupled),
        (Some(1e-6), ViscosityForm::Decoupled),
        (Some(1e-2), ViscosityForm::Decoupled),
        (Some(1e-6), ViscosityForm::Stress),
        (Some(1e-2), ViscosityForm::Stress),
    ] {
        let (_, t) = dam_break_sampled(nc, 2, steps, Some(1.0), nu, form).0;
        let label = nu.map_or("off".to_string(), |v| {
            format!("ν = {v:e} m²/s, {}", form.name())
        });
        println!(
            "| {label} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} |",
            t[0], t[1], t[2], t[3], t[4]
        );
    }
}

/// Dam break in the unit box (column x < 0.4, z < 0.6, 8 particles per cell); returns the
/// range of the half-full volume relative to the particle volume, and ms per step
/// `[total, transfer, projection, viscosity, advection]`.
fn dam_break(
    nc: usize,
    steps: usize,
    kappa: Option<f64>,
    nu: Option<f64>,
) -> ((f64, f64), [f64; 5]) {
    dam_break_sampled(nc, 2, steps, kappa, nu, ViscosityForm::Decoupled).0
}

/// The dam break in the unit box: a column x < 0.4, z < 0.6 of `per`³ particles per cell of
/// an `nc³` grid, FLIP 0.95, Δt = 1/60 s.
struct DamBreak {
    g: MacGrid,
    x: Vec<Vector3<f64>>,
    u: Vec<Vector3<f64>>,
    m: Vec<f64>,
    /// The particles' volume (m³).
    v0: f64,
    params: FluidParams,
    flip: Flip,
}

impl DamBreak {
    const RHO: f64 = 1000.0;

    fn new(nc: usize, per: usize, params: FluidParams) -> Self {
        let dx = 1.0 / nc as f64;
        let x = lattice_of(nc, per, |p| p.x < 0.4 && p.z < 0.6);
        let m = vec![Self::RHO * (dx / per as f64).powi(3); x.len()];
        Self {
            g: MacGrid::new([nc, nc, nc], dx, Vector3::zeros()),
            u: vec![Vector3::zeros(); x.len()],
            v0: m.iter().sum::<f64>() / Self::RHO,
            x,
            m,
            params,
            flip: Flip { pic_ratio: 0.05 },
        }
    }

    fn step(&mut self) -> codim::grid::step::StepReport {
        let (g, x, u) = (&mut self.g, &mut self.x, &mut self.u);
        step(
            g,
            &mut self.flip,
            x,
            u,
            &self.m,
            1.0 / 60.0,
            &self.params,
            None,
        )
        .expect("step")
    }

    /// The half-full volume estimate relative to the particles' volume.
    fn half_full_drift(&self) -> f64 {
        volume_estimate(&self.g.lattice(), &self.x, &self.m, Self::RHO).half_full / self.v0 - 1.0
    }
}

/// [`dam_break`] with `per`³ particles per cell; also returns the particle count.
fn dam_break_sampled(
    nc: usize,
    per: usize,
    steps: usize,
    kappa: Option<f64>,
    nu: Option<f64>,
    viscosity_form: ViscosityForm,
) -> (((f64, f64), [f64; 5]), usize) {
    let params = FluidParams {
        volume_correction: kappa,
        viscosity: nu,
        viscosity_form,
        ..FluidParams::default()
    };
    let mut dam = DamBreak::new(nc, per, params);
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    let mut t = [0.0; 5];
    let clock = Instant::now();
    for s in 0..steps {
        let r = dam.step();
        t[1] += r.transfer_seconds;
        t[2] += r.projection_seconds;
        t[3] += r.viscosity_seconds;
        t[4] += r.advection_seconds;
        if s % 10 == 9 || s + 1 == steps {
            let v = dam.half_full_drift();
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    t[0] = clock.elapsed().as_secs_f64();
    (((lo, hi), t.map(|v| v * 1e3 / steps as f64)), dam.x.len())
}

/// Volume drift and cost of the dam break against sampling density (`numerics.sampling`).
fn sampling(short: bool) {
    let (nc, steps) = if short { (12, 20) } else { (16, 120) };
    println!("\n## Dam-break volume against sampling density ({nc}³, FLIP 0.95, κ = 1, {steps} steps of 1/60 s)\n");
    println!("| particles per cell edge | particles | volume range | ms per step |");
    println!("|---:|---:|---:|---:|");
    for per in [2, 3, 4] {
        let (((lo, hi), t), n) =
            dam_break_sampled(nc, per, steps, Some(1.0), None, ViscosityForm::Decoupled);
        println!(
            "| {per} | {n} | {:+.1}% … {:+.1}% | {:.1} |",
            100.0 * lo,
            100.0 * hi,
            t[0]
        );
    }
}

/// Volume drift of the dam break against resolution and the correction's stiffness κ.
fn volume(short: bool) {
    let steps = if short { 20 } else { 120 };
    println!("\n## Dam-break volume against resolution and volume correction (FLIP 0.95, {steps} steps of 1/60 s)\n");
    println!("Volume: the half-full estimate (cells at least half full at rest density), relative to the particles' volume; range over the run.\n");
    println!("| grid | κ | volume range | ms per step |");
    println!("|---|---:|---:|---:|");
    let sizes: Vec<usize> = if short { vec![12] } else { vec![16, 24, 32] };
    for nc in sizes {
        for kappa in [None, Some(0.5), Some(1.0)] {
            let ((lo, hi), t) = dam_break(nc, steps, kappa, None);
            let k = kappa.map_or("off".to_string(), |v| format!("{v}"));
            println!(
                "| {nc}³ | {k} | {:+.1}% … {:+.1}% | {:.1} |",
                100.0 * lo,
                100.0 * hi,
                t[0]
            );
        }
    }
}

/// Where the dam break's half-full volume goes: with `r_c` the particle fill of each cell and
/// `V` the particles' volume, `half_full/V − 1 = −thin + underfill − excess`, where `thin` is
/// the particle volume in cells under half full (a sheet on a wall, spray), `underfill`
/// `Σ (1 − r_c)` over cells between half and full, and `excess` `Σ (r_c − 1)` over over-full
/// (compressed) cells, all over `V`. The volume correction acts on `excess` and on under-full
/// interior cells; `thin` is what the estimate cannot see.
fn volume_budget(short: bool) {
    let (nc, steps) = if short { (12, 20) } else { (16, 120) };
    println!("\n## Where the dam break's half-full volume goes ({nc}³, FLIP 0.95, {steps} steps of 1/60 s)\n");
    println!("| κ | t (s) | half-full | thin | underfill | excess | particles in the far wall's cells (x > 1 − Δx) |");
    println!("|---:|---:|---:|---:|---:|---:|---:|");
    let dx = 1.0 / nc as f64;
    for kappa in [Some(1.0), None] {
        let params = FluidParams {
            volume_correction: kappa,
            ..FluidParams::default()
        };
        let mut dam = DamBreak::new(nc, 2, params);
        for s in 0..steps {
            dam.step();
            if s % 10 != 9 {
                continue;
            }
            let DamBreak { g, x, m, v0, .. } = &dam;
            let r = cell_fill(&g.lattice(), x, m, DamBreak::RHO);
            let cell = dx.powi(3) / v0;
            let thin: f64 = r.iter().filter(|&&v| v < 0.5).sum::<f64>() * cell;
            let under: f64 = r
                .iter()
                .filter(|&&v| (0.5..1.0).contains(&v))
                .map(|v| 1.0 - v)
                .sum::<f64>()
                * cell;
            let excess: f64 = r.iter().filter(|&&v| v > 1.0).map(|v| v - 1.0).sum::<f64>() * cell;
            let half = dam.half_full_drift();
            let wall = x.iter().filter(|p| p.x > 1.0 - dx).count();
            let k = kappa.map_or("off".to_string(), |v| format!("{v}"));
            println!(
                "| {k} | {:.2} | {:+.1}% | {:.1}% | {:.1}% | {:.1}% | {wall} |",
                (s + 1) as f64 / 60.0,
                100.0 * half,
                100.0 * thin,
                100.0 * under,
                100.0 * excess,
            );
        }
    }
}
