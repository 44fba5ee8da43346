//! Pictures from a pinhole camera, z-buffered: particle splats shaded as small spheres and
//! coloured by codimension (0 blue, 1 orange, 2 red, 3 green), or a frame's surface mesh
//! ([`crate::mesh`]) shaded and coloured by part, films by their thin-film interference
//! colour.

use nalgebra::Vector3;

/// A pinhole camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Eye position (m).
    pub eye: Vector3<f64>,
    /// Point looked at (m).
    pub target: Vector3<f64>,
    /// Up direction.
    pub up: Vector3<f64>,
    /// Vertical field of view (degrees).
    pub fov_deg: f64,
}

impl Camera {
    /// A camera that frames the box `[lo, hi]`: looking at its centre from the front-right and
    /// above, far enough that the whole box fits, with `up` the axis gravity points against
    /// (z unless the box is tallest in y).
    pub fn framing(lo: Vector3<f64>, hi: Vector3<f64>, up: Vector3<f64>) -> Self {
        let c = 0.5 * (lo + hi);
        let r = 0.5 * (hi - lo).norm();
        let fov_deg: f64 = 40.0;
        let dist = r / (0.5 * fov_deg.to_radians()).tan() * 1.05;
        // A view direction that is not parallel to `up`.
        let side = if up.z.abs() > 0.5 {
            Vector3::new(1.0, -1.6, 0.0)
        } else {
            Vector3::new(1.0, 0.0, 1.6)
        };
        let dir = (side.normalize() + 0.6 * up.normalize()).normalize();
        Self {
            eye: c + dir * dist,
            target: c,
            up,
            fov_deg,
        }
    }
}

/// A `w × h` picture's vertical grey gradient and an empty depth buffer.
fn background(w: usize, h: usize) -> (Vec<u8>, Vec<f64>) {
    let mut rgb = vec![0u8; w * h * 3];
    for (i, px) in rgb.chunks_exact_mut(3).enumerate() {
        let t = (i / w) as f64 / h as f64;
        let g = (40.0 + 30.0 * t) as u8;
        px.copy_from_slice(&[g, g, g + 6]);
    }
    (rgb, vec![f64::INFINITY; w * h])
}

/// The camera's axes, its focal length in pixels for an image `h` high, and the light
/// direction (from behind the viewer, above and to the right).
struct View {
    fwd: Vector3<f64>,
    right: Vector3<f64>,
    up: Vector3<f64>,
    f: f64,
    light: Vector3<f64>,
}

impl View {
    fn of(cam: &Camera, h: usize) -> Self {
        let fwd = (cam.target - cam.eye).normalize();
        let right = fwd.cross(&cam.up).normalize();
        let up = right.cross(&fwd);
        Self {
            fwd,
            right,
            up,
            f: 0.5 * h as f64 / (0.5 * cam.fov_deg.to_radians()).tan(),
            light: (-fwd + up * 0.8 + right * 0.4).normalize(),
        }
    }
}

/// RGB colour of a codimension.
pub fn codim_colour(c: u8) -> [u8; 3] {
    match c {
        0 => [60, 120, 220],
        1 => [245, 150, 40],
        2 => [220, 50, 50],
        _ => [70, 190, 90],
    }
}

