//! `raylab render`.

use crate::cli::RenderArgs;
use raylab::accel::{self, AccelParams};
use raylab::geometry::Vec3;
use raylab::image::Placement;
use raylab::render::{self, OutputFormat, RayCounters, RenderOptions, RenderStats, Sampler};
use raylab::scene::xml::{FieldOfView, LoadOptions, LoadedScene, load_scene_with_files};
use raylab::scene::{Defines, INTEGRATORS, IntegratorDesc, RenderScene, Scene, builtin, models};
use raylab::settings::{Crop, Framebuffer, Settings};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A failure of the command, with its exit status: 2 for bad options (nothing was done), 1 for a failure while
/// working.
pub enum CmdError {
    /// Bad command-line input.
    Usage(String),
    /// Failure while running.
    Runtime(String),
}

impl CmdError {
    pub fn message(&self) -> &str {
        match self {
            CmdError::Usage(m) | CmdError::Runtime(m) => m,
        }
    }
    pub fn exit_code(&self) -> u8 {
        match self {
            CmdError::Usage(_) => 2,
            CmdError::Runtime(_) => 1,
        }
    }
}

fn usage(e: impl std::fmt::Display) -> CmdError {
    CmdError::Usage(e.to_string())
}

fn failure(e: impl std::fmt::Display) -> CmdError {
    CmdError::Runtime(e.to_string())
}

/// Parses a size such as `1GiB`, `512MiB`, `64KiB`, `2GB` or a plain byte count.
fn parse_size(s: &str) -> Result<u64, CmdError> {
    let t = s.trim();
    let split = t.find(|c: char| !c.is_ascii_digit()).unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let n: u64 = num.parse().map_err(|_| usage(format!("bad memory limit '{s}': expected e.g. 1GiB or 512MiB")))?;
    let mult: u64 = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 1,
        "k" | "kb" => 1_000,
        "kib" => 1 << 10,
        "m" | "mb" => 1_000_000,
        "mib" => 1 << 20,
        "g" | "gb" => 1_000_000_000,
        "gib" => 1 << 30,
        _ => {
            return Err(usage(format!("bad memory limit '{s}': unknown unit '{unit}'")));
        }
    };
    n.checked_mul(mult).ok_or_else(|| usage(format!("memory limit '{s}' is too large")))
}

fn parse_rgb(s: &str) -> Result<Vec3, CmdError> {
    let parts: Vec<f32> = s
        .split(',')
        .map(|p| p.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| usage(format!("bad colour '{s}': expected R,G,B")))?;
    match parts[..] {
        [r, g, b] if [r, g, b].iter().all(|x| x.is_finite() && *x >= 0.0) => Ok(Vec3::new(r, g, b)),
        _ => Err(usage(format!("bad colour '{s}': expected three non-negative numbers R,G,B"))),
    }
}

/// Loads a scene file with the command line's definitions and models folder, with the files it read (the
/// scene, its includes, its meshes); problems in the file are failures (status 1), bad options usage errors
/// (status 2). Warnings go to stderr unless `quiet`.
pub fn load_scene_file(
    path: &Path,
    define: &[String],
    lenient: bool,
    models_dir: Option<&Path>,
    memory_limit: Option<u64>,
    quiet: bool,
) -> Result<(LoadedScene, Vec<PathBuf>), CmdError> {
    let defines = Defines::parse(define).map_err(usage)?;
    // A missing or unreadable scene file is an input problem (status 1), like the files the scene names and the
    // contents of any of them; bad options are status 2.
    if let Some(d) = models_dir {
        check_models_dir(d)?;
    }
    if !path.exists() {
        return Err(CmdError::Runtime(format!("scene file '{}' does not exist", path.display())));
    }
    let options = LoadOptions { defines, lenient, extra_folders: models::search_folders(models_dir), memory_limit };
    // An error tied to no file is about the command line (a -D naming no parameter of the scene): status 2.
    let (loaded, files) = load_scene_with_files(path, &options)
        .map_err(|e| if e.location.is_none() { usage(e) } else { CmdError::Runtime(e.to_string()) })?;
    if !quiet {
        for w in &loaded.warnings {
            eprintln!("raylab: warning: {w}");
        }
    }
    Ok((loaded, files))
}

