//! Surface tension, rim/bud tension and the monolithic coupling (paper §6–7): against analytic
//! answers (semi-implicit collapse of a spherical film, Young–Laplace, rim and bud force
//! magnitudes), conservation (momentum through the coupling) and the dumped system.

use codim::coupling::{monolithic::solve_on_grid, CouplingInput};
use codim::forces::{self as surface_tension, SurfaceParams};
use codim::grid::projection::Domain;
use codim::grid::MacGrid;
use codim::mls::BasisKind;
use codim::particles::{Codim, ParticleInit, Particles};
use codim::scene::SceneError;
use codim::scene::{self, Transfer};
use codim::sim::{RunError, Simulation};
use codim::solver::{Bicgstab, LinearSolver, Params, PreconditionerKind, WithFallback};
use codim::validate::droplet::{self, DropletParams};
use nalgebra::Vector3;

/// The coupled systems' default solver: BiCGSTAB-ILU(0) at `tol`, the direct LU behind it.
fn coupled_solver(tol: f64) -> WithFallback {
    WithFallback::new(Box::new(Bicgstab::new(
        Params {
            tol,
            ..Params::default()
        },
        PreconditionerKind::Ilu0,
    )) as Box<dyn LinearSolver>)
}

/// The coupled solve's input for a droplet at rest density 1000 kg/m³.
fn input<'a>(
    sys: &'a surface_tension::SurfaceSystem,
    xs: &'a [Vector3<f64>],
    us: &'a mut [Vector3<f64>],
    dt: f64,
) -> CouplingInput<'a> {
    CouplingInput {
        surface: sys,
        x: xs,
        u: us,
        skin_normals: None,
        ghost_fluid: false,
        volume_skin: None,
        density: 1000.0,
        dt,
        volume_particles: 0,
        keep_system: false,
    }
}

/// Surface-tension options with the quadratic basis and no rim or bud tension.
fn params(sigma: f64, h: f64, dt: f64) -> SurfaceParams {
    SurfaceParams {
        sigma,
        h,
        dt,
        basis: BasisKind::Quadratic,
        rim_tension: false,
        rim_modulation: None,
        tension_modulation: None,
        bud_tension: false,
        skin_edge_tension: false,
    }
}

fn film_scene(radius: f64, sigma: f64, thickness: f64, dt: f64) -> String {
    let l = 2.0 * radius;
    format!(
        r#"name = "film"
effects = ["surface-tension"]
[domain]
min = [{m}, {m}, {m}]
max = [{l}, {l}, {l}]
cell_size = 0.002
[time]
dt = {dt}
duration = {dt}
[fluid]
surface_tension = {sigma}
[numerics]
sampling = 3
# The semi-implicit step is measured at Δt itself (no film substeps).
max_film_courant = inf
[[emitter]]
kind = "sphere-membrane"
center = [0.0, 0.0, 0.0]
radius = {radius}
thickness = {thickness}
"#,
        m = -l
    )
}

/// A closed spherical film at rest collapses under its two-sided tension. With exact
/// curvature `−2/R n` and exact areas the semi-implicit step (eq. 17) gives every particle the
/// radial velocity `u_r = −2σSΔt/R / (m + 2σΔt²S/R²)`, `S = 2 s_p` (doubled), `m = ρτ s_p`,
/// i.e. `u_r = −4σΔt / (R (ρτ + 4σΔt²/R²))` independent of the particle's area.
#[test]
fn spherical_film_collapses_at_the_semi_implicit_rate() {
    let (r, sigma, tau) = (0.02, 0.01, 1e-4);
    for dt in [0.002, 0.02] {
        let sc = scene::parse(&film_scene(r, sigma, tau, dt), "film").expect("scene");
        let mut sim = Simulation::new(sc).expect("runnable");
        let x0 = sim.state.particles.x.clone();
        sim.step().expect("step");
        let p = &sim.state.particles;
        let ur: Vec<f64> =
            p.u.iter()
                .zip(&x0)
                .map(|(u, x)| u.dot(&x.normalize()))
                .collect();
        let mean = ur.iter().sum::<f64>() / ur.len() as f64;
        let exact = -4.0 * sigma * dt / (r * (1000.0 * tau + 4.0 * sigma * dt * dt / (r * r)));
        let tangential =
            p.u.iter()
                .zip(&x0)
                .map(|(u, x)| (u - x.normalize() * u.dot(&x.normalize())).norm())
                .fold(0.0, f64::max);
        println!(
            "dt {dt}: {} particles, mean u_r {mean:.5e}, exact {exact:.5e}, max tangential {tangential:.2e}",
            ur.len()
        );
        assert!(
            ((mean - exact) / exact).abs() < 0.02,
            "mean radial velocity {mean} vs {exact}"
        );
        let spread = ur.iter().map(|v| (v - mean).abs()).fold(0.0, f64::max);
        assert!(
            spread < 0.1 * exact.abs(),
            "radial velocities spread {spread}"
        );
        assert!(tangential < 0.05 * exact.abs(), "tangential {tangential}");
    }
}

/// A straight filament along x, `n` particles spaced `s`, radius `r`.
fn filament(n: usize, s: f64, r: f64) -> Particles {
    let mut p = Particles::new();
    for i in 0..n {
        p.push(ParticleInit {
            x: Vector3::new(i as f64 * s, 0.0, 0.0),
            u: Vector3::zeros(),
            m: 1e-6,
            r,
            codim: Codim::Filament,
        });
    }
    p
}

/// Bud tension pulls each end of a straight filament inwards with `σ S_b / r = σ π r` (N);
/// the straight interior feels no curvature force.
#[test]
fn bud_tension_pulls_filament_ends_inwards() {
    let (s, r, sigma) = (1e-3, 2e-4, 0.05);
    let p = filament(20, s, r);
    let params = SurfaceParams {
        sigma,
        h: 3.0 * s,
        dt: 1e-3,
        basis: BasisKind::Quadratic,
        rim_tension: false,
        rim_modulation: None,
        tension_modulation: None,
        bud_tension: true,
        skin_edge_tension: false,
    };
    let sys = surface_tension::build(&p, &params).expect("build");
    let f = &sys.fbar;
    let bud = sigma * std::f64::consts::PI * r;
    assert!((f[0].x - bud).abs() < 1e-9 * bud, "first end {:?}", f[0]);
    assert!((f[19].x + bud).abs() < 1e-9 * bud, "last end {:?}", f[19]);
    for fi in &f[3..17] {
        assert!(fi.norm() < 1e-6 * bud, "interior force {fi:?}");
    }
    let off = SurfaceParams {
        bud_tension: false,
        skin_edge_tension: false,
        ..params
    };
    let sys = surface_tension::build(&p, &off).expect("build");
    assert!(
        sys.fbar[0].norm() < 1e-3 * bud,
        "without bud tension: {:?}",
        sys.fbar[0]
    );
}

