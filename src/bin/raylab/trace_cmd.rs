//! `raylab trace`: the ray-kernel laboratory. Times structures' queries on the rays of a ray file (the format of
//! the Embree comparison kit), or writes a scene's standard ray sets for other libraries to trace.

use crate::render_cmd::{CmdError, load_scene_file};
use clap::{Args, ValueEnum};
use raylab::accel::AccelStats;
use raylab::accel::{self, AccelError, AccelParams};
use raylab::bench::Timing;
use raylab::bench::kernels::{self, Agreement, KernelConfig, Measurement, Query, Shapes, TraceScene};
use raylab::bench::rayfile::{self, MAX_RAYS, RayRecord};
use raylab::bench::raysets::RayKind;
use raylab::scene::mesh_io::{MeshFormat, load_mesh};
use raylab::text::quote;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

/// The query, on the command line.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum QueryArg {
    /// The nearest hit.
    #[default]
    Closest,
    /// Any hit (early exit), as shadow rays ask.
    Any,
}

/// The ray set, on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum KindArg {
    /// Camera rays through the pixel centres.
    Primary,
    /// From the primary hits towards the light.
    Shadow,
    /// From the primary hits in uniformly distributed directions.
    Diffuse,
}

/// Options of `raylab trace`.
#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct TraceArgs {
    /// A scene file (.xml) or a mesh (.obj, .ply).
    pub input: PathBuf,

    /// Trace the rays of FILE: magic "RAYS\0\0\0\1", uint64 count, then float32 ox oy oz tmin dx dy dz tmax
    /// per ray, little-endian, unit directions (the format of ../shared/peers/embree/README.md).
    #[arg(long, value_name = "FILE", required_unless_present = "write_rays", conflicts_with = "write_rays")]
    pub rays: Option<PathBuf>,

    /// A mesh as one sphere per vertex (every vertex of the file) instead of its triangles.
    #[arg(long)]
    pub spheres: bool,

    /// Radius of the --spheres spheres, in the mesh's units [default: 0.7 x the mean edge length].
    #[arg(long, value_name = "R", requires = "spheres")]
    pub radius: Option<f32>,

    /// Structure to build (repeatable; see `raylab accels`) [default: bvh].
    #[arg(long, value_name = "NAME")]
    pub accel: Vec<String>,

    /// Parameter of the structures that have it, `KEY=VALUE` (repeatable; see `raylab accels`).
    #[arg(long = "accel-param", value_name = "KEY=VALUE")]
    pub accel_param: Vec<String>,

    /// The query: closest hit, or any hit (early exit).
    #[arg(long, value_enum, default_value_t = QueryArg::Closest, conflicts_with = "write_rays")]
    pub query: QueryArg,

    /// Worker threads; 0 = one per core.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub threads: usize,

    /// Timed passes over all the rays, after the warm-up; the median is reported with min and max.
    #[arg(long, value_name = "N", default_value_t = 5, conflicts_with = "write_rays")]
    pub runs: usize,

    /// Hand the structures one ray at a time, instead of 16 consecutive rays at a time (which the BVHs trace
    /// as packets where the rays share their direction signs, as camera and shadow rays do; any-hit
    /// queries over spheres from different origins still go one by one).
    #[arg(long, conflicts_with = "write_rays")]
    pub single_rays: bool,

    /// Untimed passes before the timed ones.
    #[arg(long, value_name = "N", default_value_t = 1, conflicts_with = "write_rays")]
    pub warmup: usize,

    /// Timed builds of each structure (from the primitives in file order each time) [default: --runs].
    #[arg(long, value_name = "N", conflicts_with = "write_rays")]
    pub builds: Option<usize>,

    /// Write the results as JSON to FILE: build_ms and Mrays_per_s ({median, min, max}) of the first
    /// structure, and every structure under "structures".
    #[arg(long, value_name = "FILE", conflicts_with = "write_rays")]
    pub json: Option<PathBuf>,

    /// Write the first structure's hits to FILE: float32 t per ray, +inf for a miss. With --query any, hit or
    /// miss is the any-hit query's and t the closest hit's (the any-hit query gives no distance).
    #[arg(long, value_name = "FILE", conflicts_with = "write_rays")]
    pub hits: Option<PathBuf>,

    /// Write a standard ray set of the scene to FILE instead of tracing (see --kind).
    #[arg(long, value_name = "FILE")]
    pub write_rays: Option<PathBuf>,

    /// The set --write-rays writes: primary (one per pixel centre), shadow (from the primary hits towards the
    /// light, tmax its distance) or diffuse (from the primary hits, uniform directions); a mesh is seen by the
    /// kit's camera (640x480, 40 degrees, framing its box), a scene by its own camera.
    #[arg(long, value_enum, requires = "write_rays")]
    pub kind: Option<KindArg>,

    /// Image width of the ray set [default: 640 for a mesh, the scene's width].
    #[arg(long, value_name = "W", requires = "write_rays")]
    pub width: Option<u32>,

    /// Image height of the ray set [default: 480 for a mesh, the scene's height].
    #[arg(long, value_name = "H", requires = "write_rays")]
    pub height: Option<u32>,

    /// Seed of the diffuse directions [default: 1].
    #[arg(long, value_name = "S", requires = "write_rays")]
    pub seed: Option<u64>,

    /// Set a scene-file parameter (`<default name=...>`), e.g. `-D spheres=true` (repeatable).
    #[arg(short = 'D', value_name = "NAME=VALUE")]
    pub define: Vec<String>,

    /// Report unsupported or unused parts of a scene file as warnings instead of errors.
    #[arg(long)]
    pub lenient: bool,

    /// Folder to look for mesh files in after the scene's own folder [default: $RAYLAB_MODELS].
    #[arg(long, value_name = "DIR")]
    pub models: Option<PathBuf>,

    /// No progress lines on stderr.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