/// `--models DIR` must name a folder.
pub fn check_models_dir(d: &Path) -> Result<(), CmdError> {
    match std::fs::metadata(d) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => Err(usage(format!("--models {} is not a folder", raylab::text::quote(&d.to_string_lossy())))),
        Err(_) => Err(usage(format!("--models folder {} does not exist", raylab::text::quote(&d.to_string_lossy())))),
    }
}

/// Runs a render as the options ask: the scene loaded, built, rendered and written. Everything that can be
/// checked is checked before any output is written, so a bad option leaves nothing behind: the options that need
/// no scene first, then those that need it (the files it reads, the settings, the structure's parameters).
pub fn run(args: &RenderArgs) -> Result<(), CmdError> {
    let output = args.output.clone().unwrap_or_else(|| PathBuf::from("render.png"));
    let outputs = check_options(args, &output)?;
    let defines = Defines::parse(&args.define).map_err(usage)?;
    let accel_params = AccelParams::parse(&args.accel_param).map_err(usage)?;

    let t_scene = Instant::now();
    let (mut scene, fov) = load(args, &defines, &outputs)?;
    choose_integrator(&mut scene, args)?;
    check_particle_tracer(&scene, args)?;
    apply_settings(&mut scene, args, fov)?;
    let settings = scene.settings.clone();
    let Some(specs) = accel::params_of(&settings.accel) else {
        return Err(usage(format!(
            "unknown acceleration structure '{}' (valid: {})",
            settings.accel,
            accel::NAMES.join(", ")
        )));
    };
    accel_params.check_known(&settings.accel, specs).map_err(usage)?;
    let mut stats = RenderStats {
        scene: scene.name.clone(),
        spheres: scene.spheres.len() as u64,
        triangles: scene.triangle_count() as u64,
        accel: settings.accel.clone(),
        width: settings.width,
        height: settings.height,
        crop: settings.crop.map(|c| [c.x, c.y, c.width, c.height]),
        spp: settings.samples_per_pixel,
        threads: if settings.threads == 0 { rayon::current_num_threads() } else { settings.threads },
        ..Default::default()
    };
    stats.primitives = stats.spheres + stats.triangles;
    stats.phases.scene = t_scene.elapsed().as_secs_f64();

    // Bad parameter values surface here, still before anything is written.
    let rs = RenderScene::build(scene, &settings.accel, &accel_params).map_err(usage)?;
    stats.phases.build = rs.accel_stats.build_seconds;
    stats.accel_stats.build = rs.accel_stats.clone();
    stats.integrator = rs.integrator.name().to_string();
    let heat_note = if args.heatmap {
        Some(render_heatmap(&rs, &settings, args, &output, &mut stats)?)
    } else {
        render_image(&rs, &settings, args, &output, &mut stats)?;
        None
    };
    if let Some(p) = &args.stats_json {
        let json = serde_json::to_string_pretty(&stats).map_err(failure)?;
        render::write_atomic(p, json.as_bytes())
            .map_err(|e| CmdError::Runtime(format!("cannot write '{}': {e}", p.display())))?;
    }
    if !args.quiet {
        report(&settings, &output, &stats, heat_note.as_deref());
    }
    Ok(())
}