/// Rim tension on a flat sheet's straight edge: each rim particle is pulled into the sheet
/// (−y here) with `σ S_r / r = 2σ l_p` (N), `l_p` its tube length (= the spacing).
#[test]
fn rim_tension_pulls_the_edge_into_the_sheet() {
    let (s, r, sigma) = (1e-3, 2e-4, 0.05);
    let mut p = Particles::new();
    // Sheet in the plane z = 0 for y < 0, rim along y = 0.
    for i in 0..30 {
        for j in 1..8 {
            p.push(ParticleInit {
                x: Vector3::new(i as f64 * s, -(j as f64) * s, 0.0),
                u: Vector3::zeros(),
                m: 1e-7,
                r,
                codim: Codim::Sheet,
            });
        }
        p.push(ParticleInit {
            x: Vector3::new(i as f64 * s, 0.0, 0.0),
            u: Vector3::zeros(),
            m: 1e-7,
            r,
            codim: Codim::Filament,
        });
    }
    let params = SurfaceParams {
        sigma,
        h: 2.5 * s,
        dt: 1e-3,
        basis: BasisKind::Quadratic,
        rim_tension: true,
        rim_modulation: None,
        tension_modulation: None,
        bud_tension: false,
        skin_edge_tension: false,
    };
    let sys = surface_tension::build(&p, &params).expect("build");
    let expect = 2.0 * sigma * s;
    let mut checked = 0;
    for (k, &i) in sys.rows.iter().enumerate() {
        let x = p.x[i].x;
        if p.codim[i] == Codim::Filament && x > 3.0 * s && x < 26.0 * s {
            let f = sys.fbar[k];
            assert!(
                (f.y + expect).abs() < 0.02 * expect && f.x.abs() < 0.02 * expect,
                "rim force {f:?}, expected −{expect} along y"
            );
            checked += 1;
        }
    }
    assert!(checked > 15);
}

/// A volume skin's contact line is pulled back into the skin with σ per unit length (the
/// boundary term of `σ ∫ ∇²x dA` a one-sided MLS fit misses): on a flat square lattice
/// (spacing `s`, `h = 2.5 s`) lying `s` above a wall the edge tension adds `σ s` along the
/// inward conormal to every particle of the two long edges, within 2%, and nothing to any
/// particle off the boundary; without a solid nothing is added (a gap in a volume's skin away
/// from walls is not an end of the surface); and a closed droplet skin has no edge at all,
/// even with every particle counted as next to a solid.
#[test]
fn a_skins_contact_line_is_pulled_back_with_sigma_per_unit_length() {
    let (s, sigma) = (1e-3, 0.05);
    let mut p = Particles::new();
    let (nx, ny) = (30, 12);
    for i in 0..nx {
        for j in 0..ny {
            p.push(ParticleInit {
                x: Vector3::new(i as f64 * s, j as f64 * s, 0.0),
                u: Vector3::zeros(),
                m: 1e-7,
                r: 2e-4,
                codim: Codim::Sheet,
            });
        }
    }
    let off = params(sigma, 2.5 * s, 1e-3);
    let on = SurfaceParams {
        skin_edge_tension: true,
        ..off.clone()
    };
    let wall = |x: &Vector3<f64>| x.z + s;
    let (a, b) = (
        surface_tension::build_with_solid(&p, &off, Some(&wall)).expect("build"),
        surface_tension::build_with_solid(&p, &on, Some(&wall)).expect("build"),
    );
    assert_eq!(a.count(codim::forces::ContactLine::NAME), 0);
    let no_solid = surface_tension::build(&p, &on).expect("build");
    assert_eq!(no_solid.count(codim::forces::ContactLine::NAME), 0);
    assert_eq!(no_solid.fbar, a.fbar);
    let expect = sigma * s;
    let mut long_edges = 0;
    for (k, &i) in b.rows.iter().enumerate() {
        let d = b.fbar[k] - a.fbar[k];
        let (ix, iy) = (
            (p.x[i].x / s).round() as usize,
            (p.x[i].y / s).round() as usize,
        );
        let boundary = ix == 0 || iy == 0 || ix == nx - 1 || iy == ny - 1;
        if !boundary {
            assert!(d.norm() == 0.0, "inner particle ({ix}, {iy}) got {d:?}");
        } else if (2..nx - 2).contains(&ix) {
            let inward = if iy == 0 { 1.0 } else { -1.0 };
            assert!(
                (d.y - inward * expect).abs() < 0.02 * expect
                    && d.x.abs() < 0.02 * expect
                    && d.z.abs() < 0.02 * expect,
                "edge particle ({ix}, {iy}): {d:?}, expected {} along y",
                inward * expect
            );
            long_edges += 1;
        }
    }
    assert_eq!(long_edges, 2 * (nx - 4));
    assert!(
        b.count(codim::forces::ContactLine::NAME) >= 2 * (nx + ny) - 4,
        "{} edges",
        b.count(codim::forces::ContactLine::NAME)
    );

    let d = DropletParams {
        resolution: 24,
        epsilon: 0.0,
        ..DropletParams::default()
    };
    let sim = d.simulation().expect("sim");
    let sp = SurfaceParams {
        skin_edge_tension: true,
        ..params(d.sigma, sim.lattice().dx, d.dt)
    };
    let everywhere = |_: &Vector3<f64>| 0.0;
    let sys = surface_tension::build_with_solid(&sim.state.particles, &sp, Some(&everywhere))
        .expect("build");
    assert_eq!(
        sys.count(codim::forces::ContactLine::NAME),
        0,
        "a closed skin has no open edge"
    );
}

