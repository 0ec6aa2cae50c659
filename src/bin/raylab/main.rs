//! The `raylab` command: glue between the command line and the library.

mod bench_cmd;
mod cli;
mod info_cmd;
mod models_cmd;
mod render_cmd;

use clap::Parser;
use std::process::ExitCode;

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
