//! `raylab bench --kernels`: every structure's ray kernels on the report's models and a built-in scene, Mrays/s
//! per standard ray set (see `raylab::bench::kernel_bench`).

use crate::bench_cmd::{BenchArgs, check_outputs, chosen_accels, runtime, usage};
use crate::render_cmd::CmdError;
use raylab::bench::kernel_bench::{self, KernelRow, NONE_BUDGET};
use raylab::bench::kernels::{KernelConfig, TraceScene};
use raylab::bench::{self, BenchError, Machine, Primitives, output};
use raylab::scene::{Defines, builtin};
use serde::Serialize;

/// Image size and runs of `--quick`.
const QUICK: (u32, u32, usize) = (96, 72, 1);

/// Where a case comes from.
enum Source {
    Model(&'static str, Primitives),
    Builtin(String),
}

/// The JSON report.
#[derive(Serialize)]
struct Report<'a> {
    machine: Machine,
    command: String,
    config: KernelConfig,
    rows: &'a [KernelRow],
}

fn scene_of(src: &Source, args: &BenchArgs, defines: &Defines) -> Result<TraceScene, BenchError> {
    let mut scene = match src {
        Source::Model(name, p) => {
            let m = bench::model_scene(name, *p, args.models_dir.as_deref())?;
            TraceScene::from_scene(m.scene, m.fov)
        }
        Source::Builtin(name) => TraceScene::from_scene(builtin::build(name, defines)?, None),
    };
    let quick = args.quick.then_some((QUICK.0, QUICK.1));
    let (w, h) = quick.unwrap_or((scene.view.width, scene.view.height));
    scene.set_size(args.width.unwrap_or(w), args.height.unwrap_or(h));
    Ok(scene)
}

/// Runs `raylab bench --kernels`.
pub fn run(args: &BenchArgs) -> Result<(), CmdError> {
    let accels = chosen_accels(args)?;
    let (runs, warmup) = check_options(args)?;
    let scene_name = args.scene.clone().unwrap_or_else(|| builtin::DEFAULT_SCENE.to_string());
    let defines = Defines::parse(&args.define).map_err(usage)?;
    builtin::build(&scene_name, &defines).map_err(usage)?;
    let config = KernelConfig { builds: runs, warmup, runs, grouped: true };
    let budget = if args.quick { NONE_BUDGET / 10.0 } else { NONE_BUDGET };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(args.threads).build().map_err(runtime)?;
    let threads = pool.current_num_threads();
    let machine = Machine::detect();
    println!(
        "Machine: {}\n\nRay kernels: each structure built {runs} time(s) (median build), then each set traced {warmup} \
         time(s) untimed and {runs} time(s) timed; Mrays/s of the median pass, with the slowest and fastest. Shadow \
         rays use the any-hit query, the others the closest hit.",
        machine.summary()
    );
    let quiet = args.quiet;
    let mut log = |line: &str| {
        if !quiet {
            eprintln!("bench: {line}");
        }
    };
    let mut rows: Vec<KernelRow> = Vec::new();
    for src in &sources(args, &scene_name) {
        let label = match src {
            Source::Model(name, _) => name.to_string(),
            Source::Builtin(name) if args.define.is_empty() => name.clone(),
            Source::Builtin(name) => format!("{name} ({})", args.define.join(", ")),
        };
        let scene = match scene_of(src, args, &defines) {
            Ok(s) => s,
            Err(BenchError::ModelUnavailable { name, reason }) => {
                log(&format!("skipped {name}: {reason}"));
                println!("\nSkipped {name}: {reason}.");
                continue;
            }
            Err(e) => return Err(runtime(e)),
        };
        let case = pool
            .install(|| kernel_bench::run_kernels(&label, &scene, &accels, config, budget, threads, &mut log))
            .map_err(runtime)?;
        print!("{}", kernel_bench::markdown(&case));
        rows.extend(case);
    }
    if let Some(p) = &args.csv {
        output::write_text(p, &kernel_bench::to_csv(&rows)).map_err(runtime)?;
    }
    if let Some(p) = &args.json {
        let command = std::env::args().collect::<Vec<_>>().join(" ");
        let report = Report { machine, command, config, rows: &rows };
        let text = serde_json::to_string_pretty(&report).map_err(runtime)? + "\n";
        output::write_text(p, &text).map_err(runtime)?;
    }
    let failed = disagreements(&rows);
    if !failed.is_empty() {
        return Err(runtime(format!("results differ from the reference structure's: {}", failed.join("; "))));
    }
    Ok(())
}

/// The timed runs and warm-up passes asked for, after checking every option's range and the output paths.
fn check_options(args: &BenchArgs) -> Result<(usize, usize), CmdError> {
    let runs = args.runs.unwrap_or(if args.quick { QUICK.2 } else { 3 });
    let warmup = args.warmup.unwrap_or(if args.quick { 0 } else { 1 });
    if !(1..=1000).contains(&runs) {
        return Err(usage(format!("--runs must be between 1 and 1000, got {runs}")));
    }
    if warmup > 100 {
        return Err(usage(format!("--warmup must be between 0 and 100, got {warmup}")));
    }
    for (name, v) in [("--width", args.width), ("--height", args.height)] {
        if let Some(v) = v
            && !(1..=8192).contains(&v)
        {
            return Err(usage(format!("{name} must be between 1 and 8192, got {v}")));
        }
    }
    if let Some(d) = &args.models_dir {
        crate::render_cmd::check_models_dir(d)?;
    }
    check_outputs(args)?;
    Ok((runs, warmup))
}

/// What the kernels are measured on: the report's models as the primitives asked for (unless `--no-models`),
/// then the built-in scene `scene_name`.
fn sources(args: &BenchArgs, scene_name: &str) -> Vec<Source> {
    let mut sources = Vec::new();
    if !args.no_models {
        for &p in args.primitives.kinds() {
            sources.extend(bench::MODELS.iter().map(|m| Source::Model(m, p)));
        }
    }
    sources.push(Source::Builtin(scene_name.to_string()));
    sources
}

/// The row kinds whose answers differed from the reference structure's, one line each.
fn disagreements(rows: &[KernelRow]) -> Vec<String> {
    rows.iter()
        .flat_map(|r| r.kinds.iter().map(move |k| (r, k)))
        .filter_map(|(r, k)| {
            let a = k.agreement?;
            (!a.passed()).then(|| {
                format!(
                    "{} / {} / {}: {} of {} rays",
                    r.case,
                    r.accel,
                    k.kind.name(),
                    a.hit_mismatches + a.t_mismatches,
                    a.rays
                )
            })
        })
        .collect()
}