/// The coupled solve is equal and opposite: the grid's momentum change plus the particles'
/// equals the applied impulse `Δt Σ f̄ + Σ L̄ u` (pressure forces telescope to zero around a
/// droplet that touches no wall), to the solver's tolerance.
#[test]
fn coupled_solve_conserves_momentum() {
    let p = DropletParams {
        resolution: 16,
        epsilon: 0.0,
        duration: 0.003,
        ..DropletParams::default()
    };
    let sc = p.scene().expect("scene");
    let sim = Simulation::new(sc).expect("sim");
    let parts = &sim.state.particles;
    let sp = params(0.03, sim.lattice().dx, p.dt);
    let sys = surface_tension::build(parts, &sp).expect("build");
    let vol: Vec<Vector3<f64>> = (0..parts.len())
        .filter(|&i| parts.codim[i] == Codim::Volume)
        .map(|i| parts.x[i])
        .collect();
    let xs: Vec<Vector3<f64>> = sys.rows.iter().map(|&i| parts.x[i]).collect();
    // A non-trivial u** and v**: a swirl, so every block of the system is exercised.
    let swirl =
        |x: &Vector3<f64>| Vector3::new(-(x.y - 0.0256), x.x - 0.0256, 0.3 * (x.x - 0.0256));
    let mut us: Vec<Vector3<f64>> = xs.iter().map(swirl).collect();
    let u0 = us.clone();
    let mut grid = {
        let l = sim.lattice();
        MacGrid::new(l.n, l.dx, l.origin)
    };
    let dom = Domain::new(&grid, &vol, None);
    for a in 0..3 {
        let d = grid.face_dims(a);
        for k in 0..d[2] {
            for j in 0..d[1] {
                for i in 0..d[0] {
                    let f = grid.face_index(a, i, j, k);
                    grid.u[a][f] = swirl(&grid.face_position(a, i, j, k))[a];
                }
            }
        }
    }
    let v0 = grid.u.clone();
    let report = solve_on_grid(
        &mut grid,
        &dom,
        None,
        input(&sys, &xs, &mut us, p.dt),
        &mut coupled_solver(1e-12),
    )
    .expect("solve");
    assert!(report.constraint_faces > 100);
    let mf = 1000.0 * grid.dx.powi(3);
    let mut dp = Vector3::zeros();
    for a in 0..3 {
        for (v, w) in grid.u[a].iter().zip(&v0[a]) {
            dp[a] += mf * (v - w);
        }
    }
    let mut lu = Vector3::zeros();
    for k in 0..sys.rows.len() {
        let (cols, vals) = sys.lbar.row(k);
        for (&q, &w) in cols.iter().zip(vals) {
            lu += w * us[q as usize];
        }
    }
    let mut ext = lu;
    for k in 0..sys.rows.len() {
        dp += sys.mass[k] * (us[k] - u0[k]);
        ext += p.dt * sys.fbar[k];
    }
    let scale: f64 = sys.fbar.iter().map(|f| f.norm()).sum::<f64>() * p.dt;
    println!("Δmomentum {dp:?}, impulse {ext:?}, scale {scale:.3e}");
    assert!((dp - ext).norm() < 1e-6 * scale, "{dp:?} vs {ext:?}");
}

/// Young–Laplace: a resting droplet's interior pressure is 2σ/R within 6% at R = 4 cells
/// (measured +4.15% over 0.15 s; `codim validate young-laplace` checks 3% at 8 cells, measured
/// +0.65%), free surface at the skin, and the spurious currents at the end stay below half
/// the capillary velocity scale √(σ/(ρR)) ≈ 0.048 m/s (measured 8.8e-3 m/s).
#[test]
fn young_laplace_pressure_within_6_percent_at_four_cells_per_radius() {
    let p = DropletParams {
        resolution: 16,
        duration: 0.15,
        epsilon: 0.0,
        ..DropletParams::default()
    };
    let r = droplet::young_laplace(&p).expect("run");
    println!(
        "pressure {:.4} Pa vs {:.4} Pa ({:+.2}%), spurious speed max {:.3e}, final {:.3e} m/s",
        r.measured_pa,
        r.expected_pa,
        100.0 * r.relative_error,
        r.max_spurious_speed,
        r.final_max_speed
    );
    assert!(r.relative_error.abs() < 0.06, "{r:?}");
    assert!(r.final_max_speed < 0.5 * (0.03f64 / (1000.0 * 0.0128)).sqrt());
}

/// Rayleigh oscillation at R = 3 cells, the smallest drop that still oscillates: the period,
/// fitted over 1.5 exact periods (0.9 s), is within 8% of 2π/√(8σ/(ρR³)) with the free surface
/// at the skin (measured +5.49%; a skin with a hundredth of its mass in the coupled rows gave
/// +25%, see docs/accuracy/surface-tension.md), the volume within 8% (measured −5.8%: the
/// half-full estimate moves by whole cells at this size), and the energy rises at most 0.5%
/// above its start (measured +0.16%, 8.7e-8 J: more than the mode holds, so the drop is not
/// yet energy-stable; docs/accuracy/surface-tension.md). `codim validate
/// rayleigh-oscillation --resolution 24` checks 3% at 6 cells per radius over three periods
/// (measured +0.33%).
#[test]
fn rayleigh_period_within_8_percent_at_three_cells_per_radius() {
    let p = DropletParams {
        resolution: 12,
        duration: 0.9,
        ..DropletParams::default()
    };
    let r = droplet::rayleigh(&p).expect("run");
    let err = r.relative_error.expect("a period");
    println!(
        "ghost fluid: period {:.4} s vs {:.4} s ({:+.2}%), loss {:?}, volume {:+.2}%",
        r.measured_period.unwrap_or(0.0),
        r.expected_period,
        100.0 * err,
        r.amplitude_loss_per_period,
        100.0 * r.volume_drift
    );
    assert!(err.abs() < 0.08, "period error {err}");
    assert!(
        r.volume_drift.abs() < 0.08,
        "volume drift {}",
        r.volume_drift
    );
    let e0 = r.energy[0].total;
    let top = r.energy.iter().map(|e| e.total).fold(0.0, f64::max);
    assert!(
        top <= e0 * (1.0 + 5e-3),
        "energy rose from {e0:e} to {top:e} J"
    );
}

/// On a droplet's skin (concentric-shell sampling) the surface-tension force per unit area is
/// the Young–Laplace traction `−2σ/R n` everywhere, poles included: normal part within 5% in
/// every band of polar angle, tangential part below 5% of it.
#[test]
fn skin_traction_is_uniform_over_the_sphere() {
    let p = DropletParams {
        resolution: 24,
        epsilon: 0.0,
        ..DropletParams::default()
    };
    let sim = p.simulation().expect("sim");
    let parts = &sim.state.particles;
    let sp = params(p.sigma, sim.lattice().dx, p.dt);
    let sys = surface_tension::build(parts, &sp).expect("build");
    let c = Vector3::repeat(2.0 * p.radius);
    let mut bands = [(0.0, 0.0, 0.0, 0usize); 6];
    for k in 0..sys.rows.len() {
        let d = parts.x[sys.rows[k]] - c;
        let n = d.normalize();
        let expect = 2.0 * p.sigma / d.norm();
        let t = sys.fbar[k] / sys.areas[k].surface;
        let b = ((n.z.acos() / std::f64::consts::PI) * 6.0).min(5.0) as usize;
        bands[b].0 += -t.dot(&n) / expect;
        bands[b].1 += (t - n * t.dot(&n)).norm() / expect;
        bands[b].2 += sys.areas[k].surface;
        bands[b].3 += 1;
    }
    for (b, (nrm, tan, area, count)) in bands.iter().enumerate() {
        let (nrm, tan) = (nrm / *count as f64, tan / *count as f64);
        println!("band {b}: {count} particles, normal traction / (2σ/R) {nrm:.4}, tangential {tan:.4}, area {area:.4e}");
        assert!(
            (nrm - 1.0).abs() < 0.05 && tan < 0.05,
            "band {b}: {nrm} {tan}"
        );
    }
}