/// The checks of the command line that need no scene: a scene file or a built-in scene, not both, and a scene
/// file named `.xml`; the outputs (none of them an input, no two the same) and their formats. Returns the
/// outputs, each with its option.
fn check_options<'a>(args: &'a RenderArgs, output: &'a Path) -> Result<Vec<(&'static str, &'a Path)>, CmdError> {
    if args.scene_file.is_some() && args.scene.is_some() {
        return Err(usage("give either a scene file or --scene NAME, not both"));
    }
    if let Some(f) = &args.scene_file
        && !f.extension().is_some_and(|e| e.eq_ignore_ascii_case("xml"))
    {
        return Err(usage(format!(
            "'{}' is not a scene file (.xml); to render a mesh, name it in a scene (see scenes/bunny.xml), \
             or look inside it with `raylab info`",
            f.display()
        )));
    }
    let mut outputs = vec![("-o", output)];
    if let Some(v) = &args.variance {
        outputs.push(("--variance", v.as_path()));
    }
    if let Some(p) = &args.stats_json {
        outputs.push(("--stats-json", p.as_path()));
    }
    let scene_inputs: Vec<&Path> = args.scene_file.iter().map(PathBuf::as_path).collect();
    crate::outputs::check_outputs(&outputs, &scene_inputs).map_err(usage)?;
    let format = OutputFormat::for_path(output).map_err(usage)?;
    if args.heatmap && matches!(format, OutputFormat::Exr | OutputFormat::Pfm) {
        return Err(usage(format!(
            "a heat map is an 8-bit image: give a .png or .ppm output, not {}",
            raylab::text::quote(&output.display().to_string())
        )));
    }
    if let Some(v) = &args.variance {
        if !matches!(OutputFormat::for_path(v).map_err(usage)?, OutputFormat::Exr | OutputFormat::Pfm) {
            return Err(usage(format!(
                "--variance {}: the variance is written as .exr or .pfm",
                raylab::text::quote(&v.display().to_string())
            )));
        }
        if args.heatmap {
            return Err(usage("--variance does not apply to --heatmap"));
        }
    }
    Ok(outputs)
}

/// The scene file, or the built-in scene the options name (the default one if neither), with the field of view
/// of a Mitsuba sensor, which the final image size turns into a vertical angle. The files a scene file read
/// are checked against the outputs as soon as they are known.
fn load(
    args: &RenderArgs,
    defines: &Defines,
    outputs: &[(&str, &Path)],
) -> Result<(Scene, Option<FieldOfView>), CmdError> {
    match &args.scene_file {
        Some(f) => {
            let limit = args.memory_limit.as_deref().map(parse_size).transpose()?;
            let (loaded, files) =
                load_scene_file(f, &args.define, args.lenient, args.models.as_deref(), limit, args.quiet)?;
            let inputs: Vec<&Path> = files.iter().map(PathBuf::as_path).collect();
            crate::outputs::check_outputs(outputs, &inputs).map_err(usage)?;
            Ok((loaded.scene, loaded.fov))
        }
        None => {
            let scene_name = args.scene.as_deref().unwrap_or(builtin::DEFAULT_SCENE);
            Ok((builtin::build(scene_name, defines).map_err(usage)?, None))
        }
    }
}

/// What the particle tracer cannot do: a variance image, a camera other than a pinhole.
fn check_particle_tracer(scene: &Scene, args: &RenderArgs) -> Result<(), CmdError> {
    if !matches!(scene.integrator, IntegratorDesc::ParticleTracer { .. }) {
        return Ok(());
    }
    if args.variance.is_some() {
        return Err(usage(
            "--variance does not apply to the particle tracer (ptracer): its pixels are sums of splats, not \
             means of samples, so there is no per-sample variance",
        ));
    }
    let c = &scene.camera;
    if c.aperture_radius > 0.0 || !matches!(c.projection, raylab::scene::Projection::Perspective) {
        return Err(usage(
            "the particle tracer (ptracer) joins light paths to a pinhole camera only: use a perspective sensor \
             without an aperture, or another integrator",
        ));
    }
    Ok(())
}

