//! Benchmarks of the acceleration structures: the report's Table 2 (its three models as spheres, with
//! brute force) widened to every registered structure, the same with triangles, and a scaling study.
//!
//! One file per concern: [`cases`] (what is measured: models, scaling families, built-in scenes), [`runner`]
//! (warm-up, timed builds and renders, brute force on a subset of pixels and extrapolated, every image checked
//! against brute force's), [`timing`] (median and spread), [`table`] (Markdown), [`output`] (CSV, JSON),
//! [`charts`] (SVG and PNG with plotters, and the heat map's legend) and [`machine`] (what the figures were
//! measured on). The ray-kernel laboratory (`raylab trace`, `raylab bench --kernels`) is [`rayfile`] (the ray
//! and hits files shared with other libraries), [`raysets`] (a scene's standard primary, shadow and diffuse
//! rays), [`kernels`] (structures timed on those rays alone) and [`kernel_bench`] (every structure on every
//! set). `raylab bench` is glue over this module; structures are taken from [`crate::accel::NAMES`], so a new
//! structure is benchmarked by being registered.

pub mod cases;
pub mod charts;
pub mod kernel_bench;
pub mod kernels;
pub mod machine;
pub mod output;
pub mod rayfile;
pub mod raysets;
pub mod runner;
pub mod table;
pub mod timing;

pub use cases::{
    Case, MODELS, ModelScene, Primitives, Source, Suite, builtin_case, model_cases, model_folders, model_scene,
    scaling_cases,
};
pub use machine::Machine;
pub use runner::{BenchConfig, ImageCheck, NonePixels, Row, run_case};
pub use timing::Timing;

use serde::Serialize;

/// Why a benchmark could not run.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// A model scene could not be made (file absent, loader not available).
    #[error("model '{name}' unavailable: {reason}")]
    ModelUnavailable {
        /// The model.
        name: String,
        /// Why.
        reason: String,
    },
    /// A built-in scene or its definitions were refused.
    #[error(transparent)]
    Scene(#[from] crate::scene::builtin::BuiltinError),
    /// A model's scene file or mesh did not load.
    #[error(transparent)]
    Load(#[from] crate::scene::LoadError),
    /// A `-D` definition was malformed.
    #[error(transparent)]
    Define(#[from] crate::scene::DefineError),
    /// The settings were out of range.
    #[error(transparent)]
    Settings(#[from] crate::settings::SettingsError),
    /// A structure could not be built.
    #[error(transparent)]
    Accel(#[from] crate::accel::AccelError),
    /// The worker threads could not be started.
    #[error("cannot start worker threads: {0}")]
    Threads(#[from] rayon::ThreadPoolBuildError),
    /// An output could not be encoded or written.
    #[error("{0}")]
    Output(String),
}

/// Everything a benchmark run measured, as written to JSON.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// The machine.
    pub machine: Machine,
    /// How it was run.
    pub config: BenchConfig,
    /// The command line that produced it.
    pub command: String,
    /// One row per case and structure.
    pub rows: Vec<Row>,
}
