//! `raylab bench`: every acceleration structure on the report's models, triangles, a scaling study or a
//! built-in scene; Markdown on stdout, CSV, JSON and charts on request.

use crate::render_cmd::CmdError;
use clap::{Args, ValueEnum};
use raylab::accel;
use raylab::bench::{self, BenchConfig, Case, NonePixels, Primitives, Report, Row, Suite, output, table};
use raylab::scene::{Defines, builtin};
use raylab::settings::Settings;
use std::path::{Path, PathBuf};

/// Image size, samples and runs of `--quick`.
const QUICK: (u32, u32, u32) = (96, 72, 1);

/// What the models are made of, on the command line.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum PrimitivesArg {
    /// One sphere per vertex, the report's way.
    #[default]
    Spheres,
    /// The meshes' triangles.
    Triangles,
    /// Both, one table each.
    Both,
}

impl PrimitivesArg {
    /// The forms of the models to measure, in table order.
    pub fn kinds(self) -> &'static [Primitives] {
        match self {
            PrimitivesArg::Spheres => &[Primitives::Spheres],
            PrimitivesArg::Triangles => &[Primitives::Triangles],
            PrimitivesArg::Both => &[Primitives::Spheres, Primitives::Triangles],
        }
    }
}

/// Options of `raylab bench`.
#[derive(Args, Debug, Default)]
#[command(allow_negative_numbers = true)]
pub struct BenchArgs {
    /// Smoke run: a 96x72 image, 1 spp, one run without warm-up, the small end of the scaling study; every
    /// image is still checked against brute force's. Takes seconds.
    #[arg(long)]
    pub quick: bool,

    /// Render brute force (`none`) on every pixel instead of an evenly spread subset (slow: minutes to hours).
    #[arg(long, conflicts_with = "none_stride")]
    pub full: bool,

    /// Render brute force on every N-th pixel of every N-th row and extrapolate [default: the finest stride
    /// keeping it to about 10^9 ray-primitive tests per run].
    #[arg(long, value_name = "N")]
    pub none_stride: Option<u32>,

    /// Time the ray kernels instead of renders, like tinybvh's speed test: every structure on each case's
    /// standard primary, shadow (any hit) and diffuse rays (`raylab trace --write-rays`), Mrays/s per set. The
    /// cases are the report's models (see --primitives) and a built-in scene (--scene, default sphereflake).
    #[arg(long, conflicts_with_all = ["full", "none_stride", "scaling", "spp", "charts", "seed"])]
    pub kernels: bool,

    /// Leave out the report's models (benchmarked by default).
    #[arg(long)]
    pub no_models: bool,

    /// What the models are made of.
    #[arg(long, value_enum, default_value_t = PrimitivesArg::Spheres)]
    pub primitives: PrimitivesArg,

    /// Folder holding bunny.obj, armadillo.obj and igea.ply [default: RAYLAB_MODELS; then the fetch cache and
    /// $RAYLAB_DATA/models (default ../shared/models) are searched].
    #[arg(long = "models", value_name = "DIR")]
    pub models_dir: Option<PathBuf>,

    /// Add the scaling study: sphereflake levels 1 to 6 and random spheres from 10^3 to 10^6.
    #[arg(long)]
    pub scaling: bool,

    /// Add a built-in scene (see `raylab scenes`), e.g. `--scene sphereflake -D level=5`.
    #[arg(long, value_name = "NAME")]
    pub scene: Option<String>,

    /// Set a parameter of the --scene scene (repeatable).
    #[arg(short = 'D', value_name = "NAME=VALUE", requires = "scene")]
    pub define: Vec<String>,

    /// Structures to measure (repeatable) [default: every registered one, see `raylab accels`].
    #[arg(long, value_name = "NAME")]
    pub accel: Vec<String>,

    /// Timed runs per build and render; the median is reported with min and max [default: 3; --quick: 1].
    #[arg(long, value_name = "N")]
    pub runs: Option<usize>,

    /// Untimed warm-up runs before the timed ones [default: 1; --quick: 0]; builds of a few milliseconds
    /// repeat until a quarter second has passed (at most 50).
    #[arg(long, value_name = "N")]
    pub warmup: Option<usize>,

    /// Image width [default: the scene's; the report's models: 640].
    #[arg(long, value_name = "W")]
    pub width: Option<u32>,

    /// Image height [default: the scene's; the report's models: 480].
    #[arg(long, value_name = "H")]
    pub height: Option<u32>,

    /// Samples per pixel [default: the scene's; the report's models: 2].
    #[arg(long, value_name = "N")]
    pub spp: Option<u32>,

