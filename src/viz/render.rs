//! Particle splats from a pinhole camera, z-buffered, shaded as small spheres and coloured
//! by codimension (0 blue, 1 orange, 2 red, 3 green).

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
    let mut rgb = vec![0u8; w * h * 3];
    for (i, px) in rgb.chunks_exact_mut(3).enumerate() {
        // A vertical gradient background.
        let t = (i / w) as f64 / h as f64;
        let g = (40.0 + 30.0 * t) as u8;
        px.copy_from_slice(&[g, g, g + 6]);
    }
    let mut depth = vec![f64::INFINITY; w * h];
    let fwd = (cam.target - cam.eye).normalize();
    let right = fwd.cross(&cam.up).normalize();
    let up = right.cross(&fwd);
    let f = 0.5 * h as f64 / (0.5 * cam.fov_deg.to_radians()).tan();
    let light = (-fwd + up * 0.8 + right * 0.4).normalize();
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
