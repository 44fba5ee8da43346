//! What the grid backend's choices cost (DEVELOPERS.md demand 1): kinetic-energy loss per
//! second for PIC, FLIP 0.95, FLIP 0.99 and APIC beside time per step (a freely rotating blob,
//! zero gravity), and the hydrostatic error of a tank at rest against resolution beside time
//! per step. Prints markdown.
//!
//! ```text
//! cargo run --release --example grid_study
//! cargo run --release --example grid_study -- --short
//! ```

use codim::grid::step::{step, FluidParams};
use codim::grid::{Apic, Flip, FluidBackend, MacGrid, Pic};
use nalgebra::Vector3;
use std::time::Instant;

fn lattice(nc: usize, keep: impl Fn(&Vector3<f64>) -> bool) -> Vec<Vector3<f64>> {
    let h = 0.5 / nc as f64;
    let mut x = Vec::new();
    for k in 0..2 * nc {
        for j in 0..2 * nc {
            for i in 0..2 * nc {
                let p = Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * h;
                if keep(&p) {
                    x.push(p);
                }
            }
        }
    }
    x
}

fn main() {
    let short = std::env::args().any(|a| a == "--short");
    let threads = rayon::current_num_threads();
    println!("Measured with `cargo run --release --example grid_study` on {threads} threads.\n");
    let nc = if short { 12 } else { 32 };
    let steps = if short { 10 } else { 60 };
    let dt = 1.0 / 60.0;
    let c = Vector3::repeat(0.5);
    let omega = Vector3::new(0.0, 0.0, 2.0);
    let x0 = lattice(nc, |p| (p - c).norm() < 0.25);
    let m = vec![1e-3; x0.len()];
    println!("## Kinetic energy of a freely rotating blob (r 0.25 m, 2 rad/s, zero gravity, {nc}³, {} particles, {:.2} s)\n", x0.len(), steps as f64 * dt);
    println!("| transfer | KE kept | KE loss per second | angular momentum kept | ms per step |");
    println!("|---|---:|---:|---:|---:|");
    let params = FluidParams {
        gravity: None,
        ..FluidParams::default()
    };
    let backends: Vec<(&str, Box<dyn FluidBackend>)> = vec![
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
        let mm = vec![1e-3; x.len()];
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
}
