//! The `raylab` command: glue between the command line and the library.

mod assemble_cmd;
mod bench_cmd;
mod cli;
mod compare_cmd;
mod info_cmd;
mod kernels_cmd;
mod models_cmd;
mod outputs;
mod render_cmd;
mod trace_cmd;

use clap::Parser;
use std::process::ExitCode;

/// mimalloc (Leijen, Zorn and de Moura 2019) instead of the system allocator: it keeps freed pages for reuse,
/// where glibc's returns the large blocks a build allocates to the kernel and faults them back in on the next
/// build (the page-fault counts are in BENCHMARKS.md).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> ExitCode {
    // A closed stdout (`raylab scenes | head -1`) ends the process quietly, as it does any Unix tool, instead of
    // making the next print panic: Rust starts programs with SIGPIPE ignored.
    // SAFETY: setting a signal's disposition to its default, before any other thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    disable_transparent_huge_pages();
    // Temporary files being written are removed if the run is interrupted (SIGINT, SIGTERM, SIGHUP).
    if let Err(e) = raylab::atomic::install_signal_cleanup() {
        eprintln!("raylab: warning: cannot watch for signals ({e}); an interrupted write may leave a .part file");
    }
    let args = match cli::Cli::try_parse() {
        Ok(a) => a,
        Err(e) => return command_line_error(e),
    };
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
        cli::Command::Integrators => {
            cli::print_integrators();
            Ok(())
        }
        cli::Command::Bench(b) => bench_cmd::run(&b),
        cli::Command::Models(m) => models_cmd::run(&m),
        cli::Command::Info(i) => info_cmd::run(&i),
        cli::Command::Compare(c) => return compare_cmd::run(&c),
        cli::Command::Trace(t) => trace_cmd::run(&t),
        cli::Command::Assemble(a) => assemble_cmd::run(&a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("raylab: error: {}", raylab::text::one_line(e.message()));
            ExitCode::from(e.exit_code())
        }
    }
}

/// Turns transparent huge pages off for this process (Linux). mimalloc asks for them on its arenas, and on the
/// virtual machines measured the first touch of a fresh 2 MiB page is slow (the kernel's page clearing takes
/// most of a cold build); a build writes fresh memory, so with huge pages a process's first builds run several
/// times slower than later ones, and a render builds once. The cost is a few per cent on incoherent rays over
/// the largest scenes (more TLB misses); BENCHMARKS.md has both figures.
fn disable_transparent_huge_pages() {
    #[cfg(target_os = "linux")]
    // SAFETY: prctl with integer arguments (passed as the `unsigned long`s the kernel reads); it changes only
    // this process's memory policy, and a kernel without the option refuses it harmlessly (the result is
    // ignored: huge pages then stay as they were).
    unsafe {
        let (on, unused) = (1 as libc::c_ulong, 0 as libc::c_ulong);
        libc::prctl(libc::PR_SET_THP_DISABLE, on, unused, unused, unused);
    }
}

/// Help and version go out as clap prints them; a parse error becomes one line on stderr and status 2.
fn command_line_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
        let _ = e.print();
        return ExitCode::SUCCESS;
    }
    let text = e.render().to_string();
    eprintln!("raylab: error: {}", raylab::text::one_line(&one_line_clap(&text)));
    ExitCode::from(2)
}

/// clap's several-line error as one line: the message, its list or tip in brackets, and where to get help
/// ("unexpected argument '--wdth' found (tip: a similar argument exists: '--width'); see 'raylab render
/// --help'").
fn one_line_clap(text: &str) -> String {
    let mut lines = text.lines();
    let mut msg = lines.next().unwrap_or("").trim_start_matches("error: ").trim().to_string();
    // "the following required arguments were not provided:" is followed by one argument per line.
    let listing = msg.ends_with(':');
    let mut items = Vec::new();
    let mut notes = Vec::new();
    let mut command = String::from("raylab");
    for line in lines {
        let t = line.trim();
        if let Some(usage) = t.strip_prefix("Usage: ") {
            let words: Vec<&str> = usage.split_whitespace().take_while(|w| !w.starts_with(['-', '[', '<'])).collect();
            if !words.is_empty() {
                command = words.join(" ");
            }
        } else if t.is_empty() || t.starts_with("For more information") {
            continue;
        } else if listing && notes.is_empty() && !t.starts_with("tip:") {
            items.push(t.to_string());
        } else {
            notes.push(t.trim_start_matches('[').trim_end_matches(']').to_string());
        }
    }
    if listing {
        msg = format!("{msg} {}", items.join(", "));
    }
    let notes = if notes.is_empty() { String::new() } else { format!(" ({})", notes.join("; ")) };
    format!("{msg}{notes}; see '{command} --help'")
}
