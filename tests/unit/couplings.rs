//! The three couplings checked against each other (paper §7): on random films (no volume) the
//! monolithic system of eq. 24, the film-only solve and the split scheme agree to the solver
//! tolerance; on random droplets with a volume the split scheme converges to the monolithic
//! one as Δt → 0 and the film-only one refuses; the monolithic solve agrees with a direct
//! LU of the very system it assembled; the immersed skin is the plain projection without
//! tension and spreads the tension's whole impulse to the grid with it; and the explicit
//! coupling is the plain projection without tension and holds a resting drop at 2σ/R.

use codim::coupling::{
    Coupling, CouplingError, CouplingInput, CouplingSolvers, Explicit, FilmOnly, Immersed,
    Monolithic, Split, SystemDump,
};
use codim::forces::{self, SurfaceParams, SurfaceSystem};
use codim::grid::{FluidBackend, MacBackend, Pic};
use codim::mls::BasisKind;
use codim::particles::Codim;
use codim::proptest::{droplet_state, droplet_with, DropletState};
use codim::solver::{
    CsrMatrix, DirectLu, LinearSolver, LinearSolverExt, Params, SolverSpec, WithFallback,
};
use nalgebra::Vector3;
use proptest::prelude::*;

fn solver() -> Box<dyn LinearSolver> {
    Box::new(WithFallback::new(SolverSpec::BICGSTAB_ILU0.build(Params {
        tol: 1e-12,
        ..Params::default()
    })))
}

fn surface(st: &DropletState, dt: f64) -> SurfaceSystem {
    forces::build(
        &st.particles,
        &SurfaceParams {
            sigma: st.sigma,
            h: st.grid.dx,
            dt,
            basis: BasisKind::Quadratic,
            rim_tension: false,
            rim_modulation: None,
            tension_modulation: None,
            bud_tension: false,
            skin_edge_tension: false,
        },
    )
    .expect("forces")
}

/// The state's grid as a backend, labelled from its volume particles (none for a film).
fn backend(st: &DropletState) -> MacBackend<Pic> {
    let mut b = MacBackend::new(st.grid.clone(), Pic);
    let vol: Vec<Vector3<f64>> = (0..st.particles.len())
        .filter(|&i| st.particles.codim[i] == Codim::Volume)
        .map(|i| st.particles.x[i])
        .collect();
    b.classify(&vol, None);
    b.set_volume_target(None);
    b
}

struct Outcome {
    /// `uⁿ⁺¹ − u**` over the codim-1/2 subset.
    du: Vec<Vector3<f64>>,
    /// `vⁿ⁺¹ − v**` on the faces.
    dv: Vec<f64>,
    report: codim::coupling::CouplingReport,
}

fn run(
    c: &mut dyn Coupling,
    st: &DropletState,
    sys: &SurfaceSystem,
    dt: f64,
    with_grid: bool,
    keep: bool,
) -> Result<Outcome, CouplingError> {
    let x: Vec<Vector3<f64>> = sys.rows.iter().map(|&i| st.particles.x[i]).collect();
    let u0: Vec<Vector3<f64>> = sys.rows.iter().map(|&i| st.particles.u[i]).collect();
    let mut u = u0.clone();
    let mut b = backend(st);
    let volume_particles = st.particles.len() - sys.rows.len();
    let p = &st.particles;
    let skin: Vec<bool> = sys.rows.iter().map(|&i| p.is_volume_skin(i)).collect();
    let input = CouplingInput {
        surface: sys,
        x: &x,
        u: &mut u,
        skin_normals: None,
        ghost_fluid: false,
        volume_skin: Some(&skin),
        density: 1000.0,
        dt,
        volume_particles,
        keep_system: keep,
    };
    let mut s = solver();
    let vol: Option<&mut dyn FluidBackend> = if with_grid { Some(&mut b) } else { None };
    let report = c.solve(
        input,
        vol,
        CouplingSolvers {
            coupled: s.as_mut(),
            pressure: None,
        },
    )?;
    let dv = face_change(&b, st);
    Ok(Outcome {
        du: u.iter().zip(&u0).map(|(a, b)| a - b).collect(),
        dv,
        report,
    })
}

/// `vⁿ⁺¹ − v**` on every face of `b` against the state's grid.
fn face_change(b: &MacBackend<Pic>, st: &DropletState) -> Vec<f64> {
    (0..3)
        .flat_map(|a| {
            b.grid.u[a]
                .iter()
                .zip(&st.grid.u[a])
                .map(|(n, o)| n - o)
                .collect::<Vec<_>>()
        })
        .collect()
}