/// The period estimator recovers a known damped oscillation over a drift.
#[test]
fn period_fit_recovers_a_damped_drifting_oscillation() {
    let (t0, gamma) = (0.587, 0.8);
    let w = std::f64::consts::TAU / t0;
    let signal: Vec<(f64, f64)> = (0..=300)
        .map(|i| {
            let t = i as f64 * 0.003;
            (
                t,
                5e-6 * (-gamma * t).exp() * (w * t + 0.3).cos() - 2e-6 * t + 1e-7,
            )
        })
        .collect();
    let (period, loss) = droplet::analyse(&signal);
    let period = period.expect("period");
    let loss = loss.expect("loss");
    let exact_loss = 1.0 - (-gamma * t0).exp();
    assert!((period - t0).abs() < 1e-4 * t0, "period {period}");
    assert!(
        (loss - exact_loss).abs() < 1e-3,
        "loss {loss} vs {exact_loss}"
    );
}

fn finite(sim: &Simulation) -> bool {
    let p = &sim.state.particles;
    p.x.iter()
        .chain(&p.u)
        .all(|v| v.iter().all(|c| c.is_finite()))
}

/// Run a droplet validation for its duration; return (final pressure error, final max speed).
fn hard_droplet(p: &DropletParams) -> (f64, f64) {
    let r = droplet::young_laplace(p).expect("the step is stable, so no error is expected");
    println!(
        "σ {} Δt {} res {}: pressure {:.4} vs {:.4} Pa ({:+.2}%), max speed {:.3e}, final {:.3e}",
        p.sigma,
        p.dt,
        p.resolution,
        r.measured_pa,
        r.expected_pa,
        100.0 * r.relative_error,
        r.max_spurious_speed,
        r.final_max_speed
    );
    assert!(r.measured_pa.is_finite() && r.max_spurious_speed.is_finite());
    (r.relative_error, r.final_max_speed)
}

/// σ × 100 (3 N/m) at the paper's Δt: the capillary step limit √(ρΔx³/(2πσ)) = 3.7e-4 s is
/// exceeded 8×. By default the scene is refused with the limit named; with the check off the
/// semi-implicit step of a drop at rest stays bounded for 30 steps: pressure within 5% of 2σ/R
/// and the largest speed below the capillary scale √(σ/(ρR)) = 0.48 m/s.
#[test]
fn hundredfold_surface_tension_is_refused_or_stays_bounded() {
    let mut p = DropletParams {
        resolution: 16,
        sigma: 3.0,
        duration: 0.09,
        epsilon: 0.0,
        ..DropletParams::default()
    };
    match droplet::young_laplace(&p) {
        Err(RunError::Scene(SceneError::CapillaryStep { limit, largest, .. })) => {
            let dx = 4.0 * 0.0128 / 16.0;
            let exact = (1000.0 * dx * dx * dx / (2.0 * std::f64::consts::PI * 3.0)).sqrt();
            assert!((limit - exact).abs() < 1e-9 * exact, "{limit} vs {exact}");
            assert!(largest < p.dt);
        }
        other => panic!("expected the capillary step refusal, got {:?}", other.err()),
    }
    p.max_capillary_ratio = f64::INFINITY;
    let (err, speed) = hard_droplet(&p);
    assert!(err.abs() < 0.05, "pressure error {err}");
    assert!(speed < (3.0f64 / (1000.0 * 0.0128)).sqrt(), "speed {speed}");
}

/// Every transfer at the largest step the capillary check admits: a resting drop at 10 cells
/// across with Δt = 0.99 × `max_capillary_ratio` × √(ρΔx³/(2πσ)) for 12 steps keeps its total
/// energy (kinetic + σ × skin area) within 0.5% of its start, its skin count within 2%, and
/// every value finite; 1.05 × the same ratio is refused before the first step, and at 2× the
/// limit (the paper's droplets) `capillary_step = "substep"` runs it in two steps each, within
/// the same bounds.
#[test]
fn every_transfer_is_stable_up_to_the_capillary_check_and_refused_beyond() {
    for transfer in [Transfer::Pic, Transfer::Flip, Transfer::Apic] {
        let mut p = DropletParams {
            resolution: 10,
            epsilon: 0.0,
            transfer,
            ..DropletParams::default()
        };
        let sc = p.scene().expect("scene");
        let limit = scene::capillary_limit(&sc).expect("a volume with tension");
        let ratio = sc.numerics.max_capillary_ratio;
        p.dt = 1.05 * ratio * limit;
        p.duration = 20.0 * p.dt;
        assert!(
            matches!(
                droplet::rayleigh(&p),
                Err(RunError::Scene(SceneError::CapillaryStep { .. }))
            ),
            "{transfer:?} at 1.05× the admitted step"
        );
        p.dt = 0.99 * ratio * limit;
        p.duration = 12.0 * p.dt;
        let r = droplet::rayleigh(&p).expect("admitted step runs");
        let e0 = r.energy[0].total;
        let top = r.energy.iter().map(|e| e.total).fold(0.0, f64::max);
        let low = r
            .energy
            .iter()
            .map(|e| e.total)
            .fold(f64::INFINITY, f64::min);
        let [s0, s1] = r.skin_particles;
        println!(
            "{transfer:?} Δt = {:.4} s: total energy {e0:.4e} J, max {:+.3}%, min {:+.3}%, skin {s0} → {s1}",
            p.dt,
            100.0 * (top / e0 - 1.0),
            100.0 * (low / e0 - 1.0)
        );
        assert!(
            top.is_finite() && top <= e0 * 1.005,
            "{transfer:?}: {e0:e} → {top:e} J"
        );
        assert!(
            (s1 as f64 / s0 as f64 - 1.0).abs() <= 0.02,
            "{transfer:?}: skin {s0} → {s1}"
        );
        // At the paper's 2× with `capillary_step = "substep"`: 6 steps of the file taken
        // as 12, with the same bounds.
        p.capillary_step = codim::scene::CapillaryStep::Substep;
        p.dt = 2.0 * limit;
        p.duration = 6.0 * p.dt;
        let r = droplet::rayleigh(&p).expect("substepped step runs");
        assert_eq!(r.energy.len(), 12, "{transfer:?}: two substeps per step");
        let e0 = r.energy[0].total;
        let top = r.energy.iter().map(|e| e.total).fold(0.0, f64::max);
        let [s0, s1] = r.skin_particles;
        println!(
            "{transfer:?} Δt = {:.4} s in 2 substeps: max {:+.3}%, skin {s0} → {s1}",
            p.dt,
            100.0 * (top / e0 - 1.0)
        );
        assert!(
            top.is_finite() && top <= e0 * 1.005,
            "{transfer:?} substepped: {e0:e} → {top:e} J"
        );
        assert!(
            (s1 as f64 / s0 as f64 - 1.0).abs() <= 0.02,
            "{transfer:?} substepped: skin {s0} → {s1}"
        );
    }
}

