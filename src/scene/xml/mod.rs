//! Scene files in a subset of the Mitsuba 3 XML format, loaded in Mitsuba's three stages: [`parse`] (XML to a
//! tree that remembers file, line and column), [`resolve`] (defaults and `$name`, includes, paths, ids and
//! references) and [`build`] (the [`Scene`]).
//!
//! Anything the file asks for that raylab does not do — an unknown element, plugin type or property, a texture,
//! a property that is read by nothing — is an error naming file:line:column. With `lenient` it is a warning
//! instead and the scene is built from what is understood (an unsupported shape or emitter is left out, an
//! unsupported bsdf becomes diffuse 0.5, an unsupported colour keeps its default).
//!
//! # Elements
//!
//! - `<scene version="3.0.0">`: versions 2.x and 3.x (0.x files use other names).
//! - `<default name="N" value="V"/>`: `$N` in any later attribute becomes `V`, unless `-D N=...` was given.
//!   A `-D` that names no parameter of the file is an error.
//! - `<include filename="F"/>`: the included file's `<scene>` children are spliced in place.
//! - `<path value="DIR"/>`: `DIR` (relative to the file) is searched first for files named afterwards.
//!   Files are looked for in: the `<path>` folders, the folder of the file naming them, the main scene's
//!   folder, then the extra folders of [`LoadOptions`] (`--models DIR` or `RAYLAB_MODELS`, the fetch cache).
//! - `id="X"` on any object and `<ref id="X"/>` (optionally `name="..."`) to use it elsewhere; forward
//!   references are allowed.
//!
//! Limits (each an error naming it, see [`resolve`] and [`parse`]): elements nested [`parse::MAX_DEPTH`] deep,
//! [`parse::MAX_XML_NODES`] nodes per file, includes [`resolve::MAX_INCLUDE_DEPTH`] deep and
//! [`resolve::MAX_INCLUDES`] in all, substituted values and the nodes of the whole scene bounded; references
//! must not form cycles, through elements of any kind.
//!
//! # Values
//!
//! `<float>`, `<integer>`, `<boolean>` (true/false), `<string>`, `<rgb value="r, g, b">` (or one value for all
//! three), `<spectrum value="v">` (a single value; wavelength lists are an error), `<point>` and `<vector>`
//! (`value="x, y, z"` or `x=".." y=".." z=".."`), and `<transform name="to_world">` made of `<translate>`
//! (x, y, z or value), `<rotate>` (axis x, y, z or value; angle in degrees), `<scale>` (value: one or three
//! numbers; or x, y, z), `<matrix value="16 numbers, row by row">` and `<lookat origin target up>`, applied in
//! document order. Numbers must be finite. A colour may also be given as a `<float>`.
//!
//! # Plugins and their parameters
//!
//! - `integrator`: `path` / `volpath` / `volpathmis` (`max_depth`: Mitsuba counts path vertices, raylab
//!   recursion levels, so raylab's depth is `max_depth − 1`, at least 1, and −1 (unbounded) becomes
//!   [`build::UNBOUNDED_DEPTH`]; `rr_depth` read and unused: Whitted recursion ends by itself; `hide_emitters`
//!   only false), `direct` (depth 1; `emitter_samples` → light samples; `bsdf_samples` read and unused),
//!   `moment` (unwrapped to its inner integrator). Extra: `raylab_light_samples` (integer, shadow rays per
//!   spherical area light).
//! - `sensor`: `perspective` with `fov` and `fov_axis` (x, y, diagonal, smaller, larger; default x) or
//!   `focal_length` (default 50mm on 35 mm film, as Mitsuba), `to_world` (camera at the origin looking along +z,
//!   +y up, as Mitsuba); `near_clip`, `far_clip`, `focus_distance` read and unused (a pinhole camera without
//!   clipping). Nested:
//!   - `film`: `hdrfilm` with `width`, `height` (default 768 × 576); `pixel_format`, `component_format`,
//!     `file_format` read and unused (raylab writes 8-bit PNG or PPM); `rfilter` only `box` (raylab's film).
//!   - `sampler`: `independent`, `stratified`, `multijitter`, `orthogonal`, `ldsampler`, all mapped to raylab's
//!     stratified jittered samples: `sample_count` (default 4), `seed`, `jitter`.
//! - `shape`: `sphere` (`center`, `radius`; `to_world` must scale uniformly), `obj` and `ply` (`filename`,
//!   `face_normals`, `flip_tex_coords` read and unused; without normals in the file, area-weighted vertex
//!   normals are computed as Mitsuba does), `rectangle` ([−1, 1]² at z = 0, facing +z), `cube` ([−1, 1]³); all
//!   with `to_world` and `flip_normals`, a nested or referenced `bsdf` (default diffuse 0.5) and an `area`
//!   emitter. Extras on `obj` and `ply`: `raylab_spheres` (boolean: one sphere per vertex of the file,
//!   referenced by a face or not) and `raylab_radius` (float, in the file's units, scaled with `to_world`;
//!   default: the automatic rule of [`crate::scene::vertex_spheres`]).
//! - `bsdf`: `diffuse` (`reflectance`, default 0.5); `conductor` → mirror (`specular_reflectance` × the
//!   normal-incidence Fresnel reflectance of `eta`, `k` when given; `material` only "none"); `roughconductor` →
//!   glossy with no diffuse part, specular coefficient the mean reflectance, Phong exponent 2/α² − 2 (`alpha`,
//!   or `alpha_u`/`alpha_v`, default 0.1; `distribution`, `sample_visible`); `dielectric` → glass
//!   (`int_ior`/`ext_ior` as numbers or Mitsuba's names, default bk7 in air; `specular_transmittance` tints);
//!   `plastic` and `roughplastic` → glossy (`diffuse_reflectance`, default 0.5; specular coefficient
//!   [`build::PLASTIC_SPECULAR`] × mean `specular_reflectance`; exponent [`build::PLASTIC_SHININESS`], or from
//!   `alpha` for roughplastic; `int_ior`, `ext_ior`, `nonlinear` read and unused); `twosided` unwrapped (raylab
//!   shades both sides alike). Extras on plastic and roughconductor: `raylab_specular` (float, Phong `k_s`) and
//!   `raylab_shininess` (float, Phong exponent).
//! - `emitter`: `point` (`position` or `to_world`, `intensity`), `area` inside a shape (`radiance`),
//!   `constant` (`radiance` → background colour and ambient light), `directional` (`direction` or `to_world`,
//!   `irradiance`).
//! - Scene-level extras, as properties directly inside `<scene>`: `raylab_background` (rgb), `raylab_ambient`
//!   (rgb), `raylab_accel` (string, an acceleration structure name).
//!
//! The extras are ordinary property elements, so a raylab scene stays well-formed Mitsuba XML; Mitsuba itself
//! rejects properties it does not know, so remove the `raylab_*` lines to render a raylab scene there.
//!
//! # Light, in Mitsuba's units
//!
//! raylab's Phong terms carry no 1/π (a point light of intensity I gives a diffuse surface radiance
//! ρ I cosθ / (4π d²)), while Mitsuba's diffuse BSDF is ρ/π. The loader converts so that images agree for the
//! direct light:
//! - `point` intensity I → raylab intensity 4 I;
//! - `area` on a `sphere` → an emissive sphere (raylab samples it as an area light) of emission L/π;
//! - `area` on a flat mesh (`rectangle`, a luminaire quad, ...) → the mesh keeps emission L (what the camera
//!   sees) and a point light is added at its centre, just off the surface, of raylab intensity 4 L A (the
//!   emitter's radiant intensity L A along its normal). raylab samples only spheres as area lights, so shadows
//!   are hard and the emitter has no cosine fall-off. A closed or curved emitting mesh is unsupported;
//! - `directional` irradiance E → a point light 1000 scene radii away, raylab intensity 4 E D²;
//! - `constant` radiance L → background L and ambient light L (the radiance of an unoccluded diffuse surface
//!   under a uniform sky, ρ L).