/// The state's grid after the plain free-surface projection, and its change `vⁿ⁺¹ − v**`
/// on the faces.
fn plain_projection(st: &DropletState) -> (MacBackend<Pic>, Vec<f64>) {
    let mut b = backend(st);
    b.project(solver().as_mut()).expect("projection");
    let dv = face_change(&b, st);
    (b, dv)
}

/// `(|a − b|, |a|)` of two face changes.
fn gap(a: &[f64], b: &[f64]) -> (f64, f64) {
    let d = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>();
    (d.sqrt(), a.iter().map(|x| x * x).sum::<f64>().sqrt())
}

fn norm(v: &[Vector3<f64>]) -> f64 {
    v.iter().map(|w| w.norm_squared()).sum::<f64>().sqrt()
}

fn rel(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    let d: Vec<Vector3<f64>> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    norm(&d) / norm(a).max(1e-300)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(6))]

    #[test]
    fn the_three_couplings_agree_on_films(st in droplet_with(false)) {
        let dt = 0.003;
        let sys = surface(&st, dt);
        // The monolithic system assembled on a grid without fluid cells: the codim-1/2 rows
        // of eq. 24 as one system, against the film solve's three.
        let mono = run(&mut Monolithic, &st, &sys, dt, true, false).expect("monolithic");
        prop_assert_eq!(mono.report.constraint_faces, 0);
        let film = run(&mut FilmOnly, &st, &sys, dt, false, false).expect("film-only");
        let split = run(&mut Split::default(), &st, &sys, dt, true, false).expect("split");
        let (a, b) = (rel(&film.du, &mono.du), rel(&film.du, &split.du));
        prop_assert!(norm(&film.du) > 0.0);
        prop_assert!(a < 1e-8 && b < 1e-8, "film vs monolithic {:e}, vs split {:e}", a, b);
        // Without fluid cells only the walls' faces change (to the solid's velocity), alike.
        prop_assert!(mono.dv.iter().zip(&split.dv).all(|(a, b)| a == b));
    }

    #[test]
    fn split_converges_to_monolithic_as_the_step_shrinks(st in droplet_with(true)) {
        let diff = |dt: f64, st: &DropletState| {
            let sys = surface(st, dt);
            let m = run(&mut Monolithic, st, &sys, dt, true, false).expect("monolithic");
            let s = run(&mut Split::default(), st, &sys, dt, true, false).expect("split");
            let du = rel(&m.du, &s.du);
            let dvn: f64 = m.dv.iter().map(|d| d * d).sum::<f64>().sqrt();
            let dvd: f64 = m.dv.iter().zip(&s.dv).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
            (du, dvd / dvn.max(1e-300), m.report.constraint_faces)
        };
        let (du1, dv1, faces) = diff(0.004, &st);
        let (du2, dv2, _) = diff(0.001, &st);
        prop_assert!(faces > 0);
        println!("split vs monolithic: Δt 4 ms: {du1:.2e} (u), {dv1:.2e} (v); 1 ms: {du2:.2e}, {dv2:.2e}");
        prop_assert!(du2 <= 0.5 * du1 || du2 < 1e-9, "u: {:e} → {:e}", du1, du2);
        prop_assert!(dv2 <= 0.5 * dv1 || dv2 < 1e-9, "v: {:e} → {:e}", dv1, dv2);
        // The film-only coupling has no volume to couple with.
        let sys = surface(&st, 0.001);
        let e = run(&mut FilmOnly, &st, &sys, 0.001, true, false);
        let refused = matches!(e, Err(CouplingError::VolumeNotSupported { .. }));
        prop_assert!(refused, "film-only on a volume: {:?}", e.err());
    }

    #[test]
    fn the_monolithic_solve_agrees_with_a_direct_lu_of_its_system(st in droplet_state()) {
        let sys = surface(&st, 0.003);
        let out = run(&mut Monolithic, &st, &sys, 0.003, true, true).expect("monolithic");
        let Some(SystemDump::Coupled(k)) = out.report.system else {
            return Err(TestCaseError::fail("the coupled system is kept"));
        };
        let (d, n) = distance_to_lu(&k);
        prop_assert!(d <= 1e-8 * n, "iterative vs LU: {:e} of {:e}", d, n);
        prop_assert_eq!(k.velocities, 3 * sys.rows.len());
    }

    #[test]
    fn an_immersed_skin_without_tension_is_the_plain_projection(st in droplet_with(true)) {
        let dt = 0.003;
        let mut sys = surface(&st, dt);
        let n = sys.rows.len();
        sys.fbar.iter_mut().for_each(|f| *f = Vector3::zeros());
        sys.lbar = CsrMatrix::from_triplets(n, n, &[]).expect("empty L̄");
        let imm = run(&mut Immersed, &st, &sys, dt, true, false).expect("immersed");
        prop_assert_eq!(imm.report.constraint_faces, 0);
        let (b, dv) = plain_projection(&st);
        let (diff, size) = gap(&dv, &imm.dv);
        prop_assert!(size > 0.0);
        prop_assert!(diff <= 1e-9 * size, "immersed vs projection: {:e} of {:e}", diff, size);
        // The skin moves with the projected grid: each component of its new velocity is a
        // weighted mean of its trilinear stencil's face velocities, so it lies within them.
        let mut worst: f64 = 0.0;
        for (k, &i) in sys.rows.iter().enumerate() {
            let u = st.particles.u[i] + imm.du[k];
            for a in 0..3 {
                let Some(sten) = b.grid.stencil(a, &st.particles.x[i]) else { continue };
                let vals: Vec<f64> = (0..8).filter(|&j| sten.w[j] > 0.0).map(|j| b.grid.u[a][sten.idx[j]]).collect();
                let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                worst = worst.max(lo - u[a]).max(u[a] - hi);
            }
        }
        println!("immersed without tension: grid {diff:.1e} of {size:.1e}; skin outside its faces by {worst:.1e} m/s");
        prop_assert!(worst <= 1e-9, "skin outside its faces' velocities by {:e} m/s", worst);
    }

    #[test]
    fn an_immersed_skin_hands_its_tension_impulse_to_the_grid(st in droplet_with(true)) {
        let dt = 0.003;
        let sys = surface(&st, dt);
        let imm = run(&mut Immersed, &st, &sys, dt, true, true).expect("immersed");
        let Some(SystemDump::Coupled(k)) = imm.report.system else {
            return Err(TestCaseError::fail("the coupled system is kept"));
        };
        // The system is well posed: the iterative answer is the direct one.
        let (d, n) = distance_to_lu(&k);
        prop_assert!(d <= 1e-8 * n, "iterative vs LU: {:e} of {:e}", d, n);
        // The spread impulses sum to the tension's: Σ_f M_f ν_f = Σ_p (Δt f̄ + L̄ u)_p.
        let start = k.immersed_start();
        let nu = &k.solution[start..start + k.immersed.len()];
        prop_assert!(!nu.is_empty());
        let u: Vec<Vector3<f64>> = (0..sys.rows.len())
            .map(|p| {
                let o = k.velocity_start() + 3 * p;
                Vector3::new(k.solution[o], k.solution[o + 1], k.solution[o + 2])
            })
            .collect();
        let mut tension = Vector3::zeros();
        for p in 0..sys.rows.len() {
            let (cols, vals) = sys.lbar.row(p);
            let lu: Vector3<f64> = cols.iter().zip(vals).map(|(&q, &v)| v * u[q as usize]).sum();
            tension += dt * sys.fbar[p] + lu;
        }
        let scale: f64 = (0..sys.rows.len()).map(|p| (dt * sys.fbar[p]).norm()).sum();
        let spread = immersed_impulse(&k, &st, nu);
        println!("immersed impulse {spread:?} vs tension {tension:?} (scale {scale:.2e})");
        prop_assert!((spread - tension).norm() <= 1e-6 * scale, "{:?} vs {:?}", spread, tension);
    }

    #[test]
    fn a_skin_particle_away_from_the_volume_keeps_its_own_rows(st in droplet_with(true)) {
        // One skin particle moved to the box's corner cell, far from every fluid cell: no face
        // it reaches is next to the liquid, so it cannot be immersed and keeps its own mass
        // (and an isolated MLS neighbourhood).
        let mut st = st;
        let k0 = (0..st.particles.len()).find(|&i| st.particles.is_volume_skin(i)).expect("a skin");
        st.particles.x[k0] = st.grid.origin + Vector3::repeat(0.6 * st.grid.dx);
        let dt = 0.003;
        let sys = surface(&st, dt);
        let out = run(&mut Immersed, &st, &sys, dt, true, false).expect("immersed");
        let k = sys.rows.iter().position(|&i| i == k0).expect("in the subset");
        prop_assert!(!out.report.immersed[k], "the stray skin particle was immersed");
        let others = out.report.immersed.iter().filter(|&&b| b).count();
        prop_assert!(2 * others >= sys.rows.len(), "only {} of {} immersed", others, sys.rows.len());
        prop_assert!(out.du.iter().all(|d| d.iter().all(|c| c.is_finite())));
        prop_assert!(out.dv.iter().all(|d| d.is_finite()));
    }
}