fn usage(e: impl std::fmt::Display) -> CmdError {
    CmdError::Usage(e.to_string())
}

fn runtime(e: impl std::fmt::Display) -> CmdError {
    CmdError::Runtime(e.to_string())
}

/// A build failure: a bad parameter value is a usage error, anything else a failure.
fn accel_error(e: AccelError) -> CmdError {
    match e {
        AccelError::Params(_) | AccelError::Unknown { .. } => usage(e),
        _ => runtime(e),
    }
}

/// Everything checked from the options alone, before any file is read.
struct Plan {
    accels: Vec<(String, AccelParams)>,
    threads: usize,
    config: KernelConfig,
}

/// The structures and their parameters: each `--accel-param` goes to the structures that have its key, and a
/// key that none of them has is refused.
fn plan_accels(args: &TraceArgs) -> Result<Vec<(String, AccelParams)>, CmdError> {
    let names: Vec<String> = if args.accel.is_empty() { vec!["bvh".into()] } else { args.accel.clone() };
    // Malformed items (not KEY=VALUE) are refused whichever structure they were meant for.
    AccelParams::parse(&args.accel_param).map_err(usage)?;
    let mut used = vec![false; args.accel_param.len()];
    let mut out = Vec::new();
    for name in &names {
        let Some(specs) = accel::params_of(name) else {
            return Err(usage(format!("unknown acceleration structure '{name}' (valid: {})", accel::NAMES.join(", "))));
        };
        let mine: Vec<&String> = args
            .accel_param
            .iter()
            .enumerate()
            .filter(|(_, p)| specs.iter().any(|s| p.split_once('=').is_some_and(|(k, _)| k.trim() == s.key)))
            .map(|(i, p)| {
                used[i] = true;
                p
            })
            .collect();
        out.push((name.clone(), AccelParams::parse(&mine).map_err(usage)?));
    }
    if let Some(i) = used.iter().position(|u| !u) {
        return Err(usage(format!(
            "--accel-param {}: no structure of this run ({}) has that key",
            quote(&args.accel_param[i]),
            names.join(", ")
        )));
    }
    Ok(out)
}

