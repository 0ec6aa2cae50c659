//! Stage 3: build a [`Scene`] from the resolved tree, one Mitsuba plugin to one description, in Mitsuba's
//! terms and units (the plugins and their parameters are listed in the parent module). This file holds the
//! driver and the integrator; sensors (with their film and sampler), BSDFs, shapes and emitters have files of
//! their own.

use super::props::{Obj, Props};
use super::resolve::Resolved;
use super::{FieldOfView, LoadedScene};
use crate::accel;
use crate::geometry::Vec3;
use crate::scene::error::LoadError;
use crate::scene::mesh_io::LoadedMesh;
use crate::scene::spectrum::{SpectrumUse, spectrum_list_to_srgb, uniform_spectrum};
use crate::scene::{
    AovChannel, AovKind, BsdfDesc, CameraDesc, EmitterDesc, FilterDesc, FloatParam, IntegratorDesc, Scene,
    SpectrumParam,
};
use crate::texture::BitmapCache;
use glam::Mat4;
use std::collections::{HashMap, HashSet};
use std::path::PathBuf;

/// The report's depth used for Mitsuba's `max_depth = -1` (unbounded) when a path-traced scene is rendered
/// with `phong`: a Whitted tracer only recurses through mirrors and glass, so this is reached only inside
/// facing mirrors.
pub const UNBOUNDED_DEPTH: u32 = 16;

/// Mitsuba's default film size.
pub(super) const DEFAULT_FILM: (u32, u32) = (768, 576);

pub(super) fn build(r: &Resolved, name: &str, options: &super::LoadOptions) -> Result<LoadedScene, LoadError> {
    let lenient = options.lenient;
    let referenced = r.nodes.iter().filter_map(|n| n.target).collect();
    let mut b = Builder {
        r,
        lenient,
        warnings: r.warnings.clone(),
        scene: Scene::new(name),
        materials: HashMap::new(),
        bsdfs: HashMap::new(),
        meshes: HashMap::new(),
        textures: HashMap::new(),
        bitmaps: BitmapCache::new(),
        referenced,
        fov: None,
        film: DEFAULT_FILM,
        files: Vec::new(),
        has_sensor: false,
        geometry_bytes: 0,
        input_bytes: 0,
        memory_limit: options.memory_limit.unwrap_or(crate::settings::DEFAULT_MEMORY_LIMIT),
        serialized: HashMap::new(),
        sdf_files: HashMap::new(),
        instance_to_world: Mat4::IDENTITY,
        instantiated: HashSet::new(),
        media: HashMap::new(),
    };
    b.run()?;
    b.check_mesh_attributes()?;
    Ok(LoadedScene { scene: b.scene, warnings: b.warnings, fov: b.fov, files: b.files })
}

/// What makes two shapes' materials the same: the bsdf node, the emitted radiance's bits with its texture, and
/// the media on the two sides.
pub(super) type MaterialKey = (Option<usize>, Option<([u32; 3], Option<u32>)>, crate::scene::ShapeMedia);

pub(super) struct Builder<'r> {
    pub(super) r: &'r Resolved,
    pub(super) lenient: bool,
    pub(super) warnings: Vec<LoadError>,
    pub(super) scene: Scene,
    /// (bsdf node, emission bits) to material index, so shared bsdfs share a material.
    pub(super) materials: HashMap<MaterialKey, u32>,
    /// Bsdf node to its description, so a bsdf used twice is read once.
    pub(super) bsdfs: HashMap<usize, BsdfDesc>,
    pub(super) meshes: HashMap<PathBuf, LoadedMesh>,
    /// Texture node to its index in the scene's textures.
    pub(super) textures: HashMap<usize, u32>,
    /// Image files read, shared between the textures that use them.
    pub(super) bitmaps: BitmapCache,
    pub(super) referenced: HashSet<usize>,
    pub(super) fov: Option<FieldOfView>,
    pub(super) film: (u32, u32),
    pub(super) files: Vec<PathBuf>,
    pub(super) has_sensor: bool,
    /// Bytes the shapes built so far take.
    geometry_bytes: u64,
    /// Bytes of the mesh files read.
    pub(super) input_bytes: u64,
    /// See [`super::LoadOptions::memory_limit`].
    memory_limit: u64,
    /// Meshes read from `.serialized` files, by file and shape index.
    pub(super) serialized: HashMap<(PathBuf, u32), LoadedMesh>,
    /// Signed distance grids read from files (values and resolution), shared by the shapes and instances
    /// that use them.
    pub(super) sdf_files: HashMap<PathBuf, (std::sync::Arc<[f32]>, [usize; 3])>,
    /// The transform of the instance whose shape group is being built (identity outside instances).
    pub(super) instance_to_world: Mat4,
    /// Shape groups some instance used.
    pub(super) instantiated: HashSet<usize>,
    /// Medium node to its index in the scene's media.
    pub(super) media: HashMap<usize, u32>,
}

