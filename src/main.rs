//! The `codim` command-line tool. Library code returns typed errors; this binary turns them
//! into messages and exit codes (anyhow lives only here).

mod cli;

fn main() {
    if let Err(e) = cli::run() {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
