//! Command-line definitions.

use clap::{Args, Parser, Subcommand};
use raylab::{accel, scene::builtin};
use std::path::PathBuf;

/// raylab: a CPU ray tracer for spheres and triangles, and a laboratory for acceleration structures.
///
/// Without a command, renders the built-in default scene to render.png.
#[derive(Parser, Debug)]
#[command(name = "raylab", version, about, long_about)]
pub struct Cli {
    /// What to do (default: render).
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// Subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render a scene to an image.
    Render(Box<RenderArgs>),
    /// List the built-in scenes and their -D parameters.
    Scenes,
    /// List the acceleration structures and their --accel-param parameters.
    Accels,
    /// List the integrators and their parameters.
    Integrators,
    /// Measure every acceleration structure on the report's models, a scaling study or a built-in scene.
    Bench(Box<crate::bench_cmd::BenchArgs>),
    /// Fetch or list the report's models (bunny, armadillo, igea).
    #[command(subcommand)]
    Models(ModelsCommand),
    /// Print what a scene file (.xml) or mesh (.obj, .ply) holds: counts, bounds, materials, lights.
    Info(InfoArgs),
    /// Compare an image with a reference: Mitsuba's z-test with --variance, else the relative MSE.
    Compare(crate::compare_cmd::CompareArgs),
    /// Put the parts of a render (`render --crop` or `--part`, rendered apart) together into the whole image.
    Assemble(crate::assemble_cmd::AssembleArgs),
    /// Time structures' queries on the rays of a ray file, or write a scene's standard ray sets.
    Trace(Box<crate::trace_cmd::TraceArgs>),
}

/// `raylab models ...`.
#[derive(Subcommand, Debug)]
pub enum ModelsCommand {
    /// Download models into the cache folder ($RAYLAB_CACHE, else $XDG_CACHE_HOME/raylab/models, else
    /// ~/.cache/raylab/models), checking each file's SHA-256. $RAYLAB_MODELS_URL replaces the public addresses
    /// by <base>/<file>.
    Fetch {
        /// bunny, armadillo, igea or all.
        #[arg(default_value = "all", value_parser = ["bunny", "armadillo", "igea", "all"])]
        model: String,

        /// Seconds allowed to connect [default: $RAYLAB_CONNECT_TIMEOUT, else 10].
        #[arg(long, value_name = "SECS")]
        connect_timeout: Option<String>,

        /// Seconds the server may send nothing before the download is given up [default:
        /// $RAYLAB_IDLE_TIMEOUT, else 30].
        #[arg(long, value_name = "SECS")]
        idle_timeout: Option<String>,

        /// Seconds allowed for each model's whole download [default: $RAYLAB_FETCH_TIMEOUT, else 600].
        #[arg(long, value_name = "SECS")]
        timeout: Option<String>,
    },
    /// Show which models are present (in the cache, and in --models DIR or $RAYLAB_MODELS).
    List {
        /// A models folder to check as well [default: $RAYLAB_MODELS].
        #[arg(long, value_name = "DIR")]
        models: Option<PathBuf>,
    },
}

/// Options of `raylab info`.
#[derive(Args, Debug)]
pub struct InfoArgs {
    /// A scene file (.xml) or a mesh (.obj, .ply).
    pub file: PathBuf,

    /// Set a scene-file parameter (`<default name=...>`), e.g. `-D spp=16` (repeatable).
    #[arg(short = 'D', value_name = "NAME=VALUE")]
    pub define: Vec<String>,

    /// Report unsupported or unused parts of a scene file as warnings instead of errors.
    #[arg(long)]
    pub lenient: bool,

    /// Folder to look for mesh files in after the scene's own folder [default: $RAYLAB_MODELS].
    #[arg(long, value_name = "DIR")]
    pub models: Option<PathBuf>,
}

/// Options of `raylab render`. Unset options take the scene's own settings.
#[derive(Args, Debug, Default)]
#[command(allow_negative_numbers = true)]
pub struct RenderArgs {
    /// Scene file to render: Mitsuba-style XML (see docs/scene-files.md). Command-line options override it.
    pub scene_file: Option<PathBuf>,

    /// Built-in scene to render (see `raylab scenes`) [default: sphereflake].
    #[arg(long, value_name = "NAME")]
    pub scene: Option<String>,

    /// Set a scene parameter, e.g. `-D level=5` for the sphereflake, or a scene file's `<default>` (repeatable).
    #[arg(short = 'D', value_name = "NAME=VALUE")]
    pub define: Vec<String>,

    /// Report unsupported or unused parts of a scene file as warnings, and render what is understood.
    #[arg(long)]
    pub lenient: bool,

    /// Folder to look for mesh files in after the scene file's own folder [default: $RAYLAB_MODELS, then the
    /// `raylab models fetch` cache].
    #[arg(long, value_name = "DIR")]
    pub models: Option<PathBuf>,

    /// Image width in pixels [scene default; built-ins: 640].
    #[arg(long, value_name = "W")]
    pub width: Option<u32>,

