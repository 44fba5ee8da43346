//! What f32 storage buys the linear solves (`Params::precision`): for each matrix and solver,
//! iterations, set-up and solve time and the true relative residual `‖b − A x‖/‖b‖` (in f64)
//! of `f64`, `mixed` (f32 factor) and `refined` (f32 matrix and factor inside f64 iterative
//! refinement), and the kernels (SpMV, ILU/IC sweep) in each storage. Prints markdown.
//!
//! ```text
//! cargo run --release --example precision_study                 # Poisson 96³, convdiff 64³
//! cargo run --release --example precision_study -- --short      # CI smoke run (24³)
//! cargo run --release --example precision_study -- --system DIR  # add a dumped system
//!                      # (`codim run SCENE --dump-system K` writes DIR/matrix.mtx, rhs.mtx)
//! cargo run --release --example precision_study -- --repeat 5 --tol 1e-9
//! ```

use codim::io::mtx;
use codim::solver::{
    by_name, gallery, relative_residual, CsrMatrix, Ilu0, LinearOperator, LinearSolverExt, Mic0,
    Params, Precision, Preconditioner,
};
use std::path::PathBuf;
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

struct Case {
    label: String,
    a: CsrMatrix,
    b: Vec<f64>,
    solvers: Vec<&'static str>,
}

struct Options {
    short: bool,
    repeat: usize,
    tol: f64,
    systems: Vec<PathBuf>,
}

fn options() -> Options {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut o = Options {
        short: false,
        repeat: 3,
        tol: 1e-9,
        systems: Vec::new(),
    };
    let mut k = 0;
    while k < args.len() {
        let value = |k: usize| {
            args.get(k + 1).cloned().unwrap_or_else(|| {
                eprintln!("{} needs a value", args[k]);
                std::process::exit(2)
            })
        };
        match args[k].as_str() {
            "--short" => o.short = true,
            "--repeat" => {
                o.repeat = value(k).parse().unwrap_or(3).max(1);
                k += 1;
            }
            "--tol" => {
                o.tol = value(k).parse().unwrap_or(1e-9);
                k += 1;
            }
            "--system" => {
                o.systems.push(PathBuf::from(value(k)));
                k += 1;
            }
            other => {
                eprintln!("unknown argument {other}; see the example's docs");
                std::process::exit(2)
            }
        }
        k += 1;
    }
    o
}

fn cases(o: &Options) -> Vec<Case> {
    let n = |full: usize| if o.short { 24 } else { full };
    let poisson = gallery::poisson3d(n(96));
    let convdiff = gallery::convection_diffusion3d(n(64), 1.0);
    let mut v = vec![
        Case {
            label: format!("Poisson {}³", n(96)),
            b: vec![1.0; poisson.nrows()],
            a: poisson,
            solvers: vec!["cg-mic0", "bicgstab-ilu0"],
        },
        Case {
            label: format!("convdiff {}³", n(64)),
            b: vec![1.0; convdiff.nrows()],
            a: convdiff,
            solvers: vec!["bicgstab-ilu0", "gmres-ilu0"],
        },
    ];
    for dir in &o.systems {
        let read = || -> Result<Case, Box<dyn std::error::Error>> {
            let a = CsrMatrix::from_sprs(&mtx::read_matrix(&dir.join("matrix.mtx"))?)?;
            let b = mtx::read_vector(&dir.join("rhs.mtx"))?;
            Ok(Case {
                label: format!("dumped {}", dir.display()),
                a,
                b,
                solvers: vec!["bicgstab-ilu0", "gmres-ilu0"],
            })
        };
        match read() {
            Ok(c) => v.push(c),
            Err(e) => {
                eprintln!("{}: {e}", dir.display());
                std::process::exit(1)
            }
        }
    }
    v
}