/// `Σ_f M_f ν_f` per component from a kept system: the immersed faces' rows are `ν_f − … = …`
/// with `M_f = θ ρ Δx³`; without the ghost fluid (as here) `θ = 1`.
fn immersed_impulse(
    k: &codim::coupling::CoupledSystem,
    st: &DropletState,
    nu: &[f64],
) -> Vector3<f64> {
    let mf = 1000.0 * st.grid.dx.powi(3);
    let mut out = Vector3::zeros();
    for (l, v) in nu.iter().enumerate() {
        out[k.immersed[l].0] += mf * v;
    }
    out
}

/// `(|x_LU − x|, |x_LU|)` for a kept system's solution `x` against a direct LU of it.
fn distance_to_lu(k: &codim::coupling::CoupledSystem) -> (f64, f64) {
    let (x, _) = DirectLu::default().solve(&k.matrix, &k.rhs).expect("LU");
    let d: f64 = x
        .iter()
        .zip(&k.solution)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    (d, x.iter().map(|a| a * a).sum::<f64>().sqrt())
}

/// The immersed skin's tangential redistribution on a flat square lattice (spacing `s`,
/// `h = 4 s`, 41 × 41) with a hole of radius 1.5 s at its centre: every displacement lies in
/// the plane (normal part removed), a uniform patch away from the hole and the lattice's edge
/// does not move, the hole's rim moves into the hole, and no particle moves more than `β h`;
/// a coincident pair stays finite.
#[test]
fn the_tangential_shift_moves_a_skin_into_its_holes_and_leaves_a_uniform_patch() {
    use codim::step::advect::tangential_shift;
    let (s, n) = (1e-3, 41usize);
    let h = 4.0 * s;
    let c = Vector3::new(20.0 * s, 20.0 * s, 0.0);
    let x: Vec<Vector3<f64>> = (0..n * n)
        .map(|k| Vector3::new((k % n) as f64 * s, (k / n) as f64 * s, 0.0))
        .filter(|x| (x - c).norm() > 1.5 * s)
        .collect();
    let normals = vec![Vector3::z(); x.len()];
    let on = vec![true; x.len()];
    let beta = 0.05;
    let all: Vec<usize> = (0..x.len()).collect();
    let d = tangential_shift(&x, &normals, &on, |_| all.iter().copied(), h, beta);
    let (mut rim, mut patch) = (0, 0);
    for (k, (xk, dk)) in x.iter().zip(&d).enumerate() {
        assert_eq!(dk.z, 0.0, "particle {k} left the plane");
        assert!(
            dk.norm() <= beta * h * (1.0 + 1e-12),
            "particle {k} moved {}",
            dk.norm()
        );
        let r = (xk - c).norm();
        let edge = [xk.x, xk.y, 40.0 * s - xk.x, 40.0 * s - xk.y]
            .into_iter()
            .fold(f64::INFINITY, f64::min);
        if r < 2.5 * s {
            rim += 1;
            assert!(
                dk.dot(&(c - xk)) > 0.1 * beta * h * r,
                "rim particle {k} at {r:e} m moved {dk:?}, not into the hole"
            );
        } else if r > 1.5 * s + h && edge > h {
            patch += 1;
            assert!(
                dk.norm() < 1e-12 * h,
                "uniform patch particle {k} moved {dk:?}"
            );
        }
    }
    assert!(rim >= 8 && patch > 100, "rim {rim}, patch {patch}");
    // Two coincident particles (a degenerate neighbourhood): no direction between them, so
    // they push each other nowhere, and every displacement stays finite and bounded.
    let mut y = x.clone();
    y.push(y[0]);
    let normals = vec![Vector3::z(); y.len()];
    let on = vec![true; y.len()];
    let all: Vec<usize> = (0..y.len()).collect();
    let e = tangential_shift(&y, &normals, &on, |_| all.iter().copied(), h, beta);
    assert!(e
        .iter()
        .all(|v| v.iter().all(|c| c.is_finite()) && v.norm() <= beta * h * (1.0 + 1e-12)));
    assert_eq!(e[0], e[y.len() - 1], "coincident particles moved apart");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(6))]

    #[test]
    fn an_explicit_coupling_without_tension_is_the_plain_projection(st in droplet_with(true)) {
        let dt = 0.003;
        let mut sys = surface(&st, dt);
        sys.fbar.iter_mut().for_each(|f| *f = Vector3::zeros());
        let out = run(&mut Explicit, &st, &sys, dt, true, false).expect("explicit");
        let (_, dv) = plain_projection(&st);
        let (diff, size) = gap(&dv, &out.dv);
        prop_assert!(size > 0.0);
        prop_assert!(diff <= 1e-12 * size, "explicit vs projection: {:e} of {:e}", diff, size);
        // The skin's rows are left to the grid: their velocities are not touched.
        prop_assert!(out.du.iter().all(|d| *d == Vector3::zeros()));
    }
}