/// Render particles at `x` (m) with radii `r` (m) and codims `codim` into a `w × h` image.
/// Returns the RGB pixels row by row and the number of particles that landed in view.
pub fn render(
    x: &[Vector3<f64>],
    r: &[f64],
    codim: &[u8],
    cam: &Camera,
    w: usize,
    h: usize,
) -> (Vec<u8>, usize) {
    let (mut rgb, mut depth) = background(w, h);
    let View {
        fwd,
        right,
        up,
        f,
        light,
    } = View::of(cam, h);
    let mut seen = 0;
    for i in 0..x.len() {
        let d = x[i] - cam.eye;
        let z = d.dot(&fwd);
        if !(z > 1e-9) || !z.is_finite() {
            continue;
        }
        let sx = 0.5 * w as f64 + f * d.dot(&right) / z;
        let sy = 0.5 * h as f64 - f * d.dot(&up) / z;
        let rad = (f * r[i] / z).max(0.7);
        if sx + rad < 0.0 || sy + rad < 0.0 || sx - rad >= w as f64 || sy - rad >= h as f64 {
            continue;
        }
        seen += 1;
        let base = codim_colour(codim[i]);
        let (x0, x1) = (
            (sx - rad).floor().max(0.0) as usize,
            ((sx + rad).ceil() as usize).min(w - 1),
        );
        let (y0, y1) = (
            (sy - rad).floor().max(0.0) as usize,
            ((sy + rad).ceil() as usize).min(h - 1),
        );
        for py in y0..=y1 {
            for pxl in x0..=x1 {
                let u = (pxl as f64 + 0.5 - sx) / rad;
                let v = (py as f64 + 0.5 - sy) / rad;
                let q = u * u + v * v;
                if q > 1.0 {
                    continue;
                }
                let nz = (1.0 - q).sqrt();
                let zz = z - nz * r[i];
                let k = py * w + pxl;
                if zz >= depth[k] {
                    continue;
                }
                depth[k] = zz;
                // Sphere normal in world space, Lambert plus ambient.
                let n = right * u - up * v - fwd * nz;
                let shade = 0.35 + 0.65 * n.dot(&light).max(0.0);
                for ch in 0..3 {
                    rgb[3 * k + ch] = (base[ch] as f64 * shade).min(255.0) as u8;
                }
            }
        }
    }
    (rgb, seen)
}

/// The colour a soap film of thickness `d` (m) reflects in white light at normal incidence:
/// Airy's reflectance of a water layer (n = 1.33) in air,
/// `R(λ) = 2ρ²(1 − cos δ) / (1 + ρ⁴ − 2ρ² cos δ)`, `ρ = (1 − n)/(1 + n)`, `δ = 4π n d / λ`,
/// averaged over 400–500 nm (blue), 500–600 (green) and 600–700 (red) and scaled by its
/// largest value `4ρ²/(1 + ρ²)²`. A film thinner than about 30 nm reflects almost nothing (the
/// "black film" before bursting); 0.1–1 µm gives the interference colours; a film of many
/// micrometres averages to grey (the mean over the phase, `2ρ²/(1 + ρ²)`), as a thick film
/// looks.
pub fn thin_film_rgb(d: f64) -> [f64; 3] {
    let n = 1.33;
    let rho = (1.0 - n) / (1.0 + n);
    let r2 = rho * rho;
    let rmax = 4.0 * r2 / ((1.0 + r2) * (1.0 + r2));
    let band = |lo: f64, hi: f64| {
        // Fringes across the band: beyond a few, the band sees every phase evenly and the
        // mean over δ, 2ρ²/(1 + ρ²), is the answer (and sampling would alias).
        let fringes = 2.0 * n * d.max(0.0) * (1.0 / lo - 1.0 / hi);
        if fringes > 4.0 {
            return 2.0 * r2 / (1.0 + r2) / rmax;
        }
        let k = 32;
        (0..k)
            .map(|i| {
                let lambda = lo + (hi - lo) * (i as f64 + 0.5) / k as f64;
                let c = (4.0 * std::f64::consts::PI * n * d.max(0.0) / lambda).cos();
                2.0 * r2 * (1.0 - c) / (1.0 + r2 * r2 - 2.0 * r2 * c)
            })
            .sum::<f64>()
            / (k as f64 * rmax)
    };
    [
        band(600e-9, 700e-9),
        band(500e-9, 600e-9),
        band(400e-9, 500e-9),
    ]
}

/// RGB (0–1) of a mesh vertex: water blue for the volume, the film's interference colour for
/// films (a third of it a pale base, so a thin film stays visible), orange filaments, red
/// droplets.
fn mesh_colour(part: crate::mesh::Part, thickness: f64) -> [f64; 3] {
    use crate::mesh::Part;
    match part {
        Part::Volume => [0.24, 0.47, 0.86],
        Part::Film => {
            let c = thin_film_rgb(thickness);
            [0.25 + 0.75 * c[0], 0.25 + 0.75 * c[1], 0.28 + 0.72 * c[2]]
        }
        Part::Filament => [0.96, 0.59, 0.16],
        Part::Droplet => [0.86, 0.2, 0.2],
    }
}