/// SpMV and sweep times in both storages.
fn kernels(cases: &[Case], reps: usize) {
    println!("## Kernels (best of {reps}, ms)\n");
    println!("| matrix | rows | nnz | SpMV f64 | SpMV f32 | ratio | sweep | sweep f64 | sweep f32 | ratio |");
    println!("|---|---:|---:|---:|---:|---:|---|---:|---:|---:|");
    for c in cases {
        let n = c.a.nrows();
        let lo: CsrMatrix<f32> = c.a.cast();
        let x = vec![1.0; n];
        let mut y = vec![0.0; n];
        let t64 = best(reps * 5, || c.a.apply(&x, &mut y));
        let t32 = best(reps * 5, || lo.apply(&x, &mut y));
        let spd = c.solvers[0].starts_with("cg");
        let (name, p64, p32): (&str, Box<dyn Preconditioner>, Box<dyn Preconditioner>) = if spd {
            match (Mic0::<f64>::new(&c.a), Mic0::<f32>::new(&c.a)) {
                (Ok(a), Ok(b)) => ("mic0", Box::new(a), Box::new(b)),
                _ => continue,
            }
        } else {
            match (Ilu0::<f64>::new(&c.a), Ilu0::<f32>::new(&c.a)) {
                (Ok(a), Ok(b)) => ("ilu0", Box::new(a), Box::new(b)),
                _ => continue,
            }
        };
        // What the Krylov solvers apply: the level-ordered factor where there is one.
        let apply = |p: &dyn Preconditioner, y: &mut [f64]| match p.permuted() {
            Some(pp) => best(reps * 5, || pp.apply(&x, y)),
            None => best(reps * 5, || p.apply(&x, y)),
        };
        let s64 = apply(p64.as_ref(), &mut y);
        let s32 = apply(p32.as_ref(), &mut y);
        let how = if p64.permuted().is_some() {
            "level-ordered"
        } else {
            "serial"
        };
        println!(
            "| {} | {n} | {} | {:.2} | {:.2} | {:.2} | {name} {how} | {:.2} | {:.2} | {:.2} |",
            c.label,
            c.a.nnz(),
            t64 * 1e3,
            t32 * 1e3,
            t64 / t32,
            s64 * 1e3,
            s32 * 1e3,
            s64 / s32
        );
    }
    println!();
}

fn solves(cases: &[Case], o: &Options) {
    println!(
        "## Solves (tol {:e}, a fresh solver per solve, set-up included, best of {})\n",
        o.tol, o.repeat
    );
    println!("| matrix | solver | precision | iterations | setup s | solve s | total s | speed-up | true residual |");
    println!("|---|---|---|---:|---:|---:|---:|---:|---:|");
    for c in cases {
        for &name in &c.solvers {
            let mut base = None;
            for precision in [Precision::F64, Precision::Mixed, Precision::Refined] {
                let params = Params {
                    tol: o.tol,
                    history: false,
                    precision,
                    ..Params::default()
                };
                let mut fastest: Option<(f64, f64, f64, usize, f64)> = None;
                let mut failed = None;
                for _ in 0..o.repeat {
                    let mut s = match by_name(name, params) {
                        Ok(s) => s,
                        Err(e) => {
                            failed = Some(e.to_string());
                            break;
                        }
                    };
                    match s.solve(&c.a, &c.b) {
                        Ok((x, info)) => {
                            let total = info.setup_seconds + info.solve_seconds;
                            if fastest.is_none_or(|f| total < f.0) {
                                let res = relative_residual(&c.a, &c.b, &x);
                                fastest = Some((
                                    total,
                                    info.setup_seconds,
                                    info.solve_seconds,
                                    info.iterations,
                                    res,
                                ));
                            }
                        }
                        Err(e) => {
                            failed = Some(e.to_string());
                            break;
                        }
                    }
                }
                match (fastest, failed) {
                    (Some((total, setup, solve, it, res)), None) => {
                        let b = *base.get_or_insert(total);
                        println!(
                            "| {} | {name} | {precision} | {it} | {setup:.3} | {solve:.3} | {total:.3} | {:.2}× | {res:.2e} |",
                            c.label,
                            b / total
                        );
                    }
                    (_, Some(e)) => println!(
                        "| {} | {name} | {precision} | – | – | – | – | – | failed: {e} |",
                        c.label
                    ),
                    (None, None) => unreachable!("repeat ≥ 1"),
                }
            }
        }
    }
    println!();
}

fn main() {
    let o = options();
    let threads = rayon::current_num_threads();
    println!(
        "Measured with `cargo run --release --example precision_study` on {threads} threads.\n"
    );
    let cases = cases(&o);
    kernels(&cases, o.repeat);
    solves(&cases, &o);
}