fn plan(args: &TraceArgs) -> Result<Plan, CmdError> {
    let accels = plan_accels(args)?;
    if args.threads > 1024 {
        return Err(usage(format!("--threads must be between 0 and 1024, got {}", args.threads)));
    }
    let builds = args.builds.unwrap_or(args.runs);
    for (name, v, lo, hi) in
        [("--runs", args.runs, 1, 1000), ("--warmup", args.warmup, 0, 100), ("--builds", builds, 1, 1000)]
    {
        if !(lo..=hi).contains(&v) {
            return Err(usage(format!("{name} must be between {lo} and {hi}, got {v}")));
        }
    }
    if let Some(r) = args.radius
        && !(r.is_finite() && r > 0.0)
    {
        return Err(usage(format!("--radius must be a positive number, got {r}")));
    }
    if args.write_rays.is_some() && args.kind.is_none() {
        return Err(usage("--write-rays needs --kind primary, shadow or diffuse"));
    }
    for (name, v) in [("--width", args.width), ("--height", args.height)] {
        if let Some(v) = v
            && !(1..=1 << 16).contains(&v)
        {
            return Err(usage(format!("{name} must be between 1 and 65536, got {v}")));
        }
    }
    let mut outputs: Vec<(&str, &Path)> = Vec::new();
    for (option, path) in [("--json", &args.json), ("--hits", &args.hits), ("--write-rays", &args.write_rays)] {
        if let Some(p) = path {
            outputs.push((option, p.as_path()));
        }
    }
    let mut inputs = vec![args.input.as_path()];
    inputs.extend(args.rays.as_deref());
    crate::outputs::check_outputs(&outputs, &inputs).map_err(usage)?;
    let config = KernelConfig { builds, warmup: args.warmup, runs: args.runs, grouped: !args.single_rays };
    Ok(Plan { accels, threads: args.threads, config })
}

/// Loads the input as the options ask.
fn load(args: &TraceArgs) -> Result<TraceScene, CmdError> {
    let path = &args.input;
    if !path.exists() {
        return Err(runtime(format!("{} does not exist", quote(&path.to_string_lossy()))));
    }
    if MeshFormat::of_path(path).is_some() {
        if !args.define.is_empty() || args.lenient || args.models.is_some() {
            return Err(usage("-D, --lenient and --models apply to scene files, not to meshes"));
        }
        let m = load_mesh(path).map_err(runtime)?;
        return TraceScene::from_mesh(m, args.spheres, args.radius)
            .map_err(|e| runtime(format!("{}: {e}", quote(&path.to_string_lossy()))));
    }
    if args.spheres {
        return Err(usage("--spheres applies to meshes (.obj, .ply); a scene file says what its shapes are"));
    }
    let (loaded, _) = load_scene_file(path, &args.define, args.lenient, args.models.as_deref(), None, args.quiet)?;
    Ok(TraceScene::from_scene(loaded.scene, loaded.fov))
}

fn describe(s: &TraceScene, input: &Path) -> String {
    let g = &s.geometry;
    let what = match s.shapes {
        Shapes::Spheres { radius } => format!("{} spheres of radius {radius}", g.spheres.len()),
        Shapes::Triangles => format!("{} triangles", g.triangles.len()),
        Shapes::Scene if g.shapes.is_empty() => {
            format!("{} spheres and {} triangles", g.spheres.len(), g.triangles.len())
        }
        Shapes::Scene => format!(
            "{} spheres, {} triangles and {} other primitives (voxels, curve segments)",
            g.spheres.len(),
            g.triangles.len(),
            g.shapes.len()
        ),
    };
    format!("{}: {what}", input.display())
}

fn pool(threads: usize) -> Result<rayon::ThreadPool, CmdError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| runtime(format!("cannot start worker threads: {e}")))
}

/// Runs `raylab trace`.
pub fn run(args: &TraceArgs) -> Result<(), CmdError> {
    let plan = plan(args)?;
    // The ray file is read first: a bad one is refused before the scene is loaded.
    let rays = match &args.rays {
        Some(p) => Some(rayfile::read_rays(p).map_err(runtime)?),
        None => None,
    };
    let scene = load(args)?;
    match (&args.write_rays, rays) {
        (Some(out), _) => write_rays(args, &plan, scene, out),
        (None, Some(rays)) => trace(args, &plan, scene, &rays),
        (None, None) => Err(usage("give --rays FILE or --write-rays FILE")),
    }
}

