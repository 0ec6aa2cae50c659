//! The `raylab` command: glue between the command line and the library.

mod bench_cmd;
mod cli;
mod info_cmd;
mod models_cmd;
mod outputs;
mod render_cmd;

use clap::Parser;
use std::process::ExitCode;

/// mimalloc (Leijen, Zorn and de Moura 2019) instead of the system allocator: it keeps freed pages for reuse,
/// where glibc's returns the large blocks a build allocates to the kernel and faults them back in on the next
/// build (with glibc, 200 LBVH builds of the sphereflake took 175,000 page faults, about 875 per build and
/// scene copy; with the tunables that stop trimming, 7,000).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> ExitCode {
    // Temporary files being written are removed if the run is interrupted (SIGINT, SIGTERM, SIGHUP).
    if let Err(e) = raylab::atomic::install_signal_cleanup() {
        eprintln!("raylab: warning: cannot watch for signals ({e}); an interrupted write may leave a .part file");
    }
    let args = cli::Cli::parse();
    let result = match args.command.unwrap_or(cli::Command::Render(Box::default())) {
        cli::Command::Render(r) => render_cmd::run(&r),
        cli::Command::Scenes => {
            cli::print_scenes();
            Ok(())
        }
        cli::Command::Accels => {
            cli::print_accels();
            Ok(())
        }
        cli::Command::Bench(b) => bench_cmd::run(&b),
        cli::Command::Models(m) => models_cmd::run(&m),
        cli::Command::Info(i) => info_cmd::run(&i),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("raylab: error: {}", e.message());
            ExitCode::from(e.exit_code())
        }
    }
}