/// A droplet at rest (R = 8 cells, σ = 0.03 N/m) through the explicit coupling from zero
/// velocity: the liquid's pressure is Young–Laplace's `2σ/R` throughout (the jump the skin
/// carries, held at the air cells), and the skin's jumps themselves average to it.
#[test]
fn an_explicit_coupling_holds_a_resting_drop_at_its_laplace_pressure() {
    let params = codim::validate::droplet::DropletParams {
        epsilon: 0.0,
        ..codim::validate::droplet::DropletParams::default()
    };
    let (r, sigma) = (params.radius, params.sigma);
    let sim = params.simulation().expect("droplet");
    let lat = sim.lattice();
    let mut p = sim.state.particles.clone();
    p.u.iter_mut().for_each(|u| *u = Vector3::zeros());
    let st = DropletState {
        grid: codim::grid::MacGrid::new(lat.n, lat.dx, lat.origin),
        particles: p,
        sigma,
        with_volume: true,
    };
    let dt = 0.003;
    let sys = surface(&st, dt);
    let skin: Vec<bool> = sys
        .rows
        .iter()
        .map(|&i| st.particles.is_volume_skin(i))
        .collect();
    let normals: Vec<Vector3<f64>> = sys.rows.iter().map(|&i| st.particles.normal[i]).collect();
    let jumps = codim::coupling::capillary_jumps(&sys, &normals, &skin);
    let carried: Vec<f64> = jumps.iter().copied().filter(|j| *j != 0.0).collect();
    let mean = carried.iter().sum::<f64>() / carried.len() as f64;
    let laplace = 2.0 * sigma / r;
    println!(
        "skin jumps: {} particles, mean {mean:.3} Pa against 2σ/R = {laplace:.3} Pa",
        carried.len()
    );
    assert!(
        carried.len() * 10 >= sys.rows.len() * 9,
        "most of the skin carries a jump"
    );
    assert!(
        (mean / laplace - 1.0).abs() < 0.05,
        "mean jump {mean} Pa, 2σ/R {laplace} Pa"
    );

    let x: Vec<Vector3<f64>> = sys.rows.iter().map(|&i| st.particles.x[i]).collect();
    let mut u = vec![Vector3::zeros(); sys.rows.len()];
    let mut b = backend(&st);
    let mut s = solver();
    let report = Explicit
        .solve(
            CouplingInput {
                surface: &sys,
                x: &x,
                u: &mut u,
                skin_normals: Some(&normals),
                ghost_fluid: true,
                volume_skin: Some(&skin),
                density: 1000.0,
                dt,
                volume_particles: st.particles.len() - sys.rows.len(),
                keep_system: false,
            },
            Some(&mut b),
            CouplingSolvers {
                coupled: s.as_mut(),
                pressure: None,
            },
        )
        .expect("explicit");
    // The cells within R/2 of the centre.
    let c = Vector3::repeat(2.0 * r);
    let n = lat.n;
    let inner: Vec<f64> = (0..n[0] * n[1] * n[2])
        .filter(|&k| {
            let ijk = Vector3::new(k % n[0], (k / n[0]) % n[1], k / (n[0] * n[1]));
            let x = lat.origin + (ijk.cast::<f64>() + Vector3::repeat(0.5)) * lat.dx;
            (x - c).norm() < 0.5 * r
        })
        .map(|k| report.pressure[k])
        .collect();
    let pm = inner.iter().sum::<f64>() / inner.len() as f64;
    let spread = inner.iter().map(|q| (q - pm).abs()).fold(0.0, f64::max);
    println!(
        "explicit: pressure within R/2 {pm:.3} Pa (±{spread:.2e}) against 2σ/R = {laplace:.3} Pa"
    );
    assert!(
        (pm / laplace - 1.0).abs() < 0.05,
        "pressure {pm} Pa, 2σ/R {laplace} Pa"
    );
    assert!(
        spread < 0.01 * laplace,
        "the inner pressure varies by {spread} Pa"
    );
}