/// Δt × 4 (0.012 s) for 20 steps: bounded (end speed below half the capillary scale,
/// measured 0.012 m/s), pressure within 5%.
#[test]
fn fourfold_time_step_stays_bounded() {
    let p = DropletParams {
        resolution: 16,
        dt: 0.012,
        duration: 0.24,
        epsilon: 0.0,
        ..DropletParams::default()
    };
    let (err, speed) = hard_droplet(&p);
    assert!(err.abs() < 0.05, "pressure error {err}");
    assert!(
        speed < 0.5 * (0.03f64 / (1000.0 * 0.0128)).sqrt(),
        "speed {speed}"
    );
}

/// A droplet only two cells across (R = Δx): few constraint faces, a coarse skin. It must
/// stay finite; its volume is not asked to be right.
#[test]
fn droplet_two_cells_across_stays_finite() {
    let p = DropletParams {
        resolution: 4,
        duration: 0.09,
        epsilon: 0.0,
        ..DropletParams::default()
    };
    let mut sim = p.simulation().expect("sim");
    for _ in 0..30 {
        match sim.step() {
            Ok(st) => assert!(st.kinetic_energy.is_finite()),
            Err(e) => panic!("a typed error is allowed only with a reason: {e}"),
        }
        assert!(finite(&sim));
    }
    let vmax = sim
        .state
        .particles
        .u
        .iter()
        .map(|u| u.norm())
        .fold(0.0, f64::max);
    println!("two-cell droplet: max speed after 30 steps {vmax:.3e} m/s");
    // Measured 7e-5 m/s; the capillary speed scale √(σ/(ρR)) is 0.048 m/s.
    assert!(vmax < 1e-3, "speed {vmax}");
}

/// Coincident skin particles (every tenth one duplicated at the same place): areas, curvature
/// and the coupled step stay finite.
#[test]
fn coincident_skin_particles_stay_finite() {
    let p = DropletParams {
        resolution: 16,
        duration: 0.015,
        epsilon: 0.0,
        ..DropletParams::default()
    };
    let mut sim = p.simulation().expect("sim");
    let parts = &mut sim.state.particles;
    let skin: Vec<usize> = (0..parts.len())
        .filter(|&i| parts.codim[i] == Codim::Sheet)
        .step_by(10)
        .collect();
    for &i in &skin {
        parts.push(ParticleInit {
            x: parts.x[i],
            u: parts.u[i],
            m: parts.m[i],
            r: parts.r[i],
            codim: Codim::Sheet,
        });
    }
    let sp = params(p.sigma, sim.lattice().dx, p.dt);
    let sys = surface_tension::build(&sim.state.particles, &sp).expect("build");
    assert!(sys.fbar.iter().all(|f| f.iter().all(|c| c.is_finite())));
    assert!(sys
        .areas
        .iter()
        .all(|a| a.surface.is_finite() && a.surface >= 0.0));
    for _ in 0..5 {
        sim.step().expect("step");
        assert!(finite(&sim));
    }
}

/// `codim run --dump-system STEP` writes the coupled system of that step; read back, the
/// solution solves it (relative residual at the solver's tolerance) and the blocks add up.
#[test]
fn dump_system_writes_a_solvable_matrix_market_system() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = DropletParams {
        resolution: 12,
        duration: 0.009,
        epsilon: 0.0,
        ..DropletParams::default()
    };
    let sc = p.scene().expect("scene");
    let file = dir.path().join("drop.toml");
    std::fs::write(&file, toml::to_string(&sc).expect("serialise")).expect("write");
    let out = dir.path().join("out");
    let st = std::process::Command::new(env!("CARGO_BIN_EXE_codim"))
        .args(["run", file.to_str().unwrap_or_default(), "--out"])
        .arg(&out)
        .args(["--dump-system", "2"])
        .output()
        .expect("run codim");
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let sys = out.join("system-2");
    let a = codim::io::mtx::read_matrix(&sys.join("matrix.mtx")).expect("matrix");
    let b = codim::io::mtx::read_vector(&sys.join("rhs.mtx")).expect("rhs");
    let x = codim::io::mtx::read_vector(&sys.join("solution.mtx")).expect("solution");
    let layout: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(sys.join("layout.json")).expect("layout"))
            .expect("json");
    let blocks = layout["blocks"].as_array().expect("blocks");
    let total: u64 = blocks.iter().map(|b| b["len"].as_u64().unwrap_or(0)).sum();
    assert_eq!(total as usize, a.rows());
    assert_eq!(a.rows(), b.len());
    assert!(blocks.iter().all(|b| b["len"].as_u64().unwrap_or(0) > 0));
    let mut r = b.clone();
    for (&v, (i, j)) in a.iter() {
        r[i] -= v * x[j];
    }
    let rel =
        r.iter().map(|v| v * v).sum::<f64>().sqrt() / b.iter().map(|v| v * v).sum::<f64>().sqrt();
    println!(
        "dumped {} × {} ({} nonzeros), residual {rel:.2e}",
        a.rows(),
        a.cols(),
        a.nnz()
    );
    assert!(rel < 1e-8, "residual {rel}");
    // A scene without surface tension has no coupled system: a clear error, nothing run.
    let st = std::process::Command::new(env!("CARGO_BIN_EXE_codim"))
        .args(["run", "dam-break", "--out"])
        .arg(dir.path().join("none"))
        .args(["--dump-system", "1"])
        .output()
        .expect("run codim");
    assert!(!st.status.success());
    assert!(String::from_utf8_lossy(&st.stderr).contains("surface-tension"));
}

