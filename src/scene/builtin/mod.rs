//! Built-in scenes, selected with `--scene NAME` and parameterised with `-D NAME=VALUE`.

mod cornell;
mod random;
mod sphereflake;

use super::{DefineError, Defines, Scene};

/// A built-in scene: name, description, parameters and constructor.
pub struct BuiltinScene {
    /// Name for `--scene`.
    pub name: &'static str,
    /// One-line description.
    pub summary: &'static str,
    /// Parameters as (name, default, help).
    pub params: &'static [(&'static str, &'static str, &'static str)],
    /// Builds the scene from its definitions (already checked against `params`).
    build: fn(&Defines) -> Result<Scene, DefineError>,
}

/// The built-in scenes; the first is the default.
pub const BUILTIN_SCENES: &[BuiltinScene] = &[
    BuiltinScene {
        name: "sphereflake",
        summary: "Eric Haines' SPD 'balls' (1987): a fractal of mirrored spheres on a floor, three lights",
        params: sphereflake::PARAMS,
        build: sphereflake::build,
    },
    BuiltinScene {
        name: "cornell",
        summary: "a Cornell box of triangles with a mirror sphere, a glass sphere and a spherical area light",
        params: cornell::PARAMS,
        build: cornell::build,
    },
    BuiltinScene {
        name: "random",
        summary: "random spheres in a cube (-D count=N): the scaling scene",
        params: random::PARAMS,
        build: random::build,
    },
];

/// Name of the default scene.
pub const DEFAULT_SCENE: &str = "sphereflake";

/// Why a built-in scene could not be made.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum BuiltinError {
    /// No such scene.
    #[error("unknown scene '{name}' (valid: {valid})")]
    Unknown {
        /// Name given.
        name: String,
        /// Valid names.
        valid: String,
    },
    /// Bad `-D` definition.
    #[error(transparent)]
    Define(#[from] DefineError),
}

/// Builds built-in scene `name` with `defines`.
pub fn build(name: &str, defines: &Defines) -> Result<Scene, BuiltinError> {
    let Some(b) = BUILTIN_SCENES.iter().find(|b| b.name == name) else {
        let valid = BUILTIN_SCENES.iter().map(|b| b.name).collect::<Vec<_>>().join(", ");
        return Err(BuiltinError::Unknown { name: name.to_string(), valid });
    };
    let names: Vec<&str> = b.params.iter().map(|p| p.0).collect();
    defines.check_known(name, &names)?;
    Ok((b.build)(defines)?)
}