/// `coupling = "auto"` keeps the paper's system for every scene in `scenes/` (their tension
/// shapes the flow: cell Bond numbers 0.05–0.33 or no gravity) and takes the explicit one for
/// water in a box of metre scale, and only where the step is inside its bound.
#[test]
fn auto_takes_the_explicit_coupling_only_for_weak_tension() {
    use codim::scene::CouplingKind;
    use codim::sim::builder::resolved_coupling;
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).expect("scenes/") {
        let path = entry.expect("entry").path();
        if path.extension().is_some_and(|e| e == "toml") {
            let s = codim::scene::load(&path).expect("scene");
            let k = resolved_coupling(&s);
            assert!(
                matches!(k, CouplingKind::Monolithic),
                "{}: {k:?}",
                path.display()
            );
            seen += 1;
        }
    }
    assert!(seen >= 9, "only {seen} scenes");
    let water = |dt: f64, sigma: f64| {
        format!(
            r#"
name = "water"
description = "a dam break"
source = "test"
effects = ["gravity", "surface-tension"]
[domain]
min = [0.0, 0.0, 0.0]
max = [1.0, 0.5, 1.0]
resolution = 32
[time]
dt = {dt}
duration = 0.1
frame_rate = 25
[fluid]
surface_tension = {sigma}
[[emitter]]
kind = "box"
min = [0.0, 0.0, 0.0]
max = [0.4, 0.5, 0.6]
"#
        )
    };
    let kind = |dt: f64, sigma: f64| {
        resolved_coupling(&codim::scene::parse(&water(dt, sigma), "water").expect("scene"))
    };
    // Δt_c = 0.26 s at σ = 0.072 N/m, Δx = 1/32 m; the cell's Bond number 133.
    assert_eq!(kind(0.01, 0.072), CouplingKind::Explicit);
    assert_eq!(
        kind(0.05, 0.072),
        CouplingKind::Monolithic,
        "Δt above 0.1 Δt_c"
    );
    // σ = 2 N/m, Δt = 1 ms: Δt = 0.02 Δt_c, but the cell's Bond number is 4.8.
    assert_eq!(
        kind(0.001, 2.0),
        CouplingKind::Monolithic,
        "tension not weak"
    );
}

