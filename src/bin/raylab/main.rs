//! The `raylab` command: glue between the command line and the library.

mod bench_cmd;
mod cli;
mod info_cmd;
mod models_cmd;
mod render_cmd;

use clap::Parser;
use std::process::ExitCode;

/// mimalloc (Leijen, Zorn and de Moura 2019) instead of the system allocator: it keeps freed pages for reuse,
/// where glibc's returns the large blocks a build allocates to the kernel and faults them back in on the next
/// build (thousands of page faults per LBVH build of the sphereflake, a visible share of its few milliseconds).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> ExitCode {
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