/// On an ellipsoidal droplet skin (semi-axes `R(1 + ε)`, `R(1 − ε/2)`, ε = 0.2) the MLS
/// mean curvature follows the exact one: the slope of a least-squares line of MLS against
/// exact curvature is 1 within 5%, so the restoring force of an `l = 2` mode is not weakened.
#[test]
fn skin_curvature_follows_an_ellipsoid() {
    let eps = 0.2;
    let p = DropletParams {
        resolution: 24,
        epsilon: eps,
        ..DropletParams::default()
    };
    let sim = p.simulation().expect("sim");
    let parts = &sim.state.particles;
    let sp = params(p.sigma, sim.lattice().dx, p.dt);
    let sys = surface_tension::build(parts, &sp).expect("build");
    let c = Vector3::repeat(2.0 * p.radius);
    // The skin shell's radius (outermost shell of the sphere emitter), stretched.
    let r0 = sys
        .rows
        .iter()
        .map(|&i| {
            let d = parts.x[i] - c;
            let q = Vector3::new(
                d.x / (1.0 + eps),
                d.y / (1.0 - 0.5 * eps),
                d.z / (1.0 - 0.5 * eps),
            );
            q.norm()
        })
        .sum::<f64>()
        / sys.rows.len() as f64;
    let ax = Vector3::new(
        r0 * (1.0 + eps),
        r0 * (1.0 - 0.5 * eps),
        r0 * (1.0 - 0.5 * eps),
    );
    let (mut sx, mut sy, mut sxx, mut sxy, mut n) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (k, &i) in sys.rows.iter().enumerate() {
        let d = parts.x[i] - c;
        let g = Vector3::new(
            2.0 * d.x / (ax.x * ax.x),
            2.0 * d.y / (ax.y * ax.y),
            2.0 * d.z / (ax.z * ax.z),
        );
        let hd = Vector3::new(
            2.0 / (ax.x * ax.x),
            2.0 / (ax.y * ax.y),
            2.0 / (ax.z * ax.z),
        );
        let gn = g.norm();
        let exact = (gn * gn * hd.sum() - g.component_mul(&g).dot(&hd)) / gn.powi(3);
        let mls = -sys.curvature[k].dot(&(g / gn));
        sx += exact;
        sy += mls;
        sxx += exact * exact;
        sxy += exact * mls;
        n += 1.0;
    }
    let slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    println!(
        "MLS vs exact mean curvature: slope {slope:.4}, means {:.3} vs {:.3}",
        sy / n,
        sx / n
    );
    assert!((slope - 1.0).abs() < 0.05, "slope {slope}");
}

/// A resting droplet at `resolution` cells across (no deformation): its simulation, its skin's
/// surface system, the volume particles' positions and the skin's, and an empty grid over its
/// domain, for a coupled solve.
fn resting_droplet(
    resolution: usize,
) -> (
    DropletParams,
    surface_tension::SurfaceSystem,
    Vec<Vector3<f64>>,
    Vec<Vector3<f64>>,
    MacGrid,
) {
    let p = DropletParams {
        resolution,
        epsilon: 0.0,
        ..DropletParams::default()
    };
    let sim = p.simulation().expect("sim");
    let parts = &sim.state.particles;
    let sp = params(p.sigma, sim.lattice().dx, p.dt);
    let sys = surface_tension::build(parts, &sp).expect("build");
    let vol: Vec<Vector3<f64>> = (0..parts.len())
        .filter(|&i| parts.codim[i] == Codim::Volume)
        .map(|i| parts.x[i])
        .collect();
    let xs: Vec<Vector3<f64>> = sys.rows.iter().map(|&i| parts.x[i]).collect();
    let l = sim.lattice();
    let grid = MacGrid::new(l.n, l.dx, l.origin);
    (p, sys, vol, xs, grid)
}

/// When BiCGSTAB cannot reach the tolerance (here 1e-17, below round-off) the coupled solve
/// falls back to the direct sparse LU, says so, and its answer solves the system.
#[test]
fn coupled_solve_falls_back_to_direct_lu() {
    let (p, sys, vol, xs, mut grid) = resting_droplet(12);
    let mut us = vec![Vector3::zeros(); xs.len()];
    let dom = Domain::new(&grid, &vol, None);
    let mut inp = input(&sys, &xs, &mut us, p.dt);
    inp.keep_system = true;
    let mut solver = coupled_solver(1e-17);
    let report =
        solve_on_grid(&mut grid, &dom, None, inp, &mut solver).expect("the fallback succeeds");
    let info = &report.solves[0];
    println!("{}: residual {:.2e}", info.solver, info.residual);
    assert!(info.fallback, "{}", info.solver);
    assert_eq!(solver.fallbacks, 1);
    assert!(info.residual < 1e-10);
    let Some(codim::coupling::SystemDump::Coupled(kept)) = report.system else {
        panic!("the coupled system is kept");
    };
    assert!(kept.solution.iter().all(|v| v.is_finite()));
}

/// A particle whose `L̄` row is empty (a non-diffusive stencil, as the 64³ collision has some
/// tens of a step) while its neighbours' rows keep its column: the coupled system's particle
/// block `K` still has a symmetric pattern (an explicit zero at each such entry's transpose,
/// so its ILU(0) sweeps can run level-ordered), and the zeros change nothing: the same system
/// without them, solved the same way from the same guess, gives the same solution bit for bit.
#[test]
fn an_empty_lbar_row_keeps_the_particle_block_symmetric_and_its_zeros_change_nothing() {
    use codim::solver::{CsrMatrix, ReplicatedSystem};
    let (p, mut sys, vol, xs, mut grid) = resting_droplet(12);
    let ns = sys.rows.len();
    let emptied = [0, ns / 3, ns / 2 + 1];
    let mut trip = Vec::new();
    for r in 0..ns {
        let (c, v) = sys.lbar.row(r);
        if !emptied.contains(&r) {
            trip.extend(c.iter().zip(v).map(|(&c, &v)| (r, c as usize, v)));
        }
    }
    sys.lbar = CsrMatrix::from_triplets(ns, ns, &trip).expect("lbar");
    let mut us = vec![Vector3::zeros(); ns];
    let dom = Domain::new(&grid, &vol, None);
    let mut inp = input(&sys, &xs, &mut us, p.dt);
    inp.keep_system = true;
    let mut solver = coupled_solver(1e-10);
    let report = solve_on_grid(&mut grid, &dom, None, inp, &mut solver).expect("solve");
    assert!(!report.solves[0].fallback);
    let Some(codim::coupling::SystemDump::Coupled(kept)) = report.system else {
        panic!("the coupled system is kept");
    };
    let with = ReplicatedSystem::from_csr(&kept.matrix, ns).expect("replicated");
    assert!(with.k().is_structurally_symmetric());
    for &r in &emptied {
        let (c, v) = with.k().row(r);
        let zeros = c.iter().zip(v).filter(|(&c, _)| c as usize != r).count();
        assert!(zeros > 0, "row {r} gets its transposed entries");
        assert!(c.iter().zip(v).all(|(&c, &v)| c as usize == r || v == 0.0));
    }
    // The same matrix without the explicit zeros of its particle block.
    let (n, n3) = (kept.matrix.nrows(), 3 * ns);
    let mut trip = Vec::new();
    for r in 0..n {
        let (c, v) = kept.matrix.row(r);
        for (&c, &v) in c.iter().zip(v) {
            if !(r < n3 && (c as usize) < n3 && v == 0.0) {
                trip.push((r, c as usize, v));
            }
        }
    }
    let bare = CsrMatrix::from_triplets(n, n, &trip).expect("bare");
    let without = ReplicatedSystem::from_csr(&bare, ns).expect("replicated");
    assert!(!without.k().is_structurally_symmetric());
    let mut sol = vec![0.0; n];
    let info = solver
        .solve_replicated(&without, &kept.rhs, &mut sol)
        .expect("a replicated solve")
        .expect("solved");
    assert_eq!(info.iterations, report.solves[0].iterations);
    assert!(sol == kept.solution, "the zeros changed the solution");
}