/// Render a triangle mesh into a `w × h` image: z-buffered, Gouraud-shaded (ambient plus
/// two-sided Lambert, so a film reads from either side), coloured by part and, on films, by
/// thickness ([`thin_film_rgb`]). Returns the RGB pixels row by row and the number of
/// triangles that landed in view.
pub fn render_mesh(m: &crate::mesh::TriMesh, cam: &Camera, w: usize, h: usize) -> (Vec<u8>, usize) {
    let (mut rgb, mut depth) = background(w, h);
    let View {
        fwd,
        right,
        up,
        f,
        light,
    } = View::of(cam, h);
    // Area-weighted vertex normals, then a colour per vertex.
    let mut normal = vec![Vector3::zeros(); m.vertices.len()];
    for t in &m.triangles {
        let [a, b, c] = t.map(|v| m.vertices[v as usize]);
        let n = (b - a).cross(&(c - a));
        for v in t {
            normal[*v as usize] += n;
        }
    }
    let colour: Vec<[f64; 3]> = (0..m.vertices.len())
        .map(|v| {
            let n = normal[v].try_normalize(0.0).unwrap_or_else(|| -fwd);
            let shade = 0.35 + 0.65 * n.dot(&light).abs();
            mesh_colour(m.part[v], m.thickness[v]).map(|c| c * shade)
        })
        .collect();
    let screen: Vec<Option<[f64; 3]>> = m
        .vertices
        .iter()
        .map(|x| {
            let d = x - cam.eye;
            let z = d.dot(&fwd);
            (z > 1e-9 && z.is_finite()).then(|| {
                [
                    0.5 * w as f64 + f * d.dot(&right) / z,
                    0.5 * h as f64 - f * d.dot(&up) / z,
                    z,
                ]
            })
        })
        .collect();
    let mut seen = 0;
    for t in &m.triangles {
        let (Some(a), Some(b), Some(c)) = (
            screen[t[0] as usize],
            screen[t[1] as usize],
            screen[t[2] as usize],
        ) else {
            continue;
        };
        let area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if area.abs() < 1e-12 {
            continue;
        }
        let x0 = a[0].min(b[0]).min(c[0]).floor().max(0.0);
        let x1 = a[0].max(b[0]).max(c[0]).ceil().min(w as f64 - 1.0);
        let y0 = a[1].min(b[1]).min(c[1]).floor().max(0.0);
        let y1 = a[1].max(b[1]).max(c[1]).ceil().min(h as f64 - 1.0);
        if x0 > x1 || y0 > y1 {
            continue;
        }
        seen += 1;
        let cols = t.map(|v| colour[v as usize]);
        for py in y0 as usize..=y1 as usize {
            for pxl in x0 as usize..=x1 as usize {
                let (px, py_) = (pxl as f64 + 0.5, py as f64 + 0.5);
                let wa = ((b[0] - px) * (c[1] - py_) - (b[1] - py_) * (c[0] - px)) / area;
                let wb = ((c[0] - px) * (a[1] - py_) - (c[1] - py_) * (a[0] - px)) / area;
                let wc = 1.0 - wa - wb;
                if wa < 0.0 || wb < 0.0 || wc < 0.0 {
                    continue;
                }
                let z = wa * a[2] + wb * b[2] + wc * c[2];
                let k = py * w + pxl;
                if z >= depth[k] {
                    continue;
                }
                depth[k] = z;
                for ch in 0..3 {
                    let v = wa * cols[0][ch] + wb * cols[1][ch] + wc * cols[2][ch];
                    rgb[3 * k + ch] = (255.0 * v).clamp(0.0, 255.0) as u8;
                }
            }
        }
    }
    (rgb, seen)
}