mod bsdfs;
pub mod build;
mod emitters;
pub mod parse;
pub mod props;
pub mod resolve;
mod shapes;
mod textures;

use crate::scene::{Defines, LoadError, Scene};
use std::path::{Path, PathBuf};

/// How to load a scene file.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// `-D name=value` definitions, overriding the file's `<default>`s.
    pub defines: Defines,
    /// Report unsupported or unused input as warnings and load what is understood.
    pub lenient: bool,
    /// Folders searched, after the scene's own, for files the scene names (`--models`, the fetch cache).
    pub extra_folders: Vec<PathBuf>,
    /// Bytes the scene's shapes may take beyond four times the size of the mesh files read (a file naming one
    /// mesh many times copies it each time); `None`: [`crate::settings::DEFAULT_MEMORY_LIMIT`].
    pub memory_limit: Option<u64>,
}

/// The axis a Mitsuba field of view is measured along.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FovAxis {
    /// Horizontal.
    X,
    /// Vertical.
    Y,
    /// Diagonal.
    Diagonal,
    /// The shorter side of the image.
    Smaller,
    /// The longer side of the image.
    Larger,
}

/// A field of view as a Mitsuba sensor gives it; the vertical angle raylab's camera takes depends on the image
/// size, so it is recomputed when the command line changes width or height.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FieldOfView {
    /// Angle in degrees.
    pub degrees: f32,
    /// Axis it is measured along.
    pub axis: FovAxis,
}

