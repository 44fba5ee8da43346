//! What solver accuracy costs (DEVELOPERS.md demand 1) and how close the kernels run to the
//! memory-bandwidth bound. Prints markdown; `--short` for the CI smoke run.
//!
//! ```text
//! cargo run --release --example solver_study            # full tables (several minutes)
//! cargo run --release --example solver_study -- --short
//! cargo run --release --example solver_study -- --model-only   # kernels and per-iteration model
//! ```

use codim::solver::{
    by_name, gallery, CsrMatrix, LinearOperator, LinearSolverExt, Params, Preconditioner,
    PreconditionerKind,
};
use rayon::prelude::*;
use std::time::Instant;

/// Best-of-`reps` seconds of `f`.
fn best<F: FnMut()>(reps: usize, mut f: F) -> f64 {
    (0..reps)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

/// Memory bandwidth in bytes/s: (read) the sum of a 512 MiB array, (triad) `a = b + s c` over
/// three 128 MiB arrays counted as 3 × 8 bytes per entry, both in parallel over all threads.
fn bandwidth() -> (f64, f64) {
    let n = 1 << 26;
    let a: Vec<f64> = (0..n).into_par_iter().map(|i| i as f64).collect();
    let read = best(5, || {
        // Eight independent accumulators, so the loop is bound by memory, not by add latency.
        let s: f64 = a
            .par_chunks(1 << 16)
            .map(|c| {
                let mut acc = [0.0f64; 8];
                for w in c.chunks_exact(8) {
                    for k in 0..8 {
                        acc[k] += w[k];
                    }
                }
                acc.iter().sum::<f64>()
            })
            .sum();
        std::hint::black_box(s);
    });
    let m = 1 << 24;
    let b: Vec<f64> = vec![1.0; m];
    let c: Vec<f64> = vec![2.0; m];
    let mut d: Vec<f64> = vec![0.0; m];
    let triad = best(5, || {
        d.par_chunks_mut(1 << 14)
            .zip(b.par_chunks(1 << 14))
            .zip(c.par_chunks(1 << 14))
            .for_each(|((d, b), c)| {
                for i in 0..d.len() {
                    d[i] = b[i] + 3.0 * c[i];
                }
            });
        std::hint::black_box(&d);
    });
    ((n * 8) as f64 / read, (m * 24) as f64 / triad)
}

fn main() {
    let short = std::env::args().any(|a| a == "--short");
    let threads = rayon::current_num_threads();
    let (bw_read, bw_triad) = bandwidth();
    println!("Measured with `cargo run --release --example solver_study` on {threads} threads.\n");
    println!("Memory bandwidth: read {:.1} GB/s (parallel sum of 512 MiB), triad {:.1} GB/s (a = b + s·c, 3 × 128 MiB, 24 B per entry).\n", bw_read / 1e9, bw_triad / 1e9);
    let sizes: Vec<(&str, CsrMatrix)> = if short {
        vec![
            ("poisson 32³", gallery::poisson3d(32)),
            ("convdiff 32³", gallery::convection_diffusion3d(32, 1.0)),
        ]
    } else {
        vec![
            ("poisson 64³", gallery::poisson3d(64)),
            ("poisson 96³", gallery::poisson3d(96)),
            ("convdiff 64³", gallery::convection_diffusion3d(64, 1.0)),
        ]
    };
    println!("## Kernels against the bandwidth bound (read bandwidth)\n");
    println!(
        "| matrix | rows | nnz | kernel | bytes moved (MB) | bound ms | measured ms | ratio |"
    );
    println!("|---|---:|---:|---|---:|---:|---:|---:|");
    for (label, a) in &sizes {
        let n = a.nrows();
        let x = vec![1.0; n];
        let mut y = vec![0.0; n];
        let bytes = a.spmv_bytes() as f64;
        let t = best(20, || a.apply(&x, &mut y));
        println!(
            "| {label} | {n} | {} | SpMV | {:.1} | {:.2} | {:.2} | {:.2} |",
            a.nnz(),
            bytes / 1e6,
            bytes / bw_read * 1e3,
            t * 1e3,
            t / (bytes / bw_read)
        );
        for kind in [PreconditionerKind::Jacobi, PreconditionerKind::Ilu0] {
            let p = kind.build(a).expect("preconditioner");
            // ILU sweep traffic: L and U values + column indices, row pointers, 1/u_ii,
            // r read, z written, one intermediate vector written and read.
            let pbytes = match kind {
                PreconditionerKind::Jacobi => (3 * n * 8) as f64,
                _ => (a.nnz() - n) as f64 * 12.0 + (n * 8 * 2 + n * 4) as f64 + (n * 8 * 4) as f64,
            };
            let t = best(20, || p.apply(&x, &mut y));
            if let Some(pp) = p.permuted() {
                // What the Krylov solvers use: the same factor applied in its level order.
                let t = best(20, || pp.apply(&x, &mut y));
                println!("| {label} | {n} | {} | {} apply, level-ordered | {:.1} | {:.2} | {:.2} | {:.2} |", a.nnz(), p.name(), pbytes / 1e6, pbytes / bw_read * 1e3, t * 1e3, t / (pbytes / bw_read));
            }
            println!(
                "| {label} | {n} | {} | {} apply | {:.1} | {:.2} | {:.2} | {:.2} |",
                a.nnz(),
                p.name(),
                pbytes / 1e6,
                pbytes / bw_read * 1e3,
                t * 1e3,
                t / (pbytes / bw_read)
            );
        }
    }
    // Per-iteration time against a bandwidth model: SpMVs + preconditioner sweeps + vector
    // passes (8 n bytes each), all at the read bandwidth.
    println!("\n## Per-iteration time against the bandwidth model (tol 1e-9)\n");
    println!("Model per iteration: CG = 1 SpMV + 1 sweep + 13 vector passes; BiCGSTAB = 2 SpMV + 2 sweeps + 20 passes; GMRES(50) = 1 SpMV + 1 sweep + (5(k+1) + 3) passes at inner step k (Gram–Schmidt), summed over the actual iterations. A Jacobi sweep is 3 passes.\n");
    println!("| matrix | solver | iterations | measured ms/it | model ms/it | ratio |");
    println!("|---|---|---:|---:|---:|---:|");
    for (label, a) in &sizes {
        let spd = label.starts_with("poisson");
        let n = a.nrows();
        let pass = (n * 8) as f64 / bw_read * 1e3;
        let spmv = a.spmv_bytes() as f64 / bw_read * 1e3;
        let ilu = ((a.nnz() - n) as f64 * 12.0 + (n * 8 * 2 + n * 4) as f64 + (n * 8 * 4) as f64)
            / bw_read
            * 1e3;
        let names: Vec<&str> = if spd {
            vec![
                "cg-mic0",
                "cg-jacobi",
                "bicgstab-ilu0",
                "bicgstab-jacobi",
                "gmres-ilu0",
            ]
        } else {
            vec!["bicgstab-ilu0", "bicgstab-jacobi", "gmres-ilu0"]
        };
        let b = vec![1.0; n];
        for s in names {
            let params = Params {
                tol: 1e-9,
                history: false,
                ..Params::default()
            };
            let Ok((_, info)) = by_name(s, params).expect("name").solve(a, &b) else {
                continue;
            };
            let it = info.iterations.max(1);
            let sweep = if s.ends_with("jacobi") {
                3.0 * pass
            } else {
                ilu
            };
            let model = if s.starts_with("cg") {
                spmv + sweep + 13.0 * pass
            } else if s.starts_with("bicgstab") {
                2.0 * spmv + 2.0 * sweep + 20.0 * pass
            } else {
                let passes: f64 = (0..it)
                    .map(|j| (5 * ((j % 50) + 1) + 3) as f64)
                    .sum::<f64>()
                    / it as f64;
                spmv + sweep + passes * pass
            };
            let measured = info.solve_seconds / it as f64 * 1e3;
            println!(
                "| {label} | {s} | {it} | {measured:.2} | {model:.2} | {:.2} |",
                measured / model
            );
        }
    }
    if std::env::args().any(|a| a == "--model-only") {
        return;
    }
    let tols: Vec<f64> = if short {
        vec![1e-3, 1e-9]
    } else {
        vec![1e-3, 1e-4, 1e-6, 1e-8, 1e-9, 1e-10, 1e-12]
    };
    println!("\n## Time and iterations against tolerance (rhs = ones; setup + solve seconds)\n");
    for (label, a) in &sizes {
        let spd = label.starts_with("poisson");
        let solvers: Vec<&str> = if spd {
            vec![
                "cg-mic0",
                "cg-ic0",
                "cg-jacobi",
                "bicgstab-ilu0",
                "bicgstab-jacobi",
                "gmres-ilu0",
                "direct-cholesky",
            ]
        } else {
            vec![
                "bicgstab-ilu0",
                "bicgstab-jacobi",
                "gmres-ilu0",
                "gmres-jacobi",
                "direct",
            ]
        };
        let b = vec![1.0; a.nrows()];
        println!("### {label}\n");
        let mut head = String::from("| solver |");
        let mut sep = String::from("|---|");
        for t in &tols {
            head += &format!(" {t:.0e} |");
            sep += "---:|";
        }
        println!("{head}\n{sep}");
        for s in solvers {
            let mut line = format!("| {s} |");
            if s.starts_with("direct") && a.nrows() > 100_000 {
                // Measured: faer's LU of the 64³ convection–diffusion matrix passed 15 GB of
                // memory before we stopped it; 3-D fill is the reason.
                line += " not run above 100k rows: 3-D fill (LU of convdiff 64³ passed 15 GB) |";
                println!("{line}");
                continue;
            }
            for &tol in &tols {
                let params = Params {
                    tol,
                    history: false,
                    ..Params::default()
                };
                match by_name(s, params).expect("name").solve(a, &b) {
                    Ok((_, info)) => {
                        line += &format!(
                            " {:.2} s / {} it |",
                            info.setup_seconds + info.solve_seconds,
                            info.iterations
                        )
                    }
                    Err(e) => line += &format!(" failed: {e} |"),
                }
                if s.starts_with("direct") {
                    // A direct solve does not depend on the tolerance.
                    break;
                }
            }
            println!("{line}");
        }
        println!();
    }
}
