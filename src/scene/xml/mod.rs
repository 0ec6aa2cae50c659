//! Scene files in a subset of the Mitsuba 3 XML format, loaded in Mitsuba's three stages: [`parse`] (XML to a
//! tree that remembers file, line and column), [`resolve`] (defaults and `$name`, includes, paths, ids and
//! references) and [`build`] (the [`Scene`]).
//!
//! Anything the file asks for that raylab does not do — an unknown element, plugin type or property, a spectrum
//! file, a property that is read by nothing — is an error naming file:line:column. With `lenient` it is a warning
//! instead and the scene is built from what is understood (an unsupported shape or emitter is left out, an
//! unsupported bsdf becomes diffuse 0.5, an unsupported colour keeps its default).
//!
//! # Elements
//!
//! - `<scene version="3.0.0">`: versions 2.x and 3.x; files before 2.0.0 (Mitsuba 0.x) are upgraded in memory
//!   as Mitsuba 3 does (camelCase names to snake_case, `lookAt`, texture `uscale`/`uoffset`, ...; see
//!   [`upgrade`]), with a note.
//! - `<default name="N" value="V"/>`: `$N` in any later attribute becomes `V`, unless `-D N=...` was given.
//!   A `-D` that names no parameter of the file is an error.
//! - `<include filename="F"/>`: the included file's `<scene>` children are spliced in place.
//! - `<path value="DIR"/>`: `DIR` (relative to the file, else to a folder already searched, such as the main
//!   scene's, as Mitsuba's file resolver does) is searched first for files named afterwards.
//!   Files are looked for in: the `<path>` folders, the folder of the file naming them, the main scene's
//!   folder, then the extra folders of [`LoadOptions`] (`--models DIR` or `RAYLAB_MODELS`, the fetch cache).
//! - `id="X"` on any object and `<ref id="X"/>` (optionally `name="..."`) to use it elsewhere; forward
//!   references are allowed.
//! - `<alias id="X" as="Y"/>`: `Y` is another name for the object `X`.
//!
//! Limits (each an error naming it, see [`resolve`] and [`parse`]): elements nested [`parse::MAX_DEPTH`] deep,
//! [`parse::MAX_XML_NODES`] nodes per file, includes [`resolve::MAX_INCLUDE_DEPTH`] deep and
//! [`resolve::MAX_INCLUDES`] in all, substituted values and the nodes of the whole scene bounded; references
//! must not form cycles, through elements of any kind.
//!
//! # Values
//!
//! `<float>`, `<integer>`, `<boolean>` (true/false), `<string>`, `<rgb value="r, g, b">` (or one value for all
//! three), `<spectrum value="v">` or `value="λ1:v1, λ2:v2, ..."` (converted to RGB as Mitsuba's RGB variants
//! do: integrated against the CIE 1931 curves, times D65 for reflectances; a single-value `<spectrum>` on an
//! emitter is a flat spectrum's colour, see [`crate::scene::spectrum`]), `<point>` and `<vector>`
//! (`value="x, y, z"` or `x=".." y=".." z=".."`), and `<transform>` made of `<translate>` (x, y, z or value),
//! `<rotate>` (axis x, y, z or value; angle in degrees), `<scale>` (value: one or three numbers; or x, y, z),
//! `<matrix value="16 (or 9) numbers, row by row">` and `<lookat origin target up>` (without `up`, Mitsuba's:
//! a tangent of the view direction), applied in document order. Numbers must be finite; colours must not be
//! negative. A colour or scalar parameter may be a nested or referenced `<texture>`.
//!
//! # Plugins and their parameters
//!
//! The scene is described one plugin to one description, in Mitsuba's parameter names, defaults and units
//! ([`crate::scene::BsdfDesc`], [`crate::scene::EmitterDesc`], [`crate::scene::IntegratorDesc`]); each
//! BSDF's maths is documented in its file under [`crate::bsdf`].
//! - `integrator`: `path`, `volpath` and `volpathmis` (`max_depth` −1, `rr_depth` 5, `hide_emitters`; the
//!   two volumetric ones render participating media, `path` ignores them as Mitsuba's does), `ptracer` (the
//!   same three and `samples_per_pass`, which only splits Mitsuba's work; see
//!   [`crate::render::integrator::ptracer`]), `direct` (`emitter_samples`, `bsdf_samples`, `shading_samples`, `hide_emitters`),
//!   `moment` (its inner integrator is rendered; `--variance` gives the second moments), `depth`, `aov` (`aovs`:
//!   `name:type` entries of `albedo`, `depth`, `position`, `uv`, `geo_normal`, `sh_normal`, `dp_du`, `dp_dv`,
//!   `prim_index`, written as channels `name.X`... beside the image of the one integrator inside it, or
//!   without one the first entry as the image; see [`crate::render::render_aovs`]), and raylab's `phong` (`max_depth`, recursion levels;
//!   `light_samples`). A file without an integrator is rendered with `path`, as Mitsuba does. For a `phong`
//!   render of a path-traced scene, `max_depth` D becomes depth D − 1 (−1: [`build::UNBOUNDED_DEPTH`]); extra
//!   `raylab_light_samples` (integer, shadow rays per spherical area light).
//! - `sensor`: `perspective` with `fov` and `fov_axis` (x, y, diagonal, smaller, larger; default x) or
//!   `focal_length` (default 50mm on 35 mm film), `near_clip` (0.01), `far_clip` (10000), `to_world` (camera at
//!   the origin looking along +z, +y up; a mirroring transform mirrors the image), `focus_distance` read (a
//!   pinhole); `thinlens`, the same with `aperture_radius` (required) and `focus_distance` (default
//!   `far_clip`), its `to_world` without scale; `orthographic` with `near_clip`, `far_clip` and `to_world`
//!   (whose scale sizes the view). Nested:
//!   - `film`: `hdrfilm` with `width`, `height` (default 768 × 576), `rfilter` `box`, `tent` (`radius` 1),
//!     `gaussian` (`stddev` 0.5, Mitsuba's default), `mitchell` (`B`, `C`, 1/3 each: the names Mitsuba's code
//!     reads), `catmullrom` or `lanczos` (`lobes` 3); `crop_offset_x`, `crop_offset_y`, `crop_width`,
//!     `crop_height` (a window of the image: [`crate::settings::Crop`]); `pixel_format`, `component_format`,
//!     `file_format`, `banner`, `sample_border` read (the output file's extension picks the format).
//!   - `sampler`: `independent`, `stratified`, `multijitter`, `ldsampler`, `orthogonal` (`strength` 2 only)
//!     (`sample_count` default 4, rounded up as Mitsuba does: to a square for the stratified ones, to a square
//!     of a power of two for `ldsampler`, of a prime for `orthogonal`; `seed`).
//!
//!   A `film`, `sampler` or `rfilter` may also be declared at the scene's top level with an id and
//!   referenced from the sensor.
//! - `shape`: `sphere` (`center`, `radius`; `to_world` must scale uniformly, and its rotation turns the
//!   texture coordinates and tangent as in Mitsuba; a non-uniform scale is an error, or when lenient a warning
//!   and Mitsuba's sphere: the radius of the local x axis, texture coordinates through the full inverse;
//!   a mirroring `to_world` mirrors the texture but, unlike Mitsuba, does not turn the normals inward),
//!   `obj`, `ply` and `serialized`
//!   (`filename`, `face_normals`; `flip_tex_coords` for OBJ and PLY (default true for OBJ, false for PLY, as
//!   Mitsuba); `shape_index` for serialized (default 0), read through the file's dictionary of mesh offsets;
//!   without normals in the file, angle-weighted vertex normals are computed as Mitsuba does), `rectangle`
//!   ([−1, 1]² at z = 0, facing +z), `cube` ([−1, 1]³), `disk` (unit disk at z = 0, facing +z) and `cylinder`
//!   (`p0` (0, 0, 0), `p1` (0, 0, 1), `radius` 1; open ends, facing out), both tessellated (see
//!   [`primitives`]); all with `to_world` and `flip_normals`, a nested or referenced `bsdf` (default diffuse
//!   0.5, or black on a shape with an area emitter, as Mitsuba) and an `area` emitter (`radiance`); texture
//!   coordinates as Mitsuba parameterises each shape. `sdfgrid` (`filename`: a one-channel `.vol` grid of
//!   signed distances over the unit cube; `normals` `smooth` (default) or `analytic`; `to_world`, `bsdf`; no
//!   emitter, no texture coordinates; see [`crate::geometry::SdfGrid`]). `linearcurve` (`filename`: a text
//!   file of `x y z radius` lines, blank lines between curves; `to_world` moves the points, not the radii;
//!   `bsdf`; no emitter; see [`crate::geometry::LinearCurves`]). `merge` (its shapes, built as they stand).
//!   `shapegroup` (shapes built only through instances) and `instance` (a reference to a group, `to_world`):
//!   each instance is flattened into copies of the group's shapes, counted against
//!   [`LoadOptions::memory_limit`]. Extras on `obj`, `ply` and `serialized`: `raylab_spheres` (boolean: one
//!   sphere per vertex of the file, referenced by a face or not) and `raylab_radius` (float, in the file's
//!   units, scaled with `to_world`; default: the automatic rule of [`crate::scene::vertex_spheres`]).
//! - `bsdf`: `diffuse` (`reflectance`), `conductor` and `roughconductor` (`material` — Mitsuba's named metals,
//!   default "none", a perfect mirror — or `eta` and `k`; `specular_reflectance`; rough: `distribution`
//!   beckmann or ggx, `alpha` or `alpha_u`/`alpha_v` (textures too), `sample_visible`), `dielectric`,
//!   `thindielectric`, `roughdielectric` (`int_ior`/`ext_ior` as numbers or Mitsuba's names, default bk7 in
//!   air; `specular_reflectance`, `specular_transmittance`), `plastic`, `roughplastic` (`diffuse_reflectance`,
//!   `specular_reflectance`, `int_ior` default polypropylene, `ext_ior`, `nonlinear`; rough: `distribution`,
//!   `alpha`, `sample_visible`), `principled` (`base_color`, `roughness`, `anisotropic`, `metallic`, `spec_trans`,
//!   `eta` or `specular`, `spec_tint`, `sheen`, `sheen_tint`, `flatness`, `clearcoat`, `clearcoat_gloss`, textures
//!   for all but `eta` and `specular`; the three sampling rates), `principledthin` (`base_color`, `roughness`,
//!   `anisotropic`, `spec_trans`, `diff_trans`, `eta`, `spec_tint`, `sheen`, `sheen_tint`, `flatness`, textures for
//!   all; the four sampling rates), `twosided` (one or two nested), `mask` (`opacity`), `blendbsdf` (`weight`, two
//!   nested), `normalmap` (a `normalmap` texture, `flip_invalid_normals`, `use_shadowing_function`, one nested),
//!   `bumpmap` (one texture of any name, `scale`, `flip_invalid_normals`, `use_shadowing_function`, one nested),
//!   `null`. Extras for the Phong view on plastic, roughplastic and roughconductor: `raylab_specular`
//!   (float, Phong `k_s`) and `raylab_shininess` (float, Phong exponent).
//! - `medium`: `homogeneous` (`sigma_t` and `albedo`, a number or a colour, the albedo also a `<volume>`,
//!   `scale`, `sample_emitters`, one `phase`: `isotropic` or `hg` with `g`) and `heterogeneous` (the same,
//!   `sigma_t` also a `<volume>`): `constvolume` with `value`, or `gridvolume` with `filename` (a Mitsuba `.vol`
//!   file of 32-bit floats), `filter_type`, `wrap_mode`, `use_grid_bbox`; both with `to_world`; given to a
//!   shape as its `interior` or `exterior` (a `<ref>` or a nested `<medium name="interior">`) or to the sensor
//!   as its `medium`; see [`crate::scene::ShapeMedia`] for how rays change medium.
//! - `texture`: `bitmap` (`filename`, `filter_type`, `wrap_mode`, `raw`, `to_uv`, `format`), `checkerboard`
//!   (`color0`, `color1`, `to_uv`), `mesh_attribute` (`name`, `scale`; a PLY file's extra properties) and
//!   `rawconstant` (`value`, a float or a vector, taken as it is); see [`crate::texture`].
//! - `emitter`: `point` (`position` or `to_world`, `intensity`), `spot` (`to_world`, `intensity`,
//!   `cutoff_angle` 20, `beam_width` 3/4 of it, `texture`), `directional` (`direction` or `to_world`,
//!   `irradiance`), `constant` (`radiance`), `envmap` (`filename`, `scale`, `to_world`), `projector`
//!   (`irradiance`, a colour or a texture, `scale`, `to_world`, and `fov` with `fov_axis` or `focal_length`, the
//!   field of view applying to the texture's resolution as for a sensor's film), `area` inside a shape
//!   (`radiance`, a colour or a texture evaluated at the surface's texture coordinates, a sphere's in its
//!   rotated frame). The other emitters' colours are constants: a texture there is refused, or when lenient
//!   replaced by its mean.
//! - Scene-level extras, as properties directly inside `<scene>`: `raylab_background` (rgb, the Phong view's
//!   background), `raylab_ambient` (rgb, its ambient light), `raylab_accel` (string, an acceleration
//!   structure name).
//!
//! The extras are ordinary property elements, so a raylab scene stays well-formed Mitsuba XML; Mitsuba itself
//! rejects properties it does not know, so remove the `raylab_*` lines to render a raylab scene there.
//!
//! How the report's Phong integrator sees Mitsuba's quantities is the view of [`crate::scene::phong`].

mod bsdfs;
pub mod build;
mod emitters;
mod instances;
mod media;
pub mod parse;
pub mod primitives;
pub mod props;
pub mod resolve;
mod sensors;
mod shapes;
mod textures;
pub mod upgrade;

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
        (2.0 * (self.half_tan_x(aspect) / aspect).atan()).to_degrees()
    }

    /// The tangent of half the horizontal field of view, for an image of width over height `aspect`.
    pub fn half_tan_x(&self, aspect: f32) -> f32 {
        let half_tan = (self.degrees.to_radians() * 0.5).tan();
        let axis = match self.axis {
            FovAxis::Smaller if aspect > 1.0 => FovAxis::Y,
            FovAxis::Smaller => FovAxis::X,
            FovAxis::Larger if aspect > 1.0 => FovAxis::X,
            FovAxis::Larger => FovAxis::Y,
            a => a,
        };
        match axis {
            FovAxis::Y => half_tan * aspect,
            FovAxis::Diagonal => half_tan / (1.0 + 1.0 / (aspect * aspect)).sqrt(),
            _ => half_tan,
        }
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