impl FieldOfView {
    /// The vertical field of view, in degrees, for a `width × height` image (Mitsuba's `parse_fov`).
    pub fn vertical(&self, width: u32, height: u32) -> f32 {
        let aspect = width as f32 / height.max(1) as f32;
        let half_tan = (self.degrees.to_radians() * 0.5).tan();
        let axis = match self.axis {
            FovAxis::Smaller if aspect > 1.0 => FovAxis::Y,
            FovAxis::Smaller => FovAxis::X,
            FovAxis::Larger if aspect > 1.0 => FovAxis::X,
            FovAxis::Larger => FovAxis::Y,
            a => a,
        };
        // Half-tangent of the horizontal angle, then of the vertical one.
        let tx = match axis {
            FovAxis::Y => half_tan * aspect,
            FovAxis::Diagonal => half_tan / (1.0 + 1.0 / (aspect * aspect)).sqrt(),
            _ => half_tan,
        };
        (2.0 * (tx / aspect).atan()).to_degrees()
    }
}

/// A loaded scene file.
#[derive(Clone, Debug)]
pub struct LoadedScene {
    /// The scene, with the settings the file gives.
    pub scene: Scene,
    /// What `lenient` let through, and notes (unused declarations).
    pub warnings: Vec<LoadError>,
    /// The sensor's field of view, to recompute the camera's when the image size changes.
    pub fov: Option<FieldOfView>,
    /// Mesh files read.
    pub files: Vec<PathBuf>,
}

/// Loads the scene file at `path`.
pub fn load_scene(path: &Path, options: &LoadOptions) -> Result<LoadedScene, LoadError> {
    load_scene_with_files(path, options).map(|(loaded, _)| loaded)
}

/// Loads the scene file at `path`, and says which files were read: the scene file, the files it includes and
/// the mesh files (so outputs can be checked not to overwrite any of them).
pub fn load_scene_with_files(path: &Path, options: &LoadOptions) -> Result<(LoadedScene, Vec<PathBuf>), LoadError> {
    let root = parse::parse_file(path)?;
    let resolved = resolve::resolve(root, path, &options.defines, &options.extra_folders, options.lenient)?;
    let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "scene".into());
    let loaded = build::build(&resolved, &name, options)?;
    let mut files = vec![path.to_path_buf()];
    files.extend(resolved.files.iter().cloned());
    files.extend(loaded.files.iter().cloned());
    Ok((loaded, files))
}

/// Loads scene text as if read from `path` (used by tests and the fuzzer; includes and meshes are still looked
/// for relative to `path`).
pub fn load_scene_str(text: &str, path: &Path, options: &LoadOptions) -> Result<LoadedScene, LoadError> {
    let root = parse::parse_str(text, path)?;
    let resolved = resolve::resolve(root, path, &options.defines, &options.extra_folders, options.lenient)?;
    let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "scene".into());
    build::build(&resolved, &name, options)
}