impl<'r> Builder<'r> {
    /// An error, or under `--lenient` a warning.
    pub(super) fn unsupported(&mut self, e: LoadError) -> Result<(), LoadError> {
        if self.lenient {
            self.warnings.push(e);
            Ok(())
        } else {
            Err(e)
        }
    }

    /// Counts `bytes` more of shapes, refusing a scene whose shapes would take more than four times its mesh
    /// files plus the memory limit.
    pub(super) fn add_geometry(&mut self, node: &super::resolve::Node, bytes: u64) -> Result<(), LoadError> {
        self.geometry_bytes = self.geometry_bytes.saturating_add(bytes);
        let budget = self.input_bytes.saturating_mul(4).saturating_add(self.memory_limit);
        if self.geometry_bytes > budget {
            let mib = |b: u64| format!("{:.1} MiB", b as f64 / f64::from(1u32 << 20));
            return Err(node.error(format!(
                "the shapes would take {}: over 4x the mesh files ({}) plus the memory limit ({}); raise \
                 --memory-limit",
                mib(self.geometry_bytes),
                mib(self.input_bytes),
                mib(self.memory_limit)
            )));
        }
        Ok(())
    }

    /// Bytes the shapes may still take before [`Self::add_geometry`] refuses them.
    pub(super) fn geometry_budget_left(&self) -> u64 {
        self.input_bytes.saturating_mul(4).saturating_add(self.memory_limit).saturating_sub(self.geometry_bytes)
    }

    /// The file `filename` that element `owner` names (its property node `fnode`), found in the scene's search
    /// folders; the error names the folders searched and ends with `hint`.
    pub(super) fn find_named_file(
        &self,
        owner: usize,
        fnode: &super::resolve::Node,
        filename: &str,
        what: &str,
        hint: &str,
    ) -> Result<PathBuf, LoadError> {
        self.r.find_file(owner, filename).ok_or_else(|| {
            let folders: Vec<String> = self.r.search_folders(owner).iter().map(|d| d.display().to_string()).collect();
            LoadError {
                location: Some(fnode.attr_location("value")),
                message: format!(
                    "{what} file {} not found (searched: {}){hint}",
                    crate::text::quote(filename),
                    folders.join(", ")
                ),
            }
        })
    }

    /// Reports every property and object of `p` that was not read.
    pub(super) fn finish(&mut self, p: &Props) -> Result<(), LoadError> {
        for e in p.leftovers() {
            self.unsupported(e)?;
        }
        Ok(())
    }

