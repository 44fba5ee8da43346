//! `codim mesh DIR [--frame N | --all] --out PATH`: surfaces of a run's frames for rendering
//! (volumes through splashsurf, films triangulated, filaments as tubes, droplets as spheres).

use anyhow::{bail, Context, Result};
use clap::Args;
use codim::mesh::{mesh_frame, particles_of_frame, MeshOptions};
use std::path::PathBuf;

#[derive(Args)]
pub struct MeshArgs {
    /// A run's output folder (its `scene.toml` and `frame_NNNNN.ply`).
    dir: PathBuf,
    /// Frame to mesh (default: the last one).
    #[arg(long, conflicts_with = "all")]
    frame: Option<u64>,
    /// Mesh every frame: `--out` is then a folder, filled with `mesh_NNNNN.EXT`.
    #[arg(long)]
    all: bool,
    /// Output: a `.ply`, `.obj` or `.vtu` file, or with `--all` a folder.
    #[arg(long)]
    out: PathBuf,
    /// With `--all`, the format of the files in the folder: ply, obj or vtu.
    #[arg(long, default_value = "ply")]
    format: String,
    /// Marching-cubes cell of the volume, in units of the volume particles' radius.
    #[arg(long, default_value_t = MeshOptions::default().cube_size)]
    cube_size: f64,
    /// Kernel support of the volume's density, in units of the particles' radius.
    #[arg(long, default_value_t = MeshOptions::default().support)]
    support: f64,
    /// Iso-value of the volume's density, relative to the rest density.
    #[arg(long, default_value_t = MeshOptions::default().iso)]
    iso: f64,
    /// Laplacian smoothing passes on the volume's surface (0 = none).
    #[arg(long, default_value_t = MeshOptions::default().smoothing)]
    smoothing: usize,
    /// A film particle's neighbourhood for its triangulation, in particle spacings.
    #[arg(long, default_value_t = MeshOptions::default().film_reach)]
    film_reach: f64,
    /// Sides of a filament's tube.
    #[arg(long, default_value_t = MeshOptions::default().tube_sides)]
    tube_sides: usize,
}

pub fn run(a: MeshArgs) -> Result<()> {
    let scene_path = a.dir.join("scene.toml");
    let scene = codim::scene::load(&scene_path)
        .with_context(|| format!("{} is not a run's folder", a.dir.display()))?;
    let spacing = codim::scene::spacing_of(&scene);
    let density = scene.fluid.density;
    let opts = MeshOptions {
        cube_size: a.cube_size,
        support: a.support,
        iso: a.iso,
        smoothing: a.smoothing,
        film_reach: a.film_reach,
        tube_sides: a.tube_sides,
    };
    let all = codim::sim::output::ply_frames(&a.dir);
    if all.is_empty() {
        bail!(
            "no frame_NNNNN.ply in {} (the run needs `[output] ply = true`)",
            a.dir.display()
        );
    }
    let (todo, out_of): (Vec<u64>, Box<dyn Fn(u64) -> PathBuf>) = if a.all {
        if !["ply", "obj", "vtu"].contains(&a.format.as_str()) {
            bail!("--format {} is not one of ply, obj, vtu", a.format);
        }
        std::fs::create_dir_all(&a.out)
            .with_context(|| format!("cannot create {}", a.out.display()))?;
        let (dir, ext) = (a.out.clone(), a.format.clone());
        (
            all,
            Box::new(move |f| dir.join(format!("mesh_{f:05}.{ext}"))),
        )
    } else {
        let f = a.frame.or(all.last().copied()).unwrap_or(0);
        let out = a.out.clone();
        (vec![f], Box::new(move |_| out.clone()))
    };
    for f in todo {
        let path = a.dir.join(format!("frame_{f:05}.ply"));
        let cloud = codim::io::ply::read(&path)?;
        let p =
            particles_of_frame(&cloud).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        let t0 = std::time::Instant::now();
        let m = mesh_frame(&p, density, spacing, &opts)?;
        let joined = m.joined();
        let out = out_of(f);
        codim::mesh::write::write(&out, &joined)?;
        println!(
            "frame {f}: {} particles → {} triangles (volume {}, films {}, filaments {}, droplets {}) in {:.2} s → {}",
            p.len(),
            joined.triangles.len(),
            m.volume.triangles.len(),
            m.films.triangles.len(),
            m.filaments.triangles.len(),
            m.droplets.triangles.len(),
            t0.elapsed().as_secs_f64(),
            out.display()
        );
    }
    Ok(())
}
