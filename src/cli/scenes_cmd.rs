//! `codim scenes`: the built-in scenes and whether each can run now.

use anyhow::Result;
use codim::scene;

pub fn run() -> Result<()> {
    println!("Built-in scenes (run one with `codim run NAME` or copy it from scenes/):\n");
    for (file, text) in scene::BUILTIN {
        let name = file.trim_end_matches(".toml");
        match scene::parse(text, file) {
            Ok(s) => {
                let missing = s.missing_physics();
                let status = if missing.is_empty() {
                    "runnable".to_string()
                } else {
                    format!("waiting for {}", missing.join("; "))
                };
                let g = scene::grid_of(&s.domain);
                println!(
                    "  {name:<18} {:>4}×{}×{} grid  {status}\n  {:<18} {}",
                    g.n[0], g.n[1], g.n[2], "", s.description
                );
            }
            Err(e) => println!("  {name:<18} invalid: {e}"),
        }
    }
    Ok(())
}
