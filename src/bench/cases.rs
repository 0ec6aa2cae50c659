//! What is benchmarked: the report's three models (as spheres or as triangles), the scaling families
//! (sphereflake levels, random spheres of growing count) and any built-in scene.

use super::BenchError;
use crate::scene::xml::{self, FieldOfView, LoadOptions};
use crate::scene::{Defines, Scene, builtin, models};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The report's models, in its order.
pub const MODELS: &[&str] = &["bunny", "armadillo", "igea"];

/// What the models are made of.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Primitives {
    /// One sphere per vertex (the report's way).
    Spheres,
    /// The mesh's triangles.
    Triangles,
}

impl Primitives {
    /// `"spheres"` or `"triangles"`.
    pub fn name(self) -> &'static str {
        match self {
            Primitives::Spheres => "spheres",
            Primitives::Triangles => "triangles",
        }
    }
}

/// A group of cases whose rows form one table (and one chart).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Suite {
    /// The report's models.
    Models(Primitives),
    /// Sphereflake levels (the first scaling family).
    ScalingSphereflake,
    /// Random spheres of growing count (the second scaling family).
    ScalingRandom,
    /// A built-in scene chosen with `--scene`.
    Scene,
}

impl Suite {
    /// Heading of the suite's table.
    pub fn title(self) -> &'static str {
        match self {
            Suite::Models(Primitives::Spheres) => "The report's models as spheres",
            Suite::Models(Primitives::Triangles) => "The report's models as triangles",
            Suite::ScalingSphereflake => "Scaling: sphereflake levels",
            Suite::ScalingRandom => "Scaling: random spheres",
            Suite::Scene => "Built-in scene",
        }
    }

    /// Short identifier for CSV and JSON.
    pub fn id(self) -> &'static str {
        match self {
            Suite::Models(Primitives::Spheres) => "models-spheres",
            Suite::Models(Primitives::Triangles) => "models-triangles",
            Suite::ScalingSphereflake => "scaling-sphereflake",
            Suite::ScalingRandom => "scaling-random",
            Suite::Scene => "scene",
        }
    }

    /// Whether the suite is one of the scaling families (plotted against N).
    pub fn is_scaling(self) -> bool {
        matches!(self, Suite::ScalingSphereflake | Suite::ScalingRandom)
    }
}

/// Where a case's scene comes from; scenes are made only when their case runs, so a scaling study never
/// holds more than one large scene at a time.
#[derive(Clone, Debug)]
pub enum Source {
    /// A model of the report.
    Model {
        /// `bunny`, `armadillo` or `igea`.
        name: String,
        /// Spheres or triangles.
        primitives: Primitives,
        /// The models folder given with `--models`, if any.
        models_dir: Option<PathBuf>,
    },
    /// A built-in scene with `-D` definitions.
    Builtin {
        /// Scene name (see [`builtin::BUILTIN_SCENES`]).
        name: String,
        /// Its `NAME=VALUE` definitions.
        defines: Vec<String>,
    },
}

/// One scene to benchmark with every structure.
#[derive(Clone, Debug)]
pub struct Case {
    /// The table it belongs to.
    pub suite: Suite,
    /// Label in the table (`bunny`, `level 3`, `N = 10^4`).
    pub label: String,
    /// Where the scene comes from.
    pub source: Source,
}

impl Case {
    /// Makes the case's scene, with the field of view of its scene file when it has one.
    pub fn scene(&self) -> Result<(Scene, Option<FieldOfView>), BenchError> {
        match &self.source {
            Source::Model { name, primitives, models_dir } => {
                let m = model_scene(name, *primitives, models_dir.as_deref())?;
                Ok((m.scene, m.fov))
            }
            Source::Builtin { name, defines } => {
                let defines = Defines::parse(defines)?;
                Ok((builtin::build(name, &defines)?, None))
            }
        }
    }
}

/// The report's scene files, embedded so that the benchmark measures the report's setups from any folder.
const SCENE_FILES: &[(&str, &str)] = &[
    ("bunny", include_str!("../../scenes/bunny.xml")),
    ("armadillo", include_str!("../../scenes/armadillo.xml")),
    ("igea", include_str!("../../scenes/igea.xml")),
];

