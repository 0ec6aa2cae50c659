//! `raylab models fetch|list`.

use crate::cli::ModelsCommand;
use crate::render_cmd::CmdError;
use raylab::scene::models::{self, Fetched, MODELS, Presence, Timeouts};
use std::io::Write;
use std::path::PathBuf;

/// Prints a line; a closed stdout (`| head`) is ignored rather than a panic as with `println!`.
macro_rules! out {
    ($o:expr, $($t:tt)*) => {{
        let _ = writeln!($o, $($t)*);
    }};
}

fn cache() -> Result<PathBuf, CmdError> {
    models::cache_dir()
        .ok_or_else(|| CmdError::Runtime("no cache folder: set RAYLAB_CACHE (or XDG_CACHE_HOME or HOME)".into()))
}

/// Runs a models command.
pub fn run(cmd: &ModelsCommand) -> Result<(), CmdError> {
    let mut o = std::io::stdout().lock();
    match cmd {
        ModelsCommand::Fetch { model, connect_timeout, idle_timeout, timeout } => {
            let mut timeouts = Timeouts::from_env().map_err(CmdError::Usage)?;
            for (option, value, slot) in [
                ("--connect-timeout", connect_timeout, &mut timeouts.connect),
                ("--idle-timeout", idle_timeout, &mut timeouts.idle),
                ("--timeout", timeout, &mut timeouts.total),
            ] {
                if let Some(v) = value {
                    *slot = models::parse_timeout(v).map_err(|e| CmdError::Usage(format!("{option}: {e}")))?;
                }
            }
            let dir = cache()?;
            let base = std::env::var("RAYLAB_MODELS_URL").ok().filter(|s| !s.is_empty());
            let wanted: Vec<_> = MODELS.iter().filter(|m| model == "all" || m.name == model).collect();
            let mut failures = Vec::new();
            for m in wanted {
                let url = models::url_of(m, base.as_deref());
                match models::fetch(m, &dir, &url, &timeouts) {
                    Ok(Fetched::AlreadyPresent(p)) => out!(o, "{}: already present ({})", m.name, p.display()),
                    Ok(Fetched::Downloaded(p, n)) => out!(o, "{}: downloaded {n} bytes to {}", m.name, p.display()),
                    Err(e) => {
                        eprintln!("raylab: error: {}", raylab::text::one_line(&e.to_string()));
                        failures.push(m.name);
                    }
                }
            }
            if failures.is_empty() {
                Ok(())
            } else {
                Err(CmdError::Runtime(format!("could not fetch: {}", failures.join(", "))))
            }
        }
        ModelsCommand::List { models: dir } => {
            let mut folders = Vec::new();
            if let Ok(c) = cache() {
                folders.push(("cache", c));
            }
            let extra = dir.clone().or_else(|| std::env::var_os("RAYLAB_MODELS").map(PathBuf::from));
            if let Some(d) = extra {
                folders.push(("models folder", d));
            }
            for (what, dir) in folders {
                out!(o, "{what}: {}", dir.display());
                for m in MODELS {
                    let state = match models::presence(m, &dir) {
                        Presence::Missing => format!("missing (raylab models fetch {})", m.name),
                        Presence::Verified(_) => format!("present, {} bytes, SHA-256 verified", m.size),
                        Presence::Mismatch(_, got) => format!("present but SHA-256 differs ({got})"),
                    };
                    out!(
                        o,
                        "  {:<10} {:<14} {:>7} vertices {:>7} triangles  {state}",
                        m.name,
                        m.file,
                        m.vertices,
                        m.triangles
                    );
                }
            }
            Ok(())
        }
    }
}