    /// Image height in pixels [scene default; built-ins: 480].
    #[arg(long, value_name = "H")]
    pub height: Option<u32>,

    /// Render only the window of W×H pixels whose top-left pixel is (X, Y), in pixels of the whole image: the
    /// output is the window, its pixels exactly those of the whole render, so parts rendered apart (on other
    /// machines) put together make the whole image bit for bit [scene default: its film's crop; a crop of the
    /// scene file is dropped when --width or --height is given].
    #[arg(long, value_name = "X,Y,W,H")]
    pub crop: Option<String>,

    /// Render part K (counted from 0) of N: the K-th of N strips of whole rows, as evenly sized as the rows
    /// allow, a window as --crop renders it. For array jobs: `--part $TASK/N -o part$TASK.exr` on each task,
    /// then `raylab assemble part*.exr -o image.exr`.
    #[arg(long, value_name = "K/N", conflicts_with = "crop")]
    pub part: Option<String>,

    /// Anti-aliasing samples per pixel, stratified and jittered [scene default; built-ins: 2].
    #[arg(long, value_name = "N")]
    pub spp: Option<u32>,

    /// Integrator (see `raylab integrators`): phong, path, direct, depth or normals [scene default: the scene
    /// file's <integrator>; built-in scenes and scenes/*.xml: phong].
    #[arg(long, value_name = "NAME")]
    pub integrator: Option<String>,

    /// Maximum depth in the integrator's terms. phong: 1 = camera rays only, each reflection or refraction
    /// adds one [default: 5]; path: Mitsuba's max_depth, path vertices, -1 = unbounded [default: -1].
    #[arg(long, value_name = "D")]
    pub max_depth: Option<i64>,

    /// Shadow rays per spherical area light at each shading point, for soft shadows (phong) [default: 16].
    #[arg(long, value_name = "N")]
    pub light_samples: Option<u32>,

    /// Background colour as linear `R,G,B`, for phong (the physically based integrators see the scene's
    /// emitters) [scene default].
    #[arg(long, value_name = "R,G,B")]
    pub background: Option<String>,

    /// Acceleration structure (see `raylab accels`) [default: bvh].
    #[arg(long, value_name = "NAME")]
    pub accel: Option<String>,

    /// Set a parameter of the acceleration structure, `KEY=VALUE` (repeatable; see `raylab accels`).
    #[arg(long = "accel-param", value_name = "KEY=VALUE")]
    pub accel_param: Vec<String>,

    /// Worker threads; 0 = one per core [default: 0].
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,

    /// Seed of the random sequence (the image depends only on seed, scene and settings) [default: 0].
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,

    /// Output image; the extension picks the format: .png or .ppm (binary P6, both 8-bit sRGB), .exr
    /// (32-bit float linear RGB) or .pfm (float, linear). [default: render.png]
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: Option<PathBuf>,

    /// Also write each pixel's per-sample variance (second moment minus squared mean of the samples' XYZ
    /// values, back in RGB: the form of Mitsuba's reference variance images) to FILE (.exr or .pfm).
    #[arg(long, value_name = "FILE")]
    pub variance: Option<PathBuf>,

    /// Print nothing but errors (no progress bar, no summary).
    #[arg(long, short = 'q')]
    pub quiet: bool,

    /// Write the render's statistics as one JSON object to FILE.
    #[arg(long, value_name = "FILE")]
    pub stats_json: Option<PathBuf>,

    /// Largest framebuffer the render may allocate, e.g. `1GiB`, `512MiB` or a byte count [default: 1GiB].
    #[arg(long, value_name = "SIZE")]
    pub memory_limit: Option<String>,

    /// Write a traversal-cost heat map instead of the image: each pixel coloured by the nodes visited plus
    /// primitives tested for its camera ray, with a colour-scale legend.
    #[arg(long)]
    pub heatmap: bool,

    /// Top of the heat map's colour scale, to compare structures on one scale [default: the image's maximum].
    #[arg(long, value_name = "N", requires = "heatmap")]
    pub heatmap_max: Option<u64>,
}

/// Prints the built-in scenes.
pub fn print_scenes() {
    for s in builtin::BUILTIN_SCENES {
        let default = if s.name == builtin::DEFAULT_SCENE { " (default)" } else { "" };
        println!("{}{default}: {}", s.name, s.summary);
        for (name, value, help) in s.params {
            println!("    -D {name}={value}    {help}");
        }
    }
}

/// Prints the integrators.
pub fn print_integrators() {
    for i in raylab::scene::INTEGRATORS {
        println!("{}: {}", i.name, i.summary);
        for (name, value, help) in i.params {
            println!("    {name}={value}    {help}");
        }
    }
}

/// Prints the acceleration structures.
pub fn print_accels() {
    for (name, summary) in accel::NAMES.iter().zip(accel::SUMMARIES) {
        println!("{name}: {summary}");
        for p in accel::params_of(name).unwrap_or(&[]) {
            println!("    --accel-param {}={}    {}", p.key, p.default, p.help);
        }
    }
}