/// Implicit MLS viscosity on a flat sheet (eq. 13): a shear wave `u_z = sin(kx)` decays in one
/// backward-Euler step to `u / (1 + ν Δt k²)` (the MLS Laplacian of `sin kx` on a plane is
/// `−k² sin kx`), here with `ν Δt k² ≈ 0.2`, checked away from the sheet's edges (measured
/// 0.3%). BiCGSTAB-ILU(0) stagnates on this system and the direct fallback solves it; at
/// `ν Δt k² ≈ 1` (`ν Δt / h² ≈ 4.4`) the answer was off by 113% (docs/validation.md).
#[test]
fn mls_viscosity_damps_a_shear_wave_at_the_backward_euler_rate() {
    let (s, n) = (1e-3, 80);
    let k = std::f64::consts::TAU / (40.0 * s);
    let mut p = Particles::new();
    for j in 0..n {
        for i in 0..n {
            let x = Vector3::new(i as f64 * s, j as f64 * s, 0.0);
            p.push(ParticleInit {
                x,
                u: Vector3::new(0.0, 0.0, (k * x.x).sin()),
                m: 1e-7,
                r: 0.5 * s,
                codim: Codim::Sheet,
            });
        }
    }
    let (mu, rho, dt) = (0.1, 1000.0, 0.08);
    let u0: Vec<f64> = p.u.iter().map(|u| u.z).collect();
    let forces: Vec<Box<dyn surface_tension::Force>> =
        vec![Box::new(surface_tension::MlsViscosity { mu, density: rho })];
    let it = surface_tension::solve_viscous(
        &mut p,
        &forces,
        3.0 * s,
        BasisKind::Quadratic,
        dt,
        None,
        &mut coupled_solver(1e-12),
    )
    .expect("viscosity");
    let factor = 1.0 / (1.0 + mu / rho * dt * k * k);
    let mut worst: f64 = 0.0;
    for j in 30..50 {
        for i in 30..50 {
            let q = j * n + i;
            if u0[q].abs() > 0.5 {
                worst = worst.max((p.u[q].z / u0[q] - factor).abs() / factor);
            }
        }
    }
    println!("factor {factor:.4}, worst relative deviation {worst:.3e}, {it} iterations");
    assert!(worst < 0.02, "{worst}");
    assert!(p.u.iter().all(|u| u.x.abs() < 1e-9 && u.y.abs() < 1e-9));
}

/// With no codim-1/2 particle (all volume) the surface system is empty, not an error, and
/// the film solve does nothing.
#[test]
fn no_surface_particles_give_an_empty_system() {
    let mut p = Particles::new();
    for i in 0..10 {
        p.push(ParticleInit::at(
            Vector3::new(i as f64 * 1e-3, 0.0, 0.0),
            Codim::Volume,
        ));
    }
    let sp = SurfaceParams {
        sigma: 0.03,
        h: 3e-3,
        dt: 1e-3,
        basis: BasisKind::Quadratic,
        rim_tension: true,
        rim_modulation: None,
        tension_modulation: None,
        bud_tension: true,
        skin_edge_tension: false,
    };
    let sys = surface_tension::build(&p, &sp).expect("empty system");
    assert!(sys.rows.is_empty() && sys.fbar.is_empty());
    let mut u: Vec<Vector3<f64>> = Vec::new();
    let infos = sys
        .solve_film(&mut u, 1e-3, &mut coupled_solver(1e-9))
        .expect("no-op");
    assert!(infos.iter().all(|i| i.iterations == 0));
}

/// The droplet-on-plane scene, coarse (32 cells across: R = 2.9 Δx), through its impact
/// (0.15 s): the drop lands at about 0.04 s and spreads into a film a cell or two thick.
/// Before solids counted as filled in the transitions and open skin edges had bounded areas,
/// the impact took hundreds to thousands of iterations per step. Asserted: mass exact, free
/// fall at ½ M (g t)², and by 0.15 s the kinetic energy below a tenth of its peak at impact
/// (the film is not pumped). Coming to rest and the spread (0.3 s and beyond, where a skin
/// moving with its own velocity once regained energy, 1e-6 J → 70 J) are `codim validate
/// droplet-on-plane`'s: at 0.3 s it measured a lamella 1.1 mm high spread to 48.5 mm, kinetic
/// energy at most 6.9e-7 J after 0.25 s.
#[test]
fn a_droplet_falls_freely_lands_and_loses_its_impact_energy() {
    let mut ke: Vec<(f64, f64)> = Vec::new();
    let mut mass = 0.0;
    let r = droplet::on_plane_observed(5e-5, 32, 0.15, &mut |st, _| {
        ke.push((st.time, st.kinetic_energy));
        mass = st.mass;
    })
    .expect("the run completes");
    assert_eq!(r.mass_change, 0.0);
    // Free fall before contact: kinetic energy ½ M (g t)² (energy conservation; FLIP, the
    // projection and the skin's coupling must neither lose nor add it), checked from 0.015 s
    // (before that the resting drop's spurious currents, about 3e-6 J, are a large share) up
    // to 0.8 of the contact time √(2H/g).
    let g = 9.81;
    let t_contact = r.impact_speed / g;
    assert!(
        (0.03..0.06).contains(&t_contact),
        "contact at {t_contact} s"
    );
    for &(t, e) in ke
        .iter()
        .filter(|(t, _)| *t > 0.015 && *t < 0.8 * t_contact)
    {
        let exact = 0.5 * mass * (g * t) * (g * t);
        assert!(
            (e / exact - 1.0).abs() < 0.05,
            "free fall at {t:.3} s: kinetic energy {e:.3e} J, exact {exact:.3e} J"
        );
    }
    let peak = ke
        .iter()
        .filter(|(t, _)| *t < 0.1)
        .map(|e| e.1)
        .fold(0.0, f64::max);
    let late = ke
        .iter()
        .filter(|(t, _)| *t > 0.14)
        .map(|e| e.1)
        .fold(0.0, f64::max);
    println!("kinetic energy: peak {peak:.3e} J before 0.1 s, largest after 0.14 s {late:.3e} J");
    // Measured: peak 9.4e-4 J at impact, at most 6.8e-5 J after 0.14 s (7% of it).
    assert!(
        peak > 0.0 && late < 0.1 * peak,
        "peak {peak:e}, late {late:e}"
    );
    let (first, last) = (r.history[0], r.history[r.history.len() - 1]);
    println!(
        "height {:.4} → {:.4} m, spread {:.4} → {:.4} m",
        first.1, last.1, first.2, last.2
    );
    assert!(last.1 < 0.5 * first.1, "height {first:?} → {last:?}");
    assert!(last.2 > first.2, "spread {first:?} → {last:?}");
}