    pub(super) fn node_type(&self, i: usize) -> Result<&'r str, LoadError> {
        let n = self.r.node(i);
        n.attr("type").ok_or_else(|| n.error(format!("<{}> needs a type attribute", n.tag)))
    }

    pub(super) fn at_most_one(&mut self, list: Vec<Obj>, what: &str) -> Result<Option<Obj>, LoadError> {
        if list.len() > 1 {
            let e = self.r.node(list[1].at).error(format!("more than one {what}; raylab uses the first"));
            self.unsupported(e)?;
        }
        Ok(list.first().copied())
    }

    fn run(&mut self) -> Result<(), LoadError> {
        let r = self.r;
        let mut p = Props::new(r, r.root)?;
        let mut colours = [None, None];
        for (c, name) in colours.iter_mut().zip(["raylab_background", "raylab_ambient"]) {
            if let Some(v) = self.spectrum(&mut p, name, SpectrumUse::Emission)? {
                *c = Some(self.constant_emission(Some(v), name, p.owner())?);
            }
        }
        let [background, ambient] = colours;
        if let Some((name, n)) = p.string("raylab_accel")? {
            if !accel::NAMES.contains(&name.as_str()) {
                return Err(n.error(format!(
                    "unknown acceleration structure {name} (valid: {})",
                    accel::NAMES.join(", "),
                    name = crate::text::quote(&name)
                )));
            }
            self.scene.settings.accel = name;
        }
        // Mitsuba's default integrator is `path`; a file that names none is rendered as Mitsuba would.
        self.scene.integrator = IntegratorDesc::DEFAULT_PATH;
        self.scene.settings.max_depth = UNBOUNDED_DEPTH;
        // Mitsuba's default film filter is the Gaussian (its default sensor has a default film).
        self.scene.filter = FilterDesc::Gaussian { stddev: 0.5 };
        let integrators = p.objects("integrator");
        if let Some(o) = self.at_most_one(integrators, "<integrator>")? {
            self.integrator(o)?;
        }
        let sensors = p.objects("sensor");
        if let Some(o) = self.at_most_one(sensors, "<sensor>")? {
            self.sensor(o)?;
        }
        let shapes = p.objects("shape");
        for &o in &shapes {
            self.shape(o)?;
        }
        self.unused_shape_groups(&shapes);
        for o in p.objects("emitter") {
            self.emitter(o)?;
        }
        // Declared at the top and referenced from a sensor (as Mitsuba's docs scenes share one sampler).
        for tag in ["film", "sampler", "rfilter"] {
            for o in p.objects(tag) {
                if !self.referenced.contains(&o.node) {
                    self.unsupported(r.node(o.node).error(format!("<{tag}> outside a sensor is used by nothing")))?;
                }
            }
        }
        for tag in ["bsdf", "texture", "medium"] {
            for o in p.objects(tag) {
                if !self.referenced.contains(&o.node) {
                    let n = r.node(o.node);
                    self.warnings.push(n.error(format!("<{tag}> is declared but never used")));
                }
            }
        }
        self.finish(&p)?;

        let constant = self
            .scene
            .emitters
            .iter()
            .map(|e| match e {
                EmitterDesc::Constant { radiance } => *radiance,
                _ => Vec3::ZERO,
            })
            .sum::<Vec3>();
        self.scene.settings.background = background.unwrap_or(constant);
        self.scene.phong_ambient = ambient;
        if !self.has_sensor {
            self.frame_scene();
        }
        self.scene.settings.width = self.film.0;
        self.scene.settings.height = self.film.1;
        if let Some(f) = &self.fov {
            self.scene.camera.vfov_degrees = f.vertical(self.film.0, self.film.1);
        }
        Ok(())
    }

    // ----- values -------------------------------------------------------------------------------------------

    /// A colour-valued property: `rgb` (one or three numbers), `spectrum` (a single value, or
    /// `wavelength:value` pairs converted as Mitsuba's RGB variants do), a `float`, or a nested or referenced
    /// texture. Negative values are errors.
    pub(super) fn spectrum(
        &mut self,
        p: &mut Props,
        name: &str,
        usage: SpectrumUse,
    ) -> Result<Option<SpectrumParam>, LoadError> {
        self.spectrum_signed(p, name, usage, false)
    }

    /// [`Builder::spectrum`], with negative channels of an `<rgb>` kept when `signed`: a conductor's `eta` and
    /// `k`, whose RGB fits of measured spectra can dip below zero (Bitterli's scenes have such values), and which
    /// Mitsuba takes as given (its Fresnel term uses their squares).
    pub(super) fn spectrum_signed(
        &mut self,
        p: &mut Props,
        name: &str,
        usage: SpectrumUse,
        signed: bool,
    ) -> Result<Option<SpectrumParam>, LoadError> {
        if let Some(o) = p.object_named(name) {
            return self.texture(o, name).map(|t| t.map(SpectrumParam::Texture));
        }
        let Some(n) = p.take_node(name) else { return Ok(None) };
        let value = |n: &super::resolve::Node| -> Result<String, LoadError> {
            n.attr("value").map(str::to_string).ok_or_else(|| n.error(format!("<{}> needs a value attribute", n.tag)))
        };
        let bad = |n: &super::resolve::Node, v: &str, what: &str| {
            n.error(format!("bad {} value {v}: {what}", n.tag, v = crate::text::quote(v)))
        };
        let c = match n.tag.as_str() {
            // A plain number is a grey value for emitters too (Mitsuba's `srgb` of (v, v, v)); only a
            // `<spectrum>` of one value is a flat spectrum.
            "float" | "integer" => {
                let v = value(n)?;
                Vec3::splat(super::props::parse_f32(&v).ok_or_else(|| bad(n, &v, "not a finite number"))?)
            }
            "rgb" => {
                let v = value(n)?;
                let xs: Vec<Option<f32>> = numbers(&v).map(super::props::parse_f32).collect();
                match xs[..] {
                    [Some(x)] => Vec3::splat(x),
                    [Some(r), Some(g), Some(b)] => Vec3::new(r, g, b),
                    _ => return Err(bad(n, &v, "expected one or three finite numbers")),
                }
            }
            "spectrum" => {
                if n.attr("filename").is_some() {
                    self.unsupported(n.error("spectra from files are not supported (lenient: the default)"))?;
                    return Ok(None);
                }
                let v = value(n)?;
                if let Some(x) = super::props::parse_f32(&v) {
                    uniform_spectrum(x, usage)
                } else {
                    let mut w = Vec::new();
                    let mut vals = Vec::new();
                    for pair in v.split(',') {
                        let Some((a, b)) = pair.split_once(':') else {
                            return Err(bad(n, &v, "expected a number or wavelength:value pairs"));
                        };
                        let (Some(a), Some(b)) = (super::props::parse_f32(a), super::props::parse_f32(b)) else {
                            return Err(bad(n, &v, "expected a number or wavelength:value pairs"));
                        };
                        if w.last().is_some_and(|&l| a <= l) {
                            return Err(bad(n, &v, "wavelengths must increase"));
                        }
                        w.push(a);
                        vals.push(b);
                    }
                    if vals.iter().any(|&x| x < 0.0) {
                        return Err(n.error(format!("{name} must not be negative", name = crate::text::quote(name))));
                    }
                    let (rgb, clamped) = spectrum_list_to_srgb(&w, &vals, usage);
                    if clamped {
                        self.warnings.push(n.error(format!(
                            "spectrum {name} is outside sRGB; clamped to {rgb}",
                            name = crate::text::quote(name)
                        )));
                    }
                    rgb
                }
            }
            _ => {
                return Err(n.error(format!(
                    "property {name} must be a colour (<rgb>, <spectrum>, <float> or a texture), found <{}>",
                    n.tag,
                    name = crate::text::quote(name)
                )));
            }
        };
        if c.min_element() < 0.0 && !(signed && n.tag == "rgb") {
            return Err(n.error(format!("{name} must not be negative, got {c}", name = crate::text::quote(name))));
        }
        Ok(Some(SpectrumParam::Constant(c)))
    }

    /// A scalar property that may be a texture (Mitsuba's `alpha`, `weight`, `opacity`). A colour given for it
    /// (`<rgb>`, `<spectrum>`) stands for the mean of its channels, as Mitsuba reads one there (a texture's
    /// `eval_1`: `(0.2, 0.6, 1)` is 0.6).
    pub(super) fn float_param(&mut self, p: &mut Props, name: &str) -> Result<Option<FloatParam>, LoadError> {
        if let Some(o) = p.object_named(name) {
            return self.texture(o, name).map(|t| t.map(FloatParam::Texture));
        }
        if matches!(p.tag_of(name), Some("rgb" | "spectrum")) {
            return Ok(match self.spectrum(p, name, SpectrumUse::Reflectance)? {
                Some(SpectrumParam::Constant(c)) => Some(FloatParam::Constant((c.x + c.y + c.z) / 3.0)),
                Some(SpectrumParam::Texture(t)) => Some(FloatParam::Texture(t)),
                None => None,
            });
        }
        Ok(p.float(name)?.map(FloatParam::Constant))
    }

    // ----- integrator ---------------------------------------------------------------------------------------

    fn integrator(&mut self, o: Obj) -> Result<(), LoadError> {
        let ty = self.node_type(o.node)?;
        let node = self.r.node(o.node);
        let mut p = Props::new(self.r, o.node)?;
        let desc = match ty {
            // Mitsuba's `moment` integrator records statistics of its inner integrator's samples; raylab
            // renders the inner one and gives the variance with `--variance`.
            "moment" => {
                let inner = p.objects("integrator");
                self.finish(&p)?;
                if let Some(i) = self.at_most_one(inner, "inner integrator")? {
                    return self.integrator(i);
                }
                return Ok(());
            }
            "phong" => {
                if let Some(d) = p.int("max_depth")? {
                    if !(1..=1000).contains(&d) {
                        return Err(node.error(format!("phong max_depth {d} must be between 1 and 1000")));
                    }
                    self.scene.settings.max_depth = d as u32;
                }
                if let Some(n) = p.int("light_samples")? {
                    if !(1..=4096).contains(&n) {
                        return Err(node.error(format!("light_samples {n} must be between 1 and 4096")));
                    }
                    self.scene.settings.light_samples = n as u32;
                }
                IntegratorDesc::Phong
            }
            "path" | "volpath" | "volpathmis" | "ptracer" => {
                let max_depth = self.max_depth(&mut p, node)?;
                let rr_depth = match p.int("rr_depth")? {
                    None => 5,
                    Some(d) if (1..=i64::from(u32::MAX)).contains(&d) => d as u32,
                    Some(d) => return Err(node.error(format!("rr_depth {d} must be positive"))),
                };
                let hide_emitters = p.bool("hide_emitters")?.unwrap_or(false);
                if ty == "path" {
                    IntegratorDesc::Path { max_depth, rr_depth, hide_emitters }
                } else if ty == "ptracer" {
                    // Passes only split Mitsuba's work; the image is the same.
                    let _ = p.int("samples_per_pass")?;
                    IntegratorDesc::ParticleTracer { max_depth, rr_depth, hide_emitters }
                } else {
                    // `volpathmis`'s spectral MIS only lowers the noise of chromatic media; the image is the same.
                    IntegratorDesc::VolPath { max_depth, rr_depth, hide_emitters }
                }
            }
            "direct" => {
                let shading = p.int("shading_samples")?;
                let count = |p: &mut Props, name: &str| -> Result<u32, LoadError> {
                    match p.int(name)?.or(shading) {
                        None => Ok(1),
                        Some(n) if (0..=1 << 16).contains(&n) => Ok(n as u32),
                        Some(n) => Err(node.error(format!("{name} {n} must be between 0 and 65536"))),
                    }
                };
                let emitter_samples = count(&mut p, "emitter_samples")?;
                let bsdf_samples = count(&mut p, "bsdf_samples")?;
                let hide_emitters = p.bool("hide_emitters")?.unwrap_or(false);
                // The report's tracer with direct light only: depth 1, the emitter samples as light samples.
                self.scene.settings.max_depth = 1;
                self.scene.settings.light_samples = emitter_samples.clamp(1, 4096);
                IntegratorDesc::Direct { emitter_samples, bsdf_samples, hide_emitters }
            }
            "depth" => IntegratorDesc::Depth,
            "aov" => {
                let spec = p.string("aovs")?;
                let inner = p.objects("integrator");
                self.finish(&p)?;
                let inner = self.at_most_one(inner, "integrator inside an aov (raylab renders one)")?;
                let mut aovs = Vec::new();
                if let Some((v, n)) = spec {
                    for item in v.split(',').map(str::trim).filter(|i| !i.is_empty()) {
                        let bad = |m: &str| n.error(format!("aovs entry {}: {m}", crate::text::quote(item)));
                        let Some((name, kind)) = item.split_once(':').map(|(a, b)| (a.trim(), b.trim())) else {
                            return Err(bad("expected name:type"));
                        };
                        match AovKind::from_name(kind) {
                            Some(kind) if !name.is_empty() => aovs.push(AovChannel { name: name.to_string(), kind }),
                            Some(_) => return Err(bad("the name is empty")),
                            None => self.unsupported(bad(
                                "unsupported type (albedo, depth, position, uv, geo_normal, sh_normal, dp_du, dp_dv, \
                                 prim_index; not duv_dx, duv_dy, shape_index)",
                            ))?,
                        }
                    }
                }
                if aovs.is_empty() && inner.is_none() {
                    return Err(node.error("an aov integrator needs an 'aovs' string or an integrator inside it"));
                }
                self.scene.aovs = aovs.clone();
                // The image is the inner integrator's; without one, the first output variable's (a depth or a
                // shading normal shown as the `depth` and `normals` integrators show them).
                if let Some(i) = inner {
                    return self.integrator(i);
                }
                match aovs[0].kind {
                    AovKind::Depth => IntegratorDesc::Depth,
                    AovKind::ShNormal => IntegratorDesc::Normals,
                    kind => IntegratorDesc::Aov(kind),
                }
            }
            _ => {
                let e = node.error(format!(
                    "unsupported integrator type {ty} (supported: path, volpath, ptracer, direct, moment, depth, aov, phong)",
                    ty = crate::text::quote(ty)
                ));
                return self.unsupported(e);
            }
        };
        if let Some(n) = p.int("raylab_light_samples")? {
            if !(1..=4096).contains(&n) {
                return Err(node.error("raylab_light_samples must be between 1 and 4096"));
            }
            self.scene.settings.light_samples = n as u32;
        }
        self.scene.integrator = desc;
        self.finish(&p)
    }

    /// Mitsuba's `max_depth` (−1 unbounded, default −1), and the report's depth for a `phong` render of the
    /// same scene: Mitsuba counts path vertices, the report recursion levels, so `max_depth − 1`, at least 1.
    fn max_depth(&mut self, p: &mut Props, node: &super::resolve::Node) -> Result<i32, LoadError> {
        let d = p.int("max_depth")?.unwrap_or(-1);
        if d < -1 || d > i64::from(i32::MAX) {
            return Err(node.error(format!("max_depth {d} must be -1 (unbounded) or at least 0")));
        }
        if d == 0 {
            self.warnings.push(node.error("max_depth 0 renders a black image (as in Mitsuba)"));
        }
        self.scene.settings.max_depth = match d {
            -1 => UNBOUNDED_DEPTH,
            d => (d - 1).clamp(1, 1000) as u32,
        };
        Ok(d as i32)
    }

    // ----- sensor -------------------------------------------------------------------------------------------

    /// Without a sensor, look at the scene's bounds from +z (Mitsuba's default sensor does the same).
    fn frame_scene(&mut self) {
        let b = self.scene.bounds();
        if b.is_empty() {
            return;
        }
        let vfov = 40f32;
        let radius = (b.extent().length() * 0.5).max(1e-6);
        let dist = radius / (vfov.to_radians() * 0.5).sin();
        self.scene.camera = CameraDesc::looking_at(b.center() + Vec3::Z * dist, b.center(), Vec3::Y, vfov);
        self.scene.settings.samples_per_pixel = 4;
    }
}

/// Numbers separated by commas or white space.
pub(super) fn numbers(s: &str) -> impl Iterator<Item = &str> {
    s.split(|c: char| c == ',' || c.is_whitespace()).filter(|t| !t.is_empty())
}