/// `--write-rays`: the standard set of `--kind`, primary hits found with the first structure.
fn write_rays(args: &TraceArgs, plan: &Plan, mut scene: TraceScene, out: &Path) -> Result<(), CmdError> {
    let kind = match args.kind.expect("checked in plan") {
        KindArg::Primary => RayKind::Primary,
        KindArg::Shadow => RayKind::Shadow,
        KindArg::Diffuse => RayKind::Diffuse,
    };
    let (w, h) = (args.width.unwrap_or(scene.view.width), args.height.unwrap_or(scene.view.height));
    if u64::from(w) * u64::from(h) > MAX_RAYS {
        return Err(usage(format!("{w}x{h} rays are over the ray-file limit of {MAX_RAYS}")));
    }
    scene.set_size(w, h);
    scene.view.seed = args.seed.unwrap_or(scene.view.seed);
    let primary = scene.view.primary_rays();
    let mut note = String::new();
    let rays = if kind == RayKind::Primary {
        primary
    } else {
        let (name, params) = &plan.accels[0];
        let cfg = KernelConfig { builds: 1, warmup: 0, runs: 1, grouped: true };
        let m = pool(plan.threads)?
            .install(|| {
                let built = kernels::build_timed(&scene.geometry, name, params, 1)?;
                kernels::time_passes(&built, &primary, Query::Closest, cfg)
            })
            .map_err(accel_error)?;
        note = format!("; {:.2}% of the primary rays hit (found with {name})", 100.0 * m.hit_fraction());
        if kind == RayKind::Shadow {
            let l = scene.view.light();
            note += &format!("; light at ({}, {}, {})", l.x, l.y, l.z);
        }
        scene.view.secondary_rays(kind, &primary, &m.t, scene.view.pixels()).ok_or_else(|| {
            runtime(format!(
                "no primary ray of the {w}x{h} view hits the scene, so there is no {} ray to make",
                kind.name()
            ))
        })?
    };
    rayfile::write_rays(out, &rays).map_err(runtime)?;
    println!("wrote {} {} rays to {}{note}", rays.len(), kind.name(), out.display());
    Ok(())
}

/// One structure's results beside the first structure's.
struct Row {
    m: Measurement,
    build: Timing,
    stats: AccelStats,
    agree: Option<Agreement>,
}

/// Tracing the ray file with every structure.
fn trace(args: &TraceArgs, plan: &Plan, scene: TraceScene, rays: &[RayRecord]) -> Result<(), CmdError> {
    let rays_path = args.rays.as_deref().expect("required unless --write-rays");
    let query = match args.query {
        QueryArg::Closest => Query::Closest,
        QueryArg::Any => Query::Any,
    };
    let pool = pool(plan.threads)?;
    let threads = pool.current_num_threads();
    let mut rows: Vec<Row> = Vec::new();
    let mut hits_t: Option<Vec<f32>> = None;
    for (name, params) in &plan.accels {
        let (built, m) = pool
            .install(|| {
                let built = kernels::build_timed(&scene.geometry, name, params, plan.config.builds)?;
                let m = kernels::time_passes(&built, rays, query, plan.config)?;
                Ok((built, m))
            })
            .map_err(accel_error)?;
        if rows.is_empty() && args.hits.is_some() {
            let mut t = m.t.clone();
            if query == Query::Any {
                pool.install(|| kernels::any_hit_distances(built.accel.as_ref(), &built.geometry, rays, &mut t))
                    .map_err(runtime)?;
            }
            hits_t = Some(t);
        }
        let tol = (query == Query::Closest).then_some(1e-4);
        let agree = rows.first().map(|first| kernels::agreement(&first.m.t, &m.t, tol));
        if !args.quiet {
            let (med, _, _) = m.mrays_per_s();
            eprintln!(
                "trace: {name}: build {:.1} ms, {med:.2} Mrays/s, {:.2}% hit",
                built.build.median * 1e3,
                100.0 * m.hit_fraction()
            );
        }
        rows.push(Row { m, build: built.build, stats: built.stats, agree });
    }
    let header = format!(
        "{}; {} rays of {} ({} hit); {threads} thread(s); {} timed pass(es) after {} warm-up, {} build(s)",
        describe(&scene, &args.input),
        rays.len(),
        rays_path.display(),
        query.name(),
        plan.config.runs,
        plan.config.warmup,
        plan.config.builds.max(1)
    );
    print!("{}", table(&header, &rows));
    if let (Some(p), Some(t)) = (&args.hits, &hits_t) {
        rayfile::write_hits(p, t).map_err(runtime)?;
    }
    if let Some(p) = &args.json {
        let v = report_json(args, &scene, rays, query, threads, &rows);
        let text = serde_json::to_string_pretty(&v).map_err(runtime)? + "\n";
        raylab::atomic::write_atomic(p, text.as_bytes())
            .map_err(|e| runtime(format!("{}: cannot write: {e}", quote(&p.to_string_lossy()))))?;
    }
    let failed: Vec<String> = rows
        .iter()
        .filter_map(|r| {
            let a = r.agree?;
            (!a.passed()).then(|| {
                format!(
                    "{}: {} of {} rays differ from {}'s (first: ray {})",
                    r.m.accel,
                    a.hit_mismatches + a.t_mismatches,
                    a.rays,
                    rows[0].m.accel,
                    a.first_mismatch.unwrap_or(0)
                )
            })
        })
        .collect();
    if !failed.is_empty() {
        return Err(runtime(format!("structures disagree: {}", failed.join("; "))));
    }
    Ok(())
}