/// The command line's settings over the scene's: image size and window, samples, background, structure,
/// threads, seed, memory limit; then the whole checked for the kind of image asked for, and the field of view
/// set for the final size.
fn apply_settings(scene: &mut Scene, args: &RenderArgs, fov: Option<FieldOfView>) -> Result<(), CmdError> {
    let physically_based = scene.integrator.is_physically_based();
    let integrator_name = scene.integrator.name();
    let s = &mut scene.settings;
    if args.width.is_some() || args.height.is_some() {
        s.crop = None;
    }
    if let Some(v) = args.width {
        s.width = v;
    }
    if let Some(v) = args.height {
        s.height = v;
    }
    let window = match (&args.crop, &args.part) {
        (Some(v), _) => Some(("--crop", v, Crop::parse(v))),
        (None, Some(v)) => Some(("--part", v, Crop::part(v, s.width, s.height))),
        (None, None) => None,
    };
    if let Some((option, v, parsed)) = window {
        if args.heatmap {
            return Err(usage(format!("{option} does not apply to --heatmap")));
        }
        let crop = parsed.map_err(|e| usage(format!("{option} {}: {e}", raylab::text::quote(v))))?;
        s.crop = crop.unless_whole(s.width, s.height);
    }
    if args.heatmap {
        // A heat map is of the whole image.
        s.crop = None;
    }
    if let Some(v) = args.spp {
        s.samples_per_pixel = v;
    }
    if let Some(v) = args.light_samples {
        s.light_samples = v;
    }
    if let Some(v) = &args.background {
        if physically_based {
            return Err(usage(format!(
                "--background applies to the phong integrator; with '{integrator_name}' the background is the \
                 scene's environment emitters (add a constant or envmap emitter)"
            )));
        }
        s.background = parse_rgb(v)?;
    }
    if let Some(v) = &args.accel {
        s.accel = v.clone();
    }
    if let Some(v) = args.threads {
        s.threads = v;
    }
    if let Some(v) = args.seed {
        s.seed = v;
    }
    if let Some(v) = &args.memory_limit {
        s.memory_limit = parse_size(v)?;
    }
    let framebuffer = match (args.heatmap, args.variance.is_some()) {
        (true, _) => Framebuffer::HeatMap,
        (false, true) => Framebuffer::ImageWithVariance,
        (false, false) => Framebuffer::Image,
    };
    s.validate_for(framebuffer).map_err(usage)?;
    if let Some(f) = fov {
        scene.camera.vfov_degrees = f.vertical(s.width, s.height);
    }
    Ok(())
}

/// Renders and writes the heat map of the structure's work per camera ray; returns the line that describes it.
fn render_heatmap(
    rs: &RenderScene,
    settings: &Settings,
    args: &RenderArgs,
    output: &Path,
    stats: &mut RenderStats,
) -> Result<String, CmdError> {
    let t_render = Instant::now();
    let map = render::heatmap(rs, settings).map_err(failure)?;
    stats.phases.render = t_render.elapsed().as_secs_f64();
    let t_write = Instant::now();
    let scale_max = args.heatmap_max.unwrap_or_else(|| map.max_cost()).max(1);
    let (w, h, rgb) = raylab::bench::charts::heatmap_with_legend(&map, scale_max, &settings.accel).map_err(failure)?;
    render::write_rgb8(output, w, h, &rgb).map_err(failure)?;
    stats.phases.write = t_write.elapsed().as_secs_f64();
    let camera = u64::from(settings.width) * u64::from(settings.height);
    stats.set_counters(&RayCounters { camera, traversal: map.totals, ..Default::default() });
    Ok(format!(
        "heat map   cost per camera ray (nodes visited + primitive tests): mean {:.1}, max {}, scale 0 to \
         {scale_max}; written with its legend as {w}x{h}",
        map.mean_cost(),
        map.max_cost()
    ))
}