    /// Worker threads for builds and renders; 0 = one per core [default: 0].
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub threads: usize,

    /// Seed of the samples [default: the scene's].
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,

    /// Write the results as CSV to FILE.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,

    /// Write the results, machine and settings as JSON to FILE.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,

    /// Write SVG and PNG charts into DIR (created if missing).
    #[arg(long, value_name = "DIR")]
    pub charts: Option<PathBuf>,

    /// No progress lines on stderr.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

pub(crate) fn usage(e: impl std::fmt::Display) -> CmdError {
    CmdError::Usage(e.to_string())
}

pub(crate) fn runtime(e: impl std::fmt::Display) -> CmdError {
    CmdError::Runtime(e.to_string())
}

/// The output files and folder must be writable and must not overwrite each other or a model file.
pub(crate) fn check_outputs(args: &BenchArgs) -> Result<(), CmdError> {
    let mut outputs: Vec<(&str, &Path)> = Vec::new();
    for (path, option) in [(&args.csv, "--csv"), (&args.json, "--json")] {
        if let Some(p) = path {
            outputs.push((option, p.as_path()));
        }
    }
    let mut chart_files: Vec<PathBuf> = Vec::new();
    if let Some(d) = &args.charts {
        crate::outputs::check_output_folder("--charts", d).map_err(usage)?;
        // In an existing folder, the charts must not overwrite the other outputs or a model.
        if d.is_dir() {
            chart_files = bench::charts::file_names().iter().map(|f| d.join(f)).collect();
        }
    }
    outputs.extend(chart_files.iter().map(|p| ("--charts", p.as_path())));
    let model_files: Vec<PathBuf> = bench::cases::model_folders(args.models_dir.as_deref())
        .iter()
        .flat_map(|d| raylab::scene::models::MODELS.iter().map(move |m| d.join(m.file)))
        .filter(|p| p.exists())
        .collect();
    let inputs: Vec<&Path> = model_files.iter().map(PathBuf::as_path).collect();
    crate::outputs::check_outputs(&outputs, &inputs).map_err(usage)
}

/// The structures `--accel` names, in registry order, or all of them.
pub(crate) fn chosen_accels(args: &BenchArgs) -> Result<Vec<String>, CmdError> {
    for a in &args.accel {
        if !accel::NAMES.contains(&a.as_str()) {
            return Err(usage(format!("unknown acceleration structure '{a}' (valid: {})", accel::NAMES.join(", "))));
        }
    }
    let all = args.accel.is_empty();
    Ok(accel::NAMES.iter().filter(|n| all || args.accel.iter().any(|a| a == *n)).map(|s| s.to_string()).collect())
}

/// Checks every option and turns them into the configuration and the cases, before any work.
fn plan(args: &BenchArgs) -> Result<(BenchConfig, Vec<Case>), CmdError> {
    let mut cfg = BenchConfig { threads: args.threads, seed: args.seed, ..Default::default() };
    if args.quick {
        (cfg.width, cfg.height, cfg.spp) = (Some(QUICK.0), Some(QUICK.1), Some(QUICK.2));
        (cfg.runs, cfg.warmup) = (1, 0);
        cfg.none_pixels = NonePixels::Budget(bench::runner::QUICK_NONE_BUDGET);
    }
    cfg.width = args.width.or(cfg.width);
    cfg.height = args.height.or(cfg.height);
    cfg.spp = args.spp.or(cfg.spp);
    cfg.runs = args.runs.unwrap_or(cfg.runs);
    cfg.warmup = args.warmup.unwrap_or(cfg.warmup);
    if !(1..=1000).contains(&cfg.runs) {
        return Err(usage(format!("--runs must be between 1 and 1000, got {}", cfg.runs)));
    }
    if cfg.warmup > 100 {
        return Err(usage(format!("--warmup must be between 0 and 100, got {}", cfg.warmup)));
    }
    // The sizes are checked as a render would check them (ranges, framebuffer memory).
    let mut probe = Settings { threads: args.threads, ..Default::default() };
    probe.width = cfg.width.unwrap_or(probe.width);
    probe.height = cfg.height.unwrap_or(probe.height);
    probe.samples_per_pixel = cfg.spp.unwrap_or(probe.samples_per_pixel);
    probe.validate().map_err(usage)?;
    if args.full {
        cfg.none_pixels = NonePixels::Full;
    } else if let Some(s) = args.none_stride {
        if !(1..=4096).contains(&s) {
            return Err(usage(format!("--none-stride must be between 1 and 4096, got {s}")));
        }
        cfg.none_pixels = NonePixels::Stride(s);
    }
    cfg.accels = chosen_accels(args)?;
    if let Some(d) = &args.models_dir {
        crate::render_cmd::check_models_dir(d)?;
    }
    check_outputs(args)?;

    let mut cases = Vec::new();
    if !args.no_models {
        for &p in args.primitives.kinds() {
            cases.extend(bench::model_cases(p, args.models_dir.clone()));
        }
    }
    if args.scaling {
        cases.extend(bench::scaling_cases(args.quick));
    }
    if let Some(name) = &args.scene {
        // Made once here so that an unknown scene or a bad -D is refused before any work.
        builtin::build(name, &Defines::parse(&args.define).map_err(usage)?).map_err(usage)?;
        cases.push(bench::builtin_case(name, &args.define));
    }
    if cases.is_empty() {
        return Err(usage("nothing to benchmark: --no-models needs --scaling or --scene"));
    }
    Ok((cfg, cases))
}

/// Runs the benchmark as the options ask.
pub fn run(args: &BenchArgs) -> Result<(), CmdError> {
    if args.kernels {
        return crate::kernels_cmd::run(args);
    }
    let (cfg, cases) = plan(args)?;
    let machine = bench::Machine::detect();
    let quiet = args.quiet;
    let mut log = |line: &str| {
        if !quiet {
            eprintln!("bench: {line}");
        }
    };
    println!("{}", table::preamble(&machine, cfg.runs, cfg.warmup));

    let mut rows: Vec<Row> = Vec::new();
    let mut skipped = Vec::new();
    let mut suite_rows: Vec<Row> = Vec::new();
    let mut current: Option<Suite> = None;
    let flush = |suite: Option<Suite>, rows: &mut Vec<Row>| {
        if let Some(s) = suite {
            print!("{}", table::markdown(s, rows));
        }
        rows.clear();
    };
    for case in &cases {
        if current != Some(case.suite) {
            flush(current, &mut suite_rows);
            current = Some(case.suite);
        }
        match bench::run_case(case, &cfg, &mut log) {
            Ok(r) => {
                suite_rows.extend(r.iter().cloned());
                rows.extend(r);
            }
            // A missing model skips its rows; everything else is a failure.
            Err(bench::BenchError::ModelUnavailable { name, reason }) => {
                log(&format!("skipped {name}: {reason}"));
                skipped.push((name, reason));
            }
            Err(e) => return Err(runtime(e)),
        }
    }
    flush(current, &mut suite_rows);
    if rows.is_empty() {
        let why: Vec<String> = skipped.iter().map(|(n, r)| format!("{n}: {r}")).collect();
        return Err(runtime(format!("nothing was measured: {}", why.join("; "))));
    }
    // Models skipped for one reason (the loader or the folder missing) are listed once.
    let mut reasons: Vec<(String, Vec<String>)> = Vec::new();
    for (name, reason) in &skipped {
        match reasons.iter_mut().find(|(r, _)| r == reason) {
            Some((_, names)) => names.push(name.clone()),
            None => reasons.push((reason.clone(), vec![name.clone()])),
        }
    }
    for (reason, names) in &reasons {
        println!("\nSkipped {}: {reason}.", names.join(", "));
    }

    let report = Report { machine, config: cfg, command: std::env::args().collect::<Vec<_>>().join(" "), rows };
    if let Some(p) = &args.csv {
        output::write_text(p, &output::to_csv(&report.rows)).map_err(runtime)?;
        log(&format!("wrote {}", p.display()));
    }
    if let Some(p) = &args.json {
        output::write_text(p, &output::to_json(&report).map_err(runtime)?).map_err(runtime)?;
        log(&format!("wrote {}", p.display()));
    }
    if let Some(d) = &args.charts {
        std::fs::create_dir_all(d).map_err(|e| runtime(format!("cannot create '{}': {e}", d.display())))?;
        for f in bench::charts::write_charts(d, &report.rows).map_err(runtime)? {
            log(&format!("wrote {}", f.display()));
        }
    }
    let failed: Vec<String> = report
        .rows
        .iter()
        .filter_map(|r| {
            let c = r.check?;
            (!c.passed()).then(|| format!("{} / {}: {} of {} pixels", r.case, r.accel, c.differing, c.compared))
        })
        .collect();
    if !failed.is_empty() {
        return Err(runtime(format!("images differ from brute force's: {}", failed.join("; "))));
    }
    Ok(())
}
