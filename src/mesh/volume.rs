//! The volume's surface: the codim-0 particles and the skin that bounds them, splatted into an
//! SPH density and contoured by marching cubes through `splashsurf_lib` (Löschner et al.,
//! splashsurf), with its Laplacian smoothing as the option.
//!
//! splashsurf takes one particle radius; each particle's volume `V = m / ρ` gives
//! `r = (3 V̄ / 4π)^{1/3}` from their mean `V̄`, so the iso-surface at `iso · ρ` encloses the
//! liquid's volume whatever the sampling. Films, filaments and droplets are meshed apart
//! ([`super::film`], [`super::tube`]): a level set of a one-particle sheet would be holes.

use super::{MeshError, MeshOptions, Part, TriMesh};
use crate::particles::{Codim, Particles};
use nalgebra::Vector3;
use splashsurf_lib::mesh::Mesh3d;

/// Is particle `i` part of the volume (codim 0, or a skin: codim 1 without film thickness)?
pub fn in_volume(p: &Particles, i: usize) -> bool {
    match p.codim[i] {
        Codim::Volume => true,
        Codim::Sheet => p.thickness[i] <= 0.0,
        _ => false,
    }
}

/// The volume's iso-surface; empty when the frame has no volume.
///
/// # Errors
/// [`MeshError::Volume`] when splashsurf fails.
pub fn volume_mesh(p: &Particles, density: f64, opts: &MeshOptions) -> Result<TriMesh, MeshError> {
    let idx: Vec<usize> = (0..p.len()).filter(|&i| in_volume(p, i)).collect();
    if idx.is_empty() {
        return Ok(TriMesh::default());
    }
    let mean_volume = idx.iter().map(|&i| p.m[i] / density).sum::<f64>() / idx.len() as f64;
    let r = (3.0 * mean_volume / (4.0 * std::f64::consts::PI)).cbrt();
    if !(r.is_finite() && r > 0.0) {
        return Err(MeshError::Volume(format!(
            "the volume particles' mean volume {mean_volume:e} m³ gives no radius"
        )));
    }
    let positions: Vec<splashsurf_lib::nalgebra::Vector3<f64>> = idx
        .iter()
        .map(|&i| splashsurf_lib::nalgebra::Vector3::new(p.x[i].x, p.x[i].y, p.x[i].z))
        .collect();
    let mut params = splashsurf_lib::Parameters::new(r, opts.support * r, opts.cube_size * r);
    params.rest_density = density;
    params.iso_surface_threshold = opts.iso;
    let rec = splashsurf_lib::reconstruct_surface::<i64, f64>(&positions, &params)
        .map_err(|e| MeshError::Volume(error_chain(&e)))?;
    let mut mesh = rec.mesh;
    if opts.smoothing > 0 {
        let conn = mesh.vertex_vertex_connectivity();
        let weights = vec![1.0; mesh.vertices.len()];
        splashsurf_lib::postprocessing::par_laplacian_smoothing_inplace(
            &mut mesh,
            &conn,
            opts.smoothing,
            0.5,
            &weights,
        );
    }
    let n = mesh.vertices.len();
    let mut out = TriMesh {
        vertices: mesh
            .vertices
            .iter()
            .map(|v| Vector3::new(v.x, v.y, v.z))
            .collect(),
        triangles: mesh.triangles.iter().map(|t| t.map(|v| v as u32)).collect(),
        thickness: vec![0.0; n],
        part: vec![Part::Volume; n],
    };
    // Outward normals: marching cubes' winding depends on the sign convention of the field.
    if out.volume() < 0.0 {
        for t in &mut out.triangles {
            t.swap(1, 2);
        }
    }
    Ok(out)
}

fn error_chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut src = e.source();
    while let Some(c) = src {
        s.push_str(": ");
        s.push_str(&c.to_string());
        src = c.source();
    }
    s
}