/// Renders the image (and its variance and output variables, when asked for) and writes them.
fn render_image(
    rs: &RenderScene,
    settings: &Settings,
    args: &RenderArgs,
    output: &Path,
    stats: &mut RenderStats,
) -> Result<(), CmdError> {
    let integrator = render::integrator::create(&rs.integrator, settings);
    if !integrator.report_pattern() {
        let n = Sampler::sample_count(rs.sampler, settings.samples_per_pixel);
        if n != settings.samples_per_pixel && !args.quiet {
            eprintln!(
                "raylab: warning: the {:?} sampler takes a square number of samples: {} spp become {n}",
                rs.sampler, settings.samples_per_pixel
            );
        }
    }
    let options = RenderOptions {
        progress: !args.quiet && std::io::stderr().is_terminal(),
        variance: args.variance.is_some(),
        ..Default::default()
    };
    let t_render = Instant::now();
    let out = render::render(rs, settings, integrator.as_ref(), options).map_err(failure)?;
    stats.phases.render = t_render.elapsed().as_secs_f64();
    stats.spp = out.samples_per_pixel;
    stats.nonfinite_samples = out.nonfinite_samples;
    if out.nonfinite_samples > 0 && !args.quiet {
        eprintln!(
            "raylab: warning: {} samples were not finite (NaN or infinite) and were dropped",
            out.nonfinite_samples
        );
    }
    // The output variables, from the same camera samples (.exr files hold them beside the image).
    let exr = output.extension().is_some_and(|e| e.eq_ignore_ascii_case("exr"));
    let aovs = if !rs.aovs.is_empty() && exr {
        let t_aovs = Instant::now();
        let aovs = render::render_aovs(rs, settings).map_err(failure)?;
        stats.phases.render += t_aovs.elapsed().as_secs_f64();
        Some(aovs)
    } else {
        None
    };
    let t_write = Instant::now();
    // A window records where it lies in the whole image (in .exr files), for `raylab assemble`.
    let placement =
        settings.crop.map(|c| Placement { x: c.x, y: c.y, full_width: settings.width, full_height: settings.height });
    if let Some(aovs) = &aovs {
        raylab::image::write_exr_channels(output, &out.image, aovs, placement).map_err(failure)?;
    } else {
        if !rs.aovs.is_empty() && !args.quiet {
            eprintln!(
                "raylab: warning: the scene's output variables (aovs) are written to .exr files only; {} holds \
                 the image alone",
                output.display()
            );
        }
        render::write_image_at(output, &out.image, placement).map_err(failure)?;
    }
    if let (Some(path), Some(var)) = (&args.variance, &out.variance) {
        render::write_image_at(path, var, placement).map_err(failure)?;
    }
    stats.phases.write = t_write.elapsed().as_secs_f64();
    stats.set_counters(&out.counters);
    Ok(())
}

/// What was written, and the render's summary.
fn report(settings: &Settings, output: &Path, stats: &RenderStats, heat_note: Option<&str>) {
    let (w, h) = settings.output_size();
    match settings.crop {
        Some(c) => println!(
            "wrote {} ({w}x{h}: the window at ({}, {}) of the {}x{} image)",
            output.display(),
            c.x,
            c.y,
            settings.width,
            settings.height
        ),
        None => println!("wrote {} ({w}x{h})", output.display()),
    }
    println!("{}", stats.summary());
    if let Some(note) = heat_note {
        println!("{note}");
    }
}

/// Applies `--integrator` and `--max-depth` to the scene. An integrator named on the command line keeps the
/// scene file's parameters when the file chose the same one, and takes Mitsuba's defaults otherwise.
fn choose_integrator(scene: &mut Scene, args: &RenderArgs) -> Result<(), CmdError> {
    if let Some(name) = &args.integrator {
        let current = scene.integrator;
        scene.integrator = match name.as_str() {
            n if n == current.name() => current,
            "phong" => IntegratorDesc::Phong,
            "path" => IntegratorDesc::DEFAULT_PATH,
            "volpath" => IntegratorDesc::VolPath { max_depth: -1, rr_depth: 5, hide_emitters: false },
            "ptracer" => IntegratorDesc::ParticleTracer { max_depth: -1, rr_depth: 5, hide_emitters: false },
            "direct" => IntegratorDesc::DEFAULT_DIRECT,
            "depth" => IntegratorDesc::Depth,
            "normals" => IntegratorDesc::Normals,
            _ => {
                let valid: Vec<&str> = INTEGRATORS.iter().map(|i| i.name).collect();
                return Err(usage(format!("unknown integrator '{name}' (valid: {})", valid.join(", "))));
            }
        };
    }
    if let Some(d) = args.max_depth {
        match &mut scene.integrator {
            IntegratorDesc::Path { max_depth, .. }
            | IntegratorDesc::VolPath { max_depth, .. }
            | IntegratorDesc::ParticleTracer { max_depth, .. } => {
                if !(-1..=i64::from(i32::MAX)).contains(&d) {
                    return Err(usage(format!("--max-depth {d}: path takes -1 (unbounded) or a depth of at least 0")));
                }
                *max_depth = d as i32;
            }
            IntegratorDesc::Phong => {
                if !(1..=1000).contains(&d) {
                    return Err(usage(format!("--max-depth {d}: phong takes a depth between 1 and 1000")));
                }
                scene.settings.max_depth = d as u32;
            }
            other => {
                return Err(usage(format!("--max-depth does not apply to the '{}' integrator", other.name())));
            }
        }
    }
    Ok(())
}