/// The droplet on the plane with σ × 100 (3 N/m) at 16 cells across, through impact
/// (0.15 s): every position stays finite, no particle is lost, and the kinetic energy never
/// exceeds the energy there is to release, the fall onto the plane `M g (z_c − z_plane)` plus
/// all of the initial surface energy `σ 4πR²` (an upper bound: a blow-up breaks it).
#[test]
fn a_droplet_on_a_plane_at_hundredfold_tension_stays_bounded() {
    let text = include_str!("../../scenes/droplet-on-plane.toml")
        .replace("surface_tension = 0.03", "surface_tension = 3.0")
        .replace("resolution = 64", "resolution = 16")
        .replace("duration = 1.5", "duration = 0.15");
    let sc = scene::parse(&text, "plane-sigma-100").expect("scene");
    let mut sim = Simulation::new(sc).expect("runnable");
    let (n0, m0): (usize, f64) = (
        sim.state.particles.len(),
        sim.state.particles.m.iter().sum(),
    );
    let (r, zc, zp) = (0.0128, 0.0316, 0.01);
    let bound = m0 * 9.81 * (zc - zp) + 3.0 * 4.0 * std::f64::consts::PI * r * r;
    let mut peak: f64 = 0.0;
    for _ in 0..sim.scene.total_steps() {
        let st = sim.step().expect("the step is stable");
        peak = peak.max(st.kinetic_energy);
        assert!(finite(&sim), "non-finite state at t = {}", st.time);
    }
    println!("kinetic energy peak {peak:.3e} J, bound {bound:.3e} J");
    assert!(
        peak > 0.0 && peak < bound,
        "peak {peak:e} J, bound {bound:e} J"
    );
    assert_eq!(sim.state.particles.len(), n0);
    let m1: f64 = sim.state.particles.m.iter().sum();
    assert!((m1 - m0).abs() <= 1e-12 * m0);
}

/// Two skins meeting, as where droplets merge: two square lattices (spacing `s`, `h = 4 s`)
/// a quarter of `h` apart, one jittered. Some MLS Laplacian rows there are no diffusion
/// stencil (centre weight ≥ 0); such a row would make `M − L̄` indefinite (a merge step at 64³
/// stagnated BiCGSTAB and cost a 150 s LU). Asserted: those particles are counted and get an
/// empty `L̄` row and no tension, and every `L̄` row left has a negative diagonal.
#[test]
fn rows_that_are_no_diffusion_stencil_get_no_implicit_tension() {
    let s = 0.0005;
    let h = 4.0 * s;
    let mut p = Particles::new();
    let mut seed = 12345u64;
    let mut jitter = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 33) as f64 / (1u64 << 31) as f64 - 0.5) * 0.6 * s
    };
    for layer in 0..2 {
        for j in 0..24 {
            for i in 0..24 {
                let mut x = Vector3::new(i as f64 * s, j as f64 * s, layer as f64 * 0.25 * h);
                if layer == 1 {
                    x += Vector3::new(jitter(), jitter(), 0.3 * jitter());
                }
                p.push(ParticleInit {
                    m: 1000.0 * s * s * s,
                    r: 0.5 * s,
                    ..ParticleInit::at(x, Codim::Sheet)
                });
            }
        }
    }
    let sys = surface_tension::build(&p, &params(0.03, h, 0.005)).expect("build");
    let diag = sys.lbar.diagonal();
    let empty = (0..sys.rows.len())
        .filter(|&i| sys.lbar.row(i).0.is_empty())
        .count();
    println!(
        "{} of {} rows are no diffusion stencil",
        sys.non_diffusive,
        sys.rows.len()
    );
    assert!(sys.non_diffusive > 0, "the geometry should produce some");
    assert_eq!(empty, sys.non_diffusive);
    for (i, d) in diag.iter().enumerate() {
        if sys.lbar.row(i).0.is_empty() {
            assert_eq!(sys.fbar[i], Vector3::zeros());
        } else {
            assert!(*d < 0.0, "row {i}: diagonal {d}");
        }
    }
}

/// The volume a seeded drop's skin encloses (divergence theorem over its Voronoi areas) is
/// the ball through its skin, `4π r̄³/3` with `r̄` the skin's mean distance from the centre
/// (the skin is the outermost layer of samples, half a spacing inside `R`), at 12 and 24
/// cells across; stretched by ε = 0.05 (radii `(1 + ε)`, `(1 − ε/2)²`) it scales by
/// `(1 + ε)(1 − ε/2)²`; a rigid shift does not change it.
#[test]
fn a_skin_encloses_its_drops_volume() {
    use codim::validate::droplet::enclosed_volume;
    for resolution in [12, 24] {
        let vol = |epsilon: f64| {
            let d = DropletParams {
                resolution,
                epsilon,
                ..DropletParams::default()
            };
            let sim = d.simulation().expect("sim");
            (sim.state.particles.clone(), sim.lattice().dx, d.radius)
        };
        let (mut p, h, r) = vol(0.0);
        let v = enclosed_volume(&p, h);
        let centre = Vector3::repeat(2.0 * r);
        let skin: Vec<f64> = (0..p.len())
            .filter(|&i| p.codim[i] == Codim::Sheet)
            .map(|i| (p.x[i] - centre).norm())
            .collect();
        let rbar = skin.iter().sum::<f64>() / skin.len() as f64;
        let ball = 4.0 / 3.0 * std::f64::consts::PI * rbar.powi(3);
        let err = (v - ball) / ball;
        assert!(
            err.abs() < 0.01,
            "{resolution} cells: {v:.4e} against {ball:.4e} ({:+.3}%)",
            100.0 * err
        );
        for x in &mut p.x {
            *x += Vector3::new(0.3, -0.2, 0.1) * h;
        }
        let shifted = enclosed_volume(&p, h);
        assert!(
            ((shifted - v) / v).abs() < 1e-9,
            "shift moved it: {shifted} against {v}"
        );
        let eps = 0.05;
        let (q, _, _) = vol(eps);
        let ratio = enclosed_volume(&q, h) / v;
        let exact = (1.0 + eps) * (1.0 - 0.5 * eps).powi(2);
        assert!(
            (ratio / exact - 1.0).abs() < 5e-4,
            "{resolution} cells: stretched by {ratio:.5} against {exact:.5}"
        );
    }
}