/// The folders searched for the model files, in order: `models_dir` (`--models`) or else `RAYLAB_MODELS`, the
/// fetch cache ([`models::search_folders`]), then the data folder beside the project (`$RAYLAB_DATA/models`,
/// default `../shared/models`), where a developer's checkout has them.
pub fn model_folders(models_dir: Option<&Path>) -> Vec<PathBuf> {
    let mut folders = models::search_folders(models_dir);
    let data = std::env::var_os("RAYLAB_DATA").filter(|v| !v.is_empty()).map(PathBuf::from);
    folders.push(data.unwrap_or_else(|| PathBuf::from("../shared")).join("models"));
    folders
}

/// A loaded model scene, with the sensor's field of view to recompute the camera for another image size.
pub struct ModelScene {
    /// The scene at the report's settings.
    pub scene: Scene,
    /// The field of view as the scene file gives it.
    pub fov: Option<FieldOfView>,
}

/// The scene of one of the report's models at the report's settings (640×480, 2 samples per pixel, Phong with
/// one point light and shadows, a camera framing the model: `scenes/<name>.xml`), made of `primitives`, with
/// the model file looked for in [`model_folders`].
///
/// A model file that is in none of the folders is [`BenchError::ModelUnavailable`] (its rows are skipped);
/// a file that is there but does not load is [`BenchError::Load`].
pub fn model_scene(name: &str, primitives: Primitives, models_dir: Option<&Path>) -> Result<ModelScene, BenchError> {
    let unavailable = |reason: String| BenchError::ModelUnavailable { name: name.to_string(), reason };
    let (Some(model), Some((_, text))) = (models::find(name), SCENE_FILES.iter().find(|(n, _)| *n == name)) else {
        return Err(unavailable(format!("not one of the report's models ({})", MODELS.join(", "))));
    };
    let folders = model_folders(models_dir);
    if !folders.iter().any(|f| f.join(model.file).is_file()) {
        let looked: Vec<String> = folders.iter().map(|f| f.display().to_string()).collect();
        return Err(unavailable(format!(
            "{} is in none of {}; give --models DIR or run `raylab models fetch {name}`",
            model.file,
            looked.join(", ")
        )));
    }
    // The scene files make the mesh spheres unless `-D spheres=false`.
    let spheres = match primitives {
        Primitives::Spheres => "spheres=true",
        Primitives::Triangles => "spheres=false",
    };
    let options = LoadOptions { defines: Defines::parse(&[spheres])?, extra_folders: folders, ..Default::default() };
    let path = Path::new("scenes").join(format!("{name}.xml"));
    let loaded = xml::load_scene_str(text, &path, &options)?;
    Ok(ModelScene { scene: loaded.scene, fov: loaded.fov })
}

/// The model cases of `primitives`.
pub fn model_cases(primitives: Primitives, models_dir: Option<PathBuf>) -> Vec<Case> {
    MODELS
        .iter()
        .map(|m| Case {
            suite: Suite::Models(primitives),
            label: m.to_string(),
            source: Source::Model { name: m.to_string(), primitives, models_dir: models_dir.clone() },
        })
        .collect()
}

/// The scaling study: the sphereflake at levels 1 to 6 (10 to 597,871 spheres) and random spheres at
/// N = 10³ to 10⁶ in steps of √10; `quick` keeps the small end (levels 1 to 3, N = 100 to 3,162).
pub fn scaling_cases(quick: bool) -> Vec<Case> {
    let levels = if quick { 1..=3 } else { 1..=6 };
    let (lo, hi) = if quick { (4, 7) } else { (6, 12) }; // exponents of √10
    let flake = levels.map(|l| Case {
        suite: Suite::ScalingSphereflake,
        label: format!("level {l}"),
        source: Source::Builtin { name: "sphereflake".into(), defines: vec![format!("level={l}")] },
    });
    let random = (lo..=hi).map(|e| {
        let n = 10f64.powf(e as f64 / 2.0).round() as u64;
        Case {
            suite: Suite::ScalingRandom,
            label: format!("N = {n}"),
            source: Source::Builtin { name: "random".into(), defines: vec![format!("count={n}")] },
        }
    });
    flake.chain(random).collect()
}

/// A built-in scene as a case.
pub fn builtin_case(name: &str, defines: &[String]) -> Case {
    let label = if defines.is_empty() { name.to_string() } else { format!("{name} ({})", defines.join(", ")) };
    Case { suite: Suite::Scene, label, source: Source::Builtin { name: name.to_string(), defines: defines.to_vec() } }
}
