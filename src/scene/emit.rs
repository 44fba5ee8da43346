//! Sampling of emitters into particles (paper App. E–F): spacing `s = Δx / sampling` (`sampling` 2,
//! 3 or 4); a volume's outermost layer is codim 1 where it meets air (not on a wall,
//! [`free_surface_only`]; none at all in a scene without a codim-1 stage); spheres are
//! concentric shells sampled along
//! circles of latitude; jets are discs whose outline is codim 1; films are codim 1 with a
//! thickness; rings are fixed codim-2 particles. Also the solids' signed distance.
//!
//! Masses: a volume particle (and its codim-1 skin) carries `ρ s³`; a film particle
//! `ρ τ s²` for thickness `τ`; a ring particle `ρ s³` (it is fixed, its mass only enters
//! output). Every particle's radius is `s/2`; a codim-1 particle's control area `s²`.

use super::format::{Emitter, Solid};
use crate::particles::{Codim, Particles};
use nalgebra::Vector3;

/// One sampled particle before it joins [`Particles`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Position (m).
    pub x: Vector3<f64>,
    /// Codimension.
    pub codim: Codim,
    /// Unit normal (codim 1), tangent (codim 2), or zero.
    pub normal: Vector3<f64>,
}

fn v3(a: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

/// Two unit vectors completing `n` (unit) to an orthonormal frame.
pub fn complete_frame(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let helper = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let t1 = n.cross(&helper).normalize();
    let t2 = n.cross(&t1);
    (t1, t2)
}

/// Axis-aligned bounds `(lo, hi)` of what an emitter places at time 0 (for a jet, its nozzle
/// disc), for the inside-the-domain check.
pub fn bounds(e: &Emitter) -> (Vector3<f64>, Vector3<f64>) {
    let disc = |c: &[f64; 3], n: &[f64; 3], r: f64| {
        let n = v3(n).normalize();
        let ext = Vector3::from_fn(|a, _| r * (1.0 - n[a] * n[a]).max(0.0).sqrt());
        (v3(c) - ext, v3(c) + ext)
    };
    match e {
        Emitter::Box { min, max, .. } => (v3(min), v3(max)),
        Emitter::Sphere { center, radius, .. } | Emitter::SphereMembrane { center, radius, .. } => {
            (
                v3(center) - Vector3::repeat(*radius),
                v3(center) + Vector3::repeat(*radius),
            )
        }
        Emitter::Ellipsoid { center, radii, .. } => {
            (v3(center) - v3(radii), v3(center) + v3(radii))
        }
        Emitter::Jet {
            center,
            direction,
            radius,
            ..
        } => disc(center, direction, *radius),
        Emitter::DiscMembrane {
            center,
            normal,
            radius,
            ..
        }
        | Emitter::Ring {
            center,
            normal,
            radius,
            ..
        } => disc(center, normal, *radius),
        Emitter::Filament {
            center,
            direction,
            length,
            ..
        } => {
            let ext = (0.5 * length * v3(direction).normalize()).abs();
            (v3(center) - ext, v3(center) + ext)
        }
        Emitter::CylinderMembrane {
            center,
            axis,
            radius,
            length,
            ..
        } => {
            let a = v3(axis).normalize();
            let ext = Vector3::from_fn(|i, _| {
                0.5 * length * a[i].abs() + radius * (1.0 - a[i] * a[i]).max(0.0).sqrt()
            });
            (v3(center) - ext, v3(center) + ext)
        }
    }
}

/// Points of the lattice `anchor + (i + ½) s` (the domain's lattice, so every cell holds the
/// same pattern and a full cell is at exactly rest density) that fall inside `[lo, hi]`, with a
/// flag for the outermost layer.
fn box_lattice(
    lo: Vector3<f64>,
    hi: Vector3<f64>,
    s: f64,
    anchor: Vector3<f64>,
) -> Vec<(Vector3<f64>, bool)> {
    let first = Vector3::from_fn(|a, _| ((lo[a] - anchor[a]) / s - 0.5 - 1e-9).ceil() as i64);
    let last = Vector3::from_fn(|a, _| ((hi[a] - anchor[a]) / s - 0.5 + 1e-9).floor() as i64);
    if (0..3).any(|a| last[a] < first[a]) {
        return Vec::new();
    }
    let mut out = Vec::new();
    for k in first[2]..=last[2] {
        for j in first[1]..=last[1] {
            for i in first[0]..=last[0] {
                let idx = [i, j, k];
                let outer = (0..3).any(|a| idx[a] == first[a] || idx[a] == last[a]);
                let p = anchor + Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * s;
                out.push((p, outer));
            }
        }
    }
    out
}

/// `count` points on a circle of radius `r` about `c` in the plane spanned by `t1, t2`,
/// starting at angle `phase`.
fn circle(
    c: Vector3<f64>,
    t1: Vector3<f64>,
    t2: Vector3<f64>,
    r: f64,
    count: usize,
    phase: f64,
) -> impl Iterator<Item = Vector3<f64>> {
    (0..count).map(move |i| {
        let a = phase + std::f64::consts::TAU * i as f64 / count as f64;
        c + r * (a.cos() * t1 + a.sin() * t2)
    })
}

/// A filled disc of radius `r` about `c` with normal `n`: concentric rings at radii
/// `r − (k + ½) s` (and a centre point when the innermost ring would fall inside `s/2`); the
/// outermost ring is flagged.
fn disc_points(c: Vector3<f64>, n: Vector3<f64>, r: f64, s: f64) -> Vec<(Vector3<f64>, bool)> {
    let (t1, t2) = complete_frame(&n);
    let mut out = Vec::new();
    let rings = ((r / s).round() as usize).max(1);
    for k in 0..rings {
        let rk = r - (k as f64 + 0.5) * s;
        if rk < 0.25 * s {
            out.push((c, k == 0));
            break;
        }
        let count = ((std::f64::consts::TAU * rk / s).round() as usize).max(3);
        out.extend(circle(c, t1, t2, rk, count, 0.5 * k as f64).map(|p| (p, k == 0)));
    }
    out
}

/// Sample the particles an emitter places at time 0 (a jet places none at time 0; see
/// [`jet_layer`]). `s` is the spacing (m); box and ellipsoid lattices are anchored at
/// `anchor` (the domain's lower corner).
pub fn sample(e: &Emitter, s: f64, anchor: Vector3<f64>) -> Vec<Sample> {
    match e {
        Emitter::Box { min, max, .. } => {
            let (lo, hi) = (v3(min), v3(max));
            box_lattice(lo, hi, s, anchor)
                .into_iter()
                .map(|(x, o)| {
                    let mut smp = volume_sample(x, o);
                    if o {
                        smp.normal = box_normal(&x, &lo, &hi, s);
                    }
                    smp
                })
                .collect()
        }
        Emitter::Ellipsoid { center, radii, .. } => ellipsoid(v3(center), v3(radii), s, anchor),
        Emitter::Sphere { center, radius, .. } => sphere(v3(center), *radius, s),
        Emitter::Jet { .. } => Vec::new(),
        Emitter::DiscMembrane {
            center,
            normal,
            radius,
            ..
        } => disc_membrane(v3(center), v3(normal).normalize(), *radius, s),
        Emitter::SphereMembrane {
            center,
            radius,
            hole_radius,
            ..
        } => sphere_membrane(v3(center), *radius, *hole_radius, s),
        Emitter::CylinderMembrane {
            center,
            axis,
            radius,
            length,
            ..
        } => cylinder_membrane(v3(center), v3(axis).normalize(), *radius, *length, s),
        Emitter::Ring {
            center,
            normal,
            radius,
            ..
        } => ring(v3(center), v3(normal).normalize(), *radius, s),
        Emitter::Filament {
            center,
            direction,
            length,
            ..
        } => filament(v3(center), v3(direction).normalize(), *length, s),
    }
}

/// A straight filament's particles, `s` apart and centred on `c`, tangent `t`.
fn filament(c: Vector3<f64>, t: Vector3<f64>, length: f64, s: f64) -> Vec<Sample> {
    let count = ((length / s).round() as usize).max(1);
    (0..count)
        .map(|k| Sample {
            x: c + t * ((k as f64 + 0.5) * s - 0.5 * count as f64 * s),
            codim: Codim::Filament,
            normal: t,
        })
        .collect()
}

/// Mass (kg) and radius (m) of a filament emitter's particle at `x`, spacing `s` (m), density
/// `ρ` (kg/m³): the tube `ρ π r(z)² s` of the emitter's (perturbed) radius `r(z)`.
pub fn filament_particle(e: &Emitter, x: &Vector3<f64>, s: f64, rho: f64) -> Option<(f64, f64)> {
    let Emitter::Filament {
        center,
        direction,
        radius,
        amplitude,
        wavelength,
        ..
    } = e
    else {
        return None;
    };
    let z = (x - v3(center)).dot(&v3(direction).normalize());
    let r = if *amplitude > 0.0 && *wavelength > 0.0 {
        radius * (1.0 + amplitude * (std::f64::consts::TAU * z / wavelength).cos())
    } else {
        *radius
    };
    Some((rho * std::f64::consts::PI * r * r * s, r))
}

/// The outward normal of a box's outermost-layer point `x` (spacing `s`): the sum of the
/// normals of the faces within `s` of it, normalised (a corner's points along the diagonal;
/// zero where two opposite faces are both that close, a box one layer thick).
fn box_normal(x: &Vector3<f64>, lo: &Vector3<f64>, hi: &Vector3<f64>, s: f64) -> Vector3<f64> {
    let n = Vector3::from_fn(|a, _| {
        f64::from(u8::from(hi[a] - x[a] < s)) - f64::from(u8::from(x[a] - lo[a] < s))
    });
    if n.norm_squared() > 0.0 {
        n.normalize()
    } else {
        n
    }
}

/// A volume particle, or a skin particle on the outermost layer (its normal set by the
/// caller).
fn volume_sample(x: Vector3<f64>, outer: bool) -> Sample {
    Sample {
        x,
        codim: if outer { Codim::Sheet } else { Codim::Volume },
        normal: Vector3::zeros(),
    }
}

/// The lattice points inside an ellipsoid; the outermost layer (a lattice neighbour falls
/// outside) is skin with the ellipsoid's normal.
fn ellipsoid(c: Vector3<f64>, r: Vector3<f64>, s: f64, anchor: Vector3<f64>) -> Vec<Sample> {
    let inside = |p: &Vector3<f64>| ((p - c).component_div(&r)).norm_squared() <= 1.0;
    box_lattice(c - r, c + r, s, anchor)
        .into_iter()
        .filter(|(p, _)| inside(p))
        .map(|(p, _)| {
            let outer = (0..3).any(|a| {
                [-s, s].iter().any(|d| {
                    let mut q = p;
                    q[a] += d;
                    !inside(&q)
                })
            });
            let mut smp = volume_sample(p, outer);
            if outer {
                smp.normal = (p - c).component_div(&r.component_mul(&r)).normalize();
            }
            smp
        })
        .collect()
}

/// Concentric shells `s` apart sampled along circles of latitude (paper App. E); the outer
/// shell is skin.
fn sphere(c: Vector3<f64>, radius: f64, s: f64) -> Vec<Sample> {
    let mut out = Vec::new();
    let shells = ((radius / s).round() as usize).max(1);
    for k in 0..shells {
        let r = radius - (k as f64 + 0.5) * s;
        if r < 0.25 * s {
            out.push(volume_sample(c, k == 0));
            break;
        }
        let lats = ((std::f64::consts::PI * r / s).round() as usize).max(1);
        for j in 0..lats {
            let theta = (j as f64 + 0.5) * std::f64::consts::PI / lats as f64;
            let ring = r * theta.sin();
            let count = ((std::f64::consts::TAU * ring / s).round() as usize).max(1);
            let z = c + Vector3::z() * (r * theta.cos());
            for p in circle(z, Vector3::x(), Vector3::y(), ring, count, 0.5 * j as f64) {
                let mut smp = volume_sample(p, k == 0);
                if k == 0 {
                    smp.normal = (p - c).normalize();
                }
                out.push(smp);
            }
        }
    }
    out
}

/// A flat film: its centre and concentric rings out to `radius`.
fn disc_membrane(c: Vector3<f64>, n: Vector3<f64>, radius: f64, s: f64) -> Vec<Sample> {
    let (t1, t2) = complete_frame(&n);
    let mut out = vec![Sample {
        x: c,
        codim: Codim::Sheet,
        normal: n,
    }];
    let rings = (radius / s).round() as usize;
    for k in 1..=rings {
        let rk = radius * k as f64 / rings as f64;
        let count = ((std::f64::consts::TAU * rk / s).round() as usize).max(3);
        out.extend(
            circle(c, t1, t2, rk, count, 0.5 * k as f64).map(|x| Sample {
                x,
                codim: Codim::Sheet,
                normal: n,
            }),
        );
    }
    out
}

/// A spherical film on circles of latitude; those within the hole's polar angle are left out.
fn sphere_membrane(c: Vector3<f64>, radius: f64, hole_radius: f64, s: f64) -> Vec<Sample> {
    let cap = (hole_radius / radius).clamp(0.0, 1.0).asin();
    let lats = ((std::f64::consts::PI * radius / s).round() as usize).max(1);
    let mut out = Vec::new();
    for j in 0..lats {
        let theta = (j as f64 + 0.5) * std::f64::consts::PI / lats as f64;
        if hole_radius > 0.0 && theta < cap {
            continue;
        }
        let ring = radius * theta.sin();
        let count = ((std::f64::consts::TAU * ring / s).round() as usize).max(1);
        let z = c + Vector3::z() * (radius * theta.cos());
        out.extend(
            circle(z, Vector3::x(), Vector3::y(), ring, count, 0.5 * j as f64).map(|x| Sample {
                x,
                codim: Codim::Sheet,
                normal: (x - c).normalize(),
            }),
        );
    }
    out
}

/// A cylindrical film: rows of circles along the axis.
fn cylinder_membrane(
    c: Vector3<f64>,
    a: Vector3<f64>,
    radius: f64,
    length: f64,
    s: f64,
) -> Vec<Sample> {
    let (t1, t2) = complete_frame(&a);
    let rows = ((length / s).round() as usize).max(1) + 1;
    let count = ((std::f64::consts::TAU * radius / s).round() as usize).max(3);
    let mut out = Vec::new();
    for k in 0..rows {
        let z = c + a * (-0.5 * length + length * k as f64 / (rows - 1) as f64);
        out.extend(
            circle(z, t1, t2, radius, count, 0.5 * k as f64).map(|x| Sample {
                x,
                codim: Codim::Sheet,
                normal: (x - z).normalize(),
            }),
        );
    }
    out
}

/// A ring of codim-2 particles with their tangents.
fn ring(c: Vector3<f64>, n: Vector3<f64>, radius: f64, s: f64) -> Vec<Sample> {
    let (t1, t2) = complete_frame(&n);
    let count = ((std::f64::consts::TAU * radius / s).round() as usize).max(3);
    circle(c, t1, t2, radius, count, 0.0)
        .map(|x| Sample {
            x,
            codim: Codim::Filament,
            normal: n.cross(&(x - c)).normalize(),
        })
        .collect()
}

/// One disc layer of a jet, `travelled` metres past its nozzle: the jet's cross-section with
/// its outline codim 1.
pub fn jet_layer(
    center: &[f64; 3],
    direction: &[f64; 3],
    radius: f64,
    s: f64,
    travelled: f64,
) -> Vec<Sample> {
    let n = v3(direction).normalize();
    let c = v3(center) + n * travelled;
    disc_points(c, n, radius, s)
        .into_iter()
        .map(|(x, outer)| {
            // The outline's outward normal: radial, across the jet.
            let d = x - c;
            let radial = d - n * n.dot(&d);
            Sample {
                x,
                codim: if outer { Codim::Sheet } else { Codim::Volume },
                normal: if outer && radial.norm() > 0.0 {
                    radial.normalize()
                } else {
                    Vector3::zeros()
                },
            }
        })
        .collect()
}

/// A volume's skin sample whose outward side lies against a wall is no skin there: the
/// liquid meets the solid, not air, and a skin on it would pull the liquid along the wall with
/// a tension the interface does not have. Each axis component `n_a` of a skin sample's normal
/// is dropped where the point a spacing `s` (m) out along that axis, `x + sign(n_a) s e_a`, is
/// inside a wall (`phi < 0`: the solids and the domain's closed faces, m, > 0 outside); a
/// sample left with no component becomes a volume sample, the others keep the renormalised
/// rest (an edge of a box whose other face is free stays skin, with that face's normal).
pub fn free_surface_only(samples: &mut [Sample], s: f64, phi: impl Fn(&Vector3<f64>) -> f64) {
    for smp in samples.iter_mut().filter(|m| m.codim == Codim::Sheet) {
        let mut n = smp.normal;
        for a in 0..3 {
            if n[a] != 0.0 {
                let mut probe = smp.x;
                probe[a] += s * n[a].signum();
                if phi(&probe) < 0.0 {
                    n[a] = 0.0;
                }
            }
        }
        if n == smp.normal {
            continue;
        }
        match n.try_normalize(0.0) {
            Some(u) => smp.normal = u,
            None => {
                smp.codim = Codim::Volume;
                smp.normal = Vector3::zeros();
            }
        }
    }
}

/// Turn a volume's skin samples into volume samples (a scene without a codim-1 stage).
pub fn all_volume(samples: &mut [Sample]) {
    for smp in samples.iter_mut().filter(|m| m.codim == Codim::Sheet) {
        smp.codim = Codim::Volume;
        smp.normal = Vector3::zeros();
    }
}

/// Append samples to `p` with velocity `u`, the masses and radii of the module docs, and
/// film thickness `thickness` (m, films only). Returns the first new index.
pub fn append(
    p: &mut Particles,
    samples: &[Sample],
    u: Vector3<f64>,
    density: f64,
    s: f64,
    film_thickness: Option<f64>,
    fixed: bool,
) -> usize {
    use crate::particles::ParticleInit;
    let first = p.len();
    for smp in samples {
        let m = match film_thickness {
            Some(t) => density * t * s * s,
            None => density * s * s * s,
        };
        let i = p.push(ParticleInit {
            x: smp.x,
            u,
            m,
            r: 0.5 * s,
            codim: smp.codim,
        });
        p.normal[i] = smp.normal;
        if smp.codim == Codim::Sheet {
            p.area[i] = s * s;
        }
        p.thickness[i] = film_thickness.unwrap_or(0.0);
        p.fixed[i] = fixed;
    }
    first
}

/// Signed distance to the union of `solids` (m, > 0 outside every solid).
pub fn solid_distance(solids: &[Solid], x: &Vector3<f64>) -> f64 {
    solids
        .iter()
        .map(|s| match s {
            Solid::Plane { point, normal } => (x - v3(point)).dot(&v3(normal).normalize()),
            Solid::Box { min, max } => {
                let (lo, hi) = (v3(min), v3(max));
                let c = 0.5 * (lo + hi);
                let h = 0.5 * (hi - lo);
                let q = (x - c).abs() - h;
                let outside = q.sup(&Vector3::zeros()).norm();
                outside + q.max().min(0.0)
            }
            Solid::Disc {
                center,
                axis,
                radius,
                thickness,
            } => {
                let d = x - v3(center);
                let n = v3(axis).normalize();
                let along = d.dot(&n);
                let across = (d - along * n).norm();
                let q = nalgebra::Vector2::new(across - radius, along.abs() - 0.5 * thickness);
                q.sup(&nalgebra::Vector2::zeros()).norm() + q.max().min(0.0)
            }
        })
        .fold(f64::INFINITY, f64::min)
}