/// The capillary jump `[p] = −f̄·n/S` of each skin row, and 0 (never NaN) where a row cannot
/// carry one: a fixed row, a film row, an area of 0, a non-finite force, no normal.
#[test]
fn capillary_jumps_are_zero_where_a_row_cannot_carry_one() {
    use codim::forces::area::Areas;
    let mut sys = SurfaceSystem::empty();
    let n = 6;
    sys.rows = (0..n).collect();
    sys.mass = vec![1.0; n];
    sys.fixed = vec![false, true, false, false, false, false];
    let area = |s: f64| Areas {
        surface: s,
        rim: 0.0,
        length: 0.0,
    };
    sys.areas = vec![
        area(2e-6),
        area(2e-6),
        area(2e-6),
        area(0.0),
        area(2e-6),
        area(2e-6),
    ];
    let f = Vector3::new(0.0, 0.0, -3e-6);
    sys.fbar = vec![f, f, f, f, Vector3::new(f64::NAN, 0.0, 0.0), f];
    let normals = vec![
        Vector3::z(),
        Vector3::z(),
        Vector3::z(),
        Vector3::z(),
        Vector3::z(),
        Vector3::zeros(),
    ];
    let skin = [true, true, false, true, true, true];
    let j = codim::coupling::capillary_jumps(&sys, &normals, &skin);
    // Row 0: −(−3e-6)/2e-6 = 1.5 Pa (a convex surface pushes inward).
    assert!((j[0] - 1.5).abs() < 1e-12, "{}", j[0]);
    assert_eq!(
        &j[1..],
        &[0.0; 5],
        "fixed, film, no area, NaN force, no normal"
    );
}