/// The results as a Markdown table under a one-line description.
fn table(header: &str, rows: &[Row]) -> String {
    let mut s = format!("{header}\n\n");
    let first = rows.first().map(|r| r.m.accel.as_str()).unwrap_or("");
    s += "| structure | build ms (min–max) | Mrays/s median | min | max | hit % | nodes/ray | tests/ray | ";
    s += &format!("agrees with {first} (hit, t) |\n");
    s += "|---|--:|--:|--:|--:|--:|--:|--:|--:|\n";
    for r in rows {
        let m = &r.m;
        let (med, min, max) = m.mrays_per_s();
        let n = m.rays.max(1) as f64;
        let agree = match r.agree {
            Some(a) => format!("{:.3}%, {:.3}%", 100.0 * a.hit_agree(), 100.0 * a.t_agree()),
            None => "—".into(),
        };
        s += &format!(
            "| {} | {:.1} ({:.1}–{:.1}) | {med:.3} | {min:.3} | {max:.3} | {:.2} | {:.1} | {:.2} | {agree} |\n",
            m.accel,
            r.build.median * 1e3,
            r.build.min * 1e3,
            r.build.max * 1e3,
            100.0 * m.hit_fraction(),
            m.counters.nodes_visited as f64 / n,
            m.counters.intersection_tests as f64 / n,
        );
    }
    s
}

fn structure_json(r: &Row) -> Value {
    let m = &r.m;
    let (med, min, max) = m.mrays_per_s();
    let ms = |t: &Timing| {
        let runs: Vec<f64> = t.runs.iter().map(|x| x * 1e3).collect();
        json!({"median": t.median * 1e3, "min": t.min * 1e3, "max": t.max * 1e3, "runs": runs})
    };
    let n = m.rays.max(1) as f64;
    json!({
        "accel": m.accel,
        "build_ms": ms(&r.build),
        "pass_ms": ms(&m.pass),
        "Mrays_per_s": {"median": med, "min": min, "max": max},
        "hits": m.hits,
        "hit_fraction": m.hit_fraction(),
        "nodes_per_ray": m.counters.nodes_visited as f64 / n,
        "tests_per_ray": m.counters.intersection_tests as f64 / n,
        "memory_bytes": r.stats.bytes,
        "nodes": r.stats.nodes,
        "agreement_with_first": r.agree,
    })
}

fn report_json(
    args: &TraceArgs,
    scene: &TraceScene,
    rays: &[RayRecord],
    query: Query,
    threads: usize,
    rows: &[Row],
) -> Value {
    let mut v = structure_json(&rows[0]);
    let obj = v.as_object_mut().expect("an object");
    obj.insert("input".into(), json!(args.input.display().to_string()));
    obj.insert("shapes".into(), json!(scene.shapes));
    obj.insert("primitives".into(), json!(scene.primitives()));
    obj.insert("rays_file".into(), json!(args.rays.as_ref().map(|p| p.display().to_string())));
    obj.insert("rays".into(), json!(rays.len()));
    obj.insert("query".into(), json!(query));
    obj.insert("threads".into(), json!(threads));
    obj.insert("runs".into(), json!(args.runs));
    obj.insert("warmup".into(), json!(args.warmup));
    obj.insert("machine".into(), json!(raylab::bench::Machine::detect()));
    obj.insert("command".into(), json!(std::env::args().collect::<Vec<_>>().join(" ")));
    obj.insert("structures".into(), Value::Array(rows.iter().map(structure_json).collect()));
    v
}
