//! Stage 3: build a [`Scene`] from the resolved tree. The mapping from Mitsuba's plugins to raylab's
//! Whitted/Phong model is documented in the parent module.

use super::props::{Obj, Props};
use super::resolve::Resolved;
use super::{FieldOfView, FovAxis, LoadedScene};
use crate::accel;
use crate::geometry::{Mesh, Sphere, Vec3};
use crate::scene::error::{LoadError, MESH_FILE_LIMIT, read_file_limited};
use crate::scene::mesh_io::{LoadedMesh, MeshFormat, parse_mesh};
use crate::scene::vertex_spheres::{auto_radius, vertex_spheres};
use crate::scene::{CameraDesc, Material, MaterialKind, MeshObject, PointLight, Scene, SphereObject};
use glam::{Mat3, Mat4, Vec3 as V3};
use std::collections::{HashMap, HashSet};
use std::path::PathBuf;

/// raylab depth used for Mitsuba's `max_depth = -1` (unbounded): a Whitted tracer only recurses through
/// mirrors and glass, so this is reached only inside facing mirrors.
pub const UNBOUNDED_DEPTH: u32 = 16;

/// Phong specular coefficient of a `plastic` per unit of its `specular_reflectance` (without `raylab_specular`).
pub const PLASTIC_SPECULAR: f32 = 0.5;

/// Phong exponent of a smooth `plastic` (without `raylab_shininess`); a rough one uses its `alpha`.
pub const PLASTIC_SHININESS: f32 = 100.0;

/// Mitsuba's default film size.
const DEFAULT_FILM: (u32, u32) = (768, 576);

/// Mitsuba's named indices of refraction (its `ior.h` table).
const IOR_TABLE: &[(&str, f32)] = &[
    ("vacuum", 1.0),
    ("helium", 1.00004),
    ("hydrogen", 1.00013),
    ("air", 1.000277),
    ("carbon dioxide", 1.00045),
    ("water", 1.3330),
    ("acetone", 1.36),
    ("ethanol", 1.361),
    ("carbon tetrachloride", 1.461),
    ("glycerol", 1.4729),
    ("benzene", 1.501),
    ("silicone oil", 1.52045),
    ("bromine", 1.661),
    ("water ice", 1.31),
    ("fused quartz", 1.458),
    ("pyrex", 1.470),
    ("acrylic glass", 1.49),
    ("polypropylene", 1.49),
    ("bk7", 1.5046),
    ("sodium chloride", 1.544),
    ("amber", 1.55),
    ("pet", 1.5750),
    ("diamond", 2.419),
];

pub(super) fn build(r: &Resolved, name: &str, lenient: bool) -> Result<LoadedScene, LoadError> {
    let referenced = r.nodes.iter().filter_map(|n| n.target).collect();
    let mut b = Builder {
        r,
        lenient,
        warnings: r.warnings.clone(),
        scene: Scene::new(name),
        materials: HashMap::new(),
        meshes: HashMap::new(),
        referenced,
        fov: None,
        film: DEFAULT_FILM,
        directional: Vec::new(),
        files: Vec::new(),
        has_sensor: false,
    };
    b.run()?;
    Ok(LoadedScene { scene: b.scene, warnings: b.warnings, fov: b.fov, files: b.files })
}

struct Builder<'r> {
    r: &'r Resolved,
    lenient: bool,
    warnings: Vec<LoadError>,
    scene: Scene,
    /// (bsdf node, emission bits) to material index, so shared bsdfs share a material.
    materials: HashMap<(Option<usize>, [u32; 3]), u32>,
    meshes: HashMap<PathBuf, LoadedMesh>,
    referenced: HashSet<usize>,
    fov: Option<FieldOfView>,
    film: (u32, u32),
    /// Directional emitters (direction of travel, irradiance), placed once the scene's bounds are known.
    directional: Vec<(Vec3, Vec3)>,
    files: Vec<PathBuf>,
    has_sensor: bool,
}

fn mean(c: Vec3) -> f32 {
    (c.x + c.y + c.z) / 3.0
}

/// Normal-incidence Fresnel reflectance of a conductor of complex index `eta + i k`.
fn conductor_f0(eta: Vec3, k: Vec3) -> Vec3 {
    let one = Vec3::ONE;
    ((eta - one) * (eta - one) + k * k) / ((eta + one) * (eta + one) + k * k)
}

/// Phong exponent with the highlight width of a Beckmann lobe of roughness `alpha` (Walter et al. 2007).
fn shininess_of_alpha(alpha: f32) -> f32 {
    (2.0 / (alpha * alpha).max(1e-6) - 2.0).clamp(1.0, 1e6)
}

impl<'r> Builder<'r> {
    fn unsupported(&mut self, e: LoadError) -> Result<(), LoadError> {
        if self.lenient {
            self.warnings.push(e);
            Ok(())
        } else {
            Err(e)
        }
    }

    fn finish(&mut self, p: &Props) -> Result<(), LoadError> {
        for e in p.leftovers() {
            self.unsupported(e)?;
        }
        Ok(())
    }

    fn node_type(&self, i: usize) -> Result<&'r str, LoadError> {
        let n = self.r.node(i);
        n.attr("type").ok_or_else(|| n.error(format!("<{}> needs a type attribute", n.tag)))
    }

    fn at_most_one(&mut self, list: Vec<Obj>, what: &str) -> Result<Option<Obj>, LoadError> {
        if list.len() > 1 {
            let e = self.r.node(list[1].at).error(format!("more than one {what}; raylab uses the first"));
            self.unsupported(e)?;
        }
        Ok(list.first().copied())
    }

    fn run(&mut self) -> Result<(), LoadError> {
        let r = self.r;
        let mut p = Props::new(r, r.root)?;
        let background = p.color("raylab_background", &mut |e| self.unsupported(e))?;
        let ambient = p.color("raylab_ambient", &mut |e| self.unsupported(e))?;
        if let Some((name, n)) = p.string("raylab_accel")? {
            if !accel::NAMES.contains(&name.as_str()) {
                return Err(
                    n.error(format!("unknown acceleration structure '{name}' (valid: {})", accel::NAMES.join(", ")))
                );
            }
            self.scene.settings.accel = name;
        }
        let integrators = p.objects("integrator");
        if let Some(o) = self.at_most_one(integrators, "<integrator>")? {
            self.integrator(o)?;
        }
        let sensors = p.objects("sensor");
        if let Some(o) = self.at_most_one(sensors, "<sensor>")? {
            self.sensor(o)?;
        }
        for o in p.objects("shape") {
            self.shape(o)?;
        }
        let mut constant = Vec3::ZERO;
        for o in p.objects("emitter") {
            if let Some(c) = self.emitter(o)? {
                constant += c;
            }
        }
        for tag in ["bsdf", "texture"] {
            for o in p.objects(tag) {
                if !self.referenced.contains(&o.node) {
                    let n = r.node(o.node);
                    self.warnings.push(n.error(format!("<{tag}> is declared but never used")));
                }
            }
        }
        self.finish(&p)?;

        self.scene.settings.background = background.unwrap_or(constant);
        self.scene.ambient = ambient.unwrap_or(constant);
        self.place_directional();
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

    // ----- integrator ---------------------------------------------------------------------------------------

    fn integrator(&mut self, o: Obj) -> Result<(), LoadError> {
        let ty = self.node_type(o.node)?;
        let mut p = Props::new(self.r, o.node)?;
        let settings = &mut self.scene.settings;
        match ty {
            // Mitsuba's `moment` integrator records statistics of its inner integrator's samples.
            "moment" => {
                let inner = p.objects("integrator");
                self.finish(&p)?;
                if let Some(i) = self.at_most_one(inner, "inner integrator")? {
                    return self.integrator(i);
                }
                return Ok(());
            }
            "path" | "volpath" | "volpathmis" => {
                let depth = p.int("max_depth")?.unwrap_or(-1);
                settings.max_depth = match depth {
                    d if d < 0 => UNBOUNDED_DEPTH,
                    d => (d - 1).clamp(1, 1000) as u32,
                };
                p.int("rr_depth")?; // Russian roulette: a Whitted tracer terminates without it.
            }
            "direct" => {
                // Mitsuba's direct integrator follows no reflection: raylab's depth 1.
                settings.max_depth = 1;
                if let Some(n) = p.int("emitter_samples")? {
                    settings.light_samples = n.clamp(1, 1 << 12) as u32;
                }
                p.int("bsdf_samples")?; // raylab samples lights only.
            }
            _ => {
                let e = self.r.node(o.node).error(format!("unsupported integrator type '{ty}'"));
                return self.unsupported(e);
            }
        }
        if p.bool("hide_emitters")? == Some(true) {
            let e = self.r.node(o.node).error("hide_emitters=true is not supported");
            self.unsupported(e)?;
        }
        if let Some(n) = p.int("raylab_light_samples")? {
            if !(1..=4096).contains(&n) {
                return Err(self.r.node(o.node).error("raylab_light_samples must be between 1 and 4096"));
            }
            self.scene.settings.light_samples = n as u32;
        }
        self.finish(&p)
    }

    // ----- sensor -------------------------------------------------------------------------------------------

    fn sensor(&mut self, o: Obj) -> Result<(), LoadError> {
        let ty = self.node_type(o.node)?;
        let node = self.r.node(o.node);
        if ty != "perspective" {
            return self.unsupported(node.error(format!("unsupported sensor type '{ty}' (only perspective)")));
        }
        let mut p = Props::new(self.r, o.node)?;
        let to_world = p.transform("to_world")?.unwrap_or(Mat4::IDENTITY);
        let fov = p.float("fov")?;
        let axis = p.string("fov_axis")?;
        let focal = p.string("focal_length")?;
        // A pinhole camera without clipping: these change nothing in raylab's image.
        for name in ["near_clip", "far_clip", "focus_distance"] {
            p.float(name)?;
        }
        let spec = match (fov, focal) {
            (Some(_), Some((_, n))) => return Err(n.error("give either fov or focal_length, not both")),
            (Some(deg), None) => {
                let axis = match axis {
                    None => FovAxis::X,
                    Some((a, n)) => match a.to_ascii_lowercase().as_str() {
                        "x" => FovAxis::X,
                        "y" => FovAxis::Y,
                        "diagonal" => FovAxis::Diagonal,
                        "smaller" => FovAxis::Smaller,
                        "larger" => FovAxis::Larger,
                        _ => return Err(n.error(format!("bad fov_axis '{a}' (x, y, diagonal, smaller, larger)"))),
                    },
                };
                if !(deg > 0.0 && deg < 180.0) {
                    return Err(node.error(format!("fov {deg} must be between 0 and 180 degrees")));
                }
                FieldOfView { degrees: deg, axis }
            }
            (None, focal) => {
                if let Some((_, n)) = axis {
                    return Err(n.error("fov_axis without fov"));
                }
                let (s, n) = focal.unwrap_or_else(|| ("50mm".into(), node));
                let f = parse_mm(&s).ok_or_else(|| n.error(format!("bad focal_length '{s}' (e.g. 50mm)")))?;
                // Mitsuba: the diagonal of 35 mm film (36 × 24 mm).
                let diag = (36f32 * 36.0 + 24.0 * 24.0).sqrt();
                FieldOfView { degrees: 2.0 * (diag / (2.0 * f)).atan().to_degrees(), axis: FovAxis::Diagonal }
            }
        };
        let films = p.objects("film");
        if let Some(f) = self.at_most_one(films, "<film>")? {
            self.film(f)?;
        }
        let samplers = p.objects("sampler");
        if let Some(s) = self.at_most_one(samplers, "<sampler>")? {
            self.sampler(s)?;
        }
        self.finish(&p)?;

        if to_world.determinant() < 0.0 {
            // raylab's camera cannot mirror the image (Mitsuba scenes sometimes flip x with a negative scale).
            self.unsupported(node.error("a mirroring sensor to_world (negative determinant) is not supported"))?;
        }
        let position = to_world.transform_point3(V3::ZERO);
        let dir = to_world.transform_vector3(V3::Z).try_normalize();
        let up = to_world.transform_vector3(V3::Y).try_normalize();
        let (Some(dir), Some(up)) = (dir, up) else {
            return Err(node.error("the sensor's to_world is degenerate"));
        };
        self.scene.camera = CameraDesc {
            position: position.into(),
            look_at: (position + dir).into(),
            up: up.into(),
            vfov_degrees: spec.vertical(self.film.0, self.film.1),
        };
        self.fov = Some(spec);
        self.has_sensor = true;
        Ok(())
    }

    fn film(&mut self, o: Obj) -> Result<(), LoadError> {
        let ty = self.node_type(o.node)?;
        let node = self.r.node(o.node);
        if ty != "hdrfilm" {
            return self.unsupported(node.error(format!("unsupported film type '{ty}' (only hdrfilm)")));
        }
        let mut p = Props::new(self.r, o.node)?;
        let mut size = |name: &str, default: u32| -> Result<u32, LoadError> {
            match p.int(name)? {
                None => Ok(default),
                Some(v) if (1..=1 << 20).contains(&v) => Ok(v as u32),
                Some(v) => Err(node.error(format!("film {name} {v} must be between 1 and 1048576"))),
            }
        };
        self.film = (size("width", DEFAULT_FILM.0)?, size("height", DEFAULT_FILM.1)?);
        // Output formats of an EXR film: raylab writes 8-bit sRGB PNG or PPM whatever they say.
        for name in ["pixel_format", "component_format", "file_format"] {
            p.string(name)?;
        }
        let filters = p.objects("rfilter");
        if let Some(f) = self.at_most_one(filters, "<rfilter>")? {
            let fty = self.node_type(f.node)?;
            let fp = Props::new(self.r, f.node)?;
            if fty != "box" {
                let e = self.r.node(f.at).error(format!(
                    "unsupported reconstruction filter '{fty}': raylab averages each pixel's samples (a box filter)"
                ));
                self.unsupported(e)?;
            } else {
                self.finish(&fp)?;
            }
        }
        self.finish(&p)
    }

    fn sampler(&mut self, o: Obj) -> Result<(), LoadError> {
        let ty = self.node_type(o.node)?;
        let node = self.r.node(o.node);
        let mut p = Props::new(self.r, o.node)?;
        if !matches!(ty, "independent" | "stratified" | "multijitter" | "orthogonal" | "ldsampler") {
            let e = node.error(format!("unsupported sampler type '{ty}'"));
            self.unsupported(e)?;
        }
        // Every sampler type becomes raylab's stratified, jittered pattern with the same count.
        if let Some(n) = p.int("sample_count")? {
            if !(1..=1 << 16).contains(&n) {
                return Err(node.error(format!("sample_count {n} must be between 1 and 65536")));
            }
            self.scene.settings.samples_per_pixel = n as u32;
        } else {
            self.scene.settings.samples_per_pixel = 4;
        }
        if let Some(s) = p.int("seed")? {
            self.scene.settings.seed = s as u64;
        }
        p.bool("jitter")?;
        self.finish(&p)
    }

    // ----- materials ----------------------------------------------------------------------------------------

    fn ior(&mut self, p: &mut Props, name: &str, default: f32) -> Result<f32, LoadError> {
        if p.tag_of(name) != Some("string")
            && let Some(v) = p.float(name)?
        {
            if v <= 0.0 {
                return Err(p.owner().error(format!("{name} must be positive")));
            }
            return Ok(v);
        }
        match p.string(name)? {
            None => Ok(default),
            Some((s, n)) => IOR_TABLE
                .iter()
                .find(|(k, _)| k.eq_ignore_ascii_case(s.trim()))
                .map(|&(_, v)| v)
                .ok_or_else(|| n.error(format!("unknown index of refraction '{s}'"))),
        }
    }

    fn conductor_reflectance(&mut self, p: &mut Props) -> Result<Vec3, LoadError> {
        let spec = p.color("specular_reflectance", &mut |e| self.unsupported(e))?.unwrap_or(Vec3::ONE);
        if let Some((m, n)) = p.string("material")?
            && m != "none"
        {
            let e = n.error(format!("conductor material '{m}' is not supported (give eta and k, or 'none')"));
            self.unsupported(e)?;
        }
        let eta = p.color("eta", &mut |e| self.unsupported(e))?;
        let k = p.color("k", &mut |e| self.unsupported(e))?;
        let f0 = match (eta, k) {
            (None, None) => Vec3::ONE,
            (eta, k) => conductor_f0(eta.unwrap_or(Vec3::ZERO), k.unwrap_or(Vec3::ONE)),
        };
        Ok(spec * f0)
    }

    fn roughness(&mut self, p: &mut Props) -> Result<f32, LoadError> {
        if let Some((d, n)) = p.string("distribution")?
            && !matches!(d.as_str(), "beckmann" | "ggx")
        {
            return Err(n.error(format!("bad distribution '{d}' (beckmann or ggx)")));
        }
        let alpha = match (p.float("alpha")?, p.float("alpha_u")?, p.float("alpha_v")?) {
            (Some(a), _, _) => a,
            (None, Some(u), Some(v)) => (u * v).sqrt(),
            (None, Some(a), None) | (None, None, Some(a)) => a,
            (None, None, None) => 0.1,
        };
        p.bool("sample_visible")?;
        if alpha <= 0.0 {
            return Err(p.owner().error("alpha must be positive"));
        }
        Ok(alpha)
    }

    /// The material of bsdf node `i`.
    fn bsdf(&mut self, i: usize, depth: u32) -> Result<Material, LoadError> {
        let ty = self.node_type(i)?;
        let node = self.r.node(i);
        if depth > 8 {
            return Err(node.error("bsdfs nested too deep"));
        }
        let mut p = Props::new(self.r, i)?;
        let shininess = p.float("raylab_shininess")?;
        let specular = p.float("raylab_specular")?;
        let m = match ty {
            "twosided" => {
                // raylab shades both sides of every surface alike, so the wrapper changes nothing.
                let inner = p.objects("bsdf");
                self.finish(&p)?;
                return match self.at_most_one(inner, "bsdf inside twosided (back side)")? {
                    Some(o) => self.bsdf(o.node, depth + 1),
                    None => Err(node.error("twosided needs a nested bsdf")),
                };
            }
            "diffuse" => {
                let c = p.color("reflectance", &mut |e| self.unsupported(e))?.unwrap_or(Vec3::splat(0.5));
                Material::diffuse(c)
            }
            "conductor" => Material::reflective(Vec3::ZERO, self.conductor_reflectance(&mut p)?),
            "roughconductor" => {
                let refl = self.conductor_reflectance(&mut p)?;
                let alpha = self.roughness(&mut p)?;
                Material::glossy(Vec3::ZERO, mean(refl), shininess_of_alpha(alpha))
            }
            "dielectric" => {
                let int = self.ior(&mut p, "int_ior", 1.5046)?;
                let ext = self.ior(&mut p, "ext_ior", 1.000277)?;
                if let Some(c) = p.color("specular_reflectance", &mut |e| self.unsupported(e))?
                    && c != Vec3::ONE
                {
                    let e = node.error("specular_reflectance other than 1 is not supported on a dielectric");
                    self.unsupported(e)?;
                }
                let tint = p.color("specular_transmittance", &mut |e| self.unsupported(e))?.unwrap_or(Vec3::ONE);
                Material::refractive(tint, int / ext)
            }
            "plastic" | "roughplastic" => {
                let diffuse = p.color("diffuse_reflectance", &mut |e| self.unsupported(e))?.unwrap_or(Vec3::splat(0.5));
                let spec = p.color("specular_reflectance", &mut |e| self.unsupported(e))?.unwrap_or(Vec3::ONE);
                // The coating's index sets how strong its highlight is in Mitsuba; raylab's Phong lobe takes a
                // fixed coefficient instead, so the indices are read (and checked) but shape nothing.
                self.ior(&mut p, "int_ior", 1.49)?;
                self.ior(&mut p, "ext_ior", 1.000277)?;
                p.bool("nonlinear")?;
                let exponent =
                    if ty == "roughplastic" { shininess_of_alpha(self.roughness(&mut p)?) } else { PLASTIC_SHININESS };
                Material::glossy(diffuse, PLASTIC_SPECULAR * mean(spec), exponent)
            }
            _ => {
                self.unsupported(node.error(format!("unsupported bsdf type '{ty}' (lenient: diffuse 0.5)")))?;
                return Ok(Material::diffuse(Vec3::splat(0.5)));
            }
        };
        self.finish(&p)?;
        let mut m = m;
        if let MaterialKind::Glossy { specular: s, shininess: e } = &mut m.kind {
            *s = specular.unwrap_or(*s);
            *e = shininess.unwrap_or(*e);
        } else if shininess.is_some() || specular.is_some() {
            let e = node.error("raylab_shininess and raylab_specular apply to plastic and roughconductor only");
            self.unsupported(e)?;
        }
        if let MaterialKind::Glossy { specular, shininess } = m.kind
            && !(specular >= 0.0 && shininess >= 0.0)
        {
            return Err(node.error("raylab_specular and raylab_shininess must not be negative"));
        }
        Ok(m)
    }

    /// The index of the material for bsdf `bsdf` (None: Mitsuba's default diffuse 0.5) emitting `emission`.
    fn material(&mut self, bsdf: Option<usize>, emission: Vec3) -> Result<u32, LoadError> {
        let key = (bsdf, emission.to_array().map(f32::to_bits));
        if let Some(&m) = self.materials.get(&key) {
            return Ok(m);
        }
        let mut m = match bsdf {
            Some(b) => self.bsdf(b, 0)?,
            None => Material::diffuse(Vec3::splat(0.5)),
        };
        m.emission = emission;
        let idx = self.scene.add_material(m);
        self.materials.insert(key, idx);
        Ok(idx)
    }

    // ----- shapes -------------------------------------------------------------------------------------------

    fn shape(&mut self, o: Obj) -> Result<(), LoadError> {
        let ty = self.node_type(o.node)?;
        let node = self.r.node(o.node);
        if !matches!(ty, "sphere" | "obj" | "ply" | "rectangle" | "cube") {
            return self.unsupported(node.error(format!("unsupported shape type '{ty}'")));
        }
        let mut p = Props::new(self.r, o.node)?;
        let to_world = p.transform("to_world")?.unwrap_or(Mat4::IDENTITY);
        if to_world.determinant().abs() < 1e-30 {
            return Err(node.error("the shape's to_world is not invertible"));
        }
        let bsdfs = p.objects("bsdf");
        let bsdf = self.at_most_one(bsdfs, "bsdf on a shape")?.map(|b| b.node);
        let emitters = p.objects("emitter");
        let emitter = self.at_most_one(emitters, "emitter on a shape")?;
        let radiance = match emitter {
            None => None,
            Some(e) => self.area_emitter(e)?,
        };
        let flip = p.bool("flip_normals")?.unwrap_or(false);

        if ty == "sphere" {
            let center = p.vec3("center", "point")?.unwrap_or(Vec3::ZERO);
            let radius = p.float("radius")?.unwrap_or(1.0);
            self.finish(&p)?;
            if radius <= 0.0 {
                return Err(node.error("sphere radius must be positive"));
            }
            let lin = Mat3::from_mat4(to_world);
            let scales = [lin.x_axis.length(), lin.y_axis.length(), lin.z_axis.length()];
            let (lo, hi) = scales.iter().fold((f32::INFINITY, 0f32), |(a, b), &s| (a.min(s), b.max(s)));
            if hi - lo > 1e-3 * hi {
                let e = node.error("a sphere's to_world must scale uniformly (lenient: using the mean scale)");
                self.unsupported(e)?;
            }
            let scale = (scales[0] + scales[1] + scales[2]) / 3.0;
            let c = to_world.transform_point3(center.into());
            // Emission of a sphere is sampled as an area light; raylab's Phong terms have no 1/π, so radiance
            // L lights a diffuse surface like Mitsuba's L does when scaled by 1/π.
            let emission = radiance.map_or(Vec3::ZERO, |l| l / std::f32::consts::PI);
            let material = self.material(bsdf, emission)?;
            let sphere = Sphere::new(c.into(), radius * scale);
            if !sphere.center.is_finite() || !sphere.radius.is_finite() {
                return Err(node.error("the sphere is not finite"));
            }
            self.scene.spheres.push(SphereObject { sphere, material });
            return Ok(());
        }

        let (mut mesh, file_vertices, as_spheres, radius) = match ty {
            "rectangle" => (rectangle(), 4, false, None),
            "cube" => (cube(), 8, false, None),
            _ => {
                let Some((filename, fnode)) = p.string("filename")? else {
                    return Err(node.error(format!("a '{ty}' shape needs a filename")));
                };
                let face_normals = p.bool("face_normals")?.unwrap_or(false);
                p.bool("flip_tex_coords")?; // raylab has no textures.
                let as_spheres = p.bool("raylab_spheres")?.unwrap_or(false);
                let radius = p.float("raylab_radius")?;
                if radius.is_some() && !as_spheres {
                    return Err(node.error("raylab_radius needs raylab_spheres=true"));
                }
                if radius.is_some_and(|r| r <= 0.0) {
                    return Err(node.error("raylab_radius must be positive"));
                }
                let format = if ty == "obj" { MeshFormat::Obj } else { MeshFormat::Ply };
                let loaded = match self.load_mesh_file(o.node, fnode, &filename, format) {
                    Ok(m) => m,
                    Err(e) if self.lenient => {
                        self.warnings.push(e);
                        self.finish(&p)?;
                        return Ok(());
                    }
                    Err(e) => return Err(e),
                };
                let mut mesh = loaded.mesh;
                if face_normals {
                    mesh.normals = None;
                } else if mesh.normals.is_none() && !as_spheres && !mesh.indices.is_empty() {
                    mesh.normals = Some(smooth_normals(&mesh));
                }
                (mesh, loaded.file_vertices, as_spheres, radius)
            }
        };
        self.finish(&p)?;
        transform_mesh(&mut mesh, to_world, flip);
        if !mesh.positions.iter().all(|v| v.is_finite()) {
            return Err(node.error("the shape's to_world moves vertices out of floating-point range"));
        }

        if as_spheres {
            if radiance.is_some() {
                let e = node.error("an area emitter on a mesh loaded as spheres is not supported");
                self.unsupported(e)?;
            }
            let points = &mesh.positions[..file_vertices];
            let radius = match radius {
                // In the file's units, scaled like the vertices.
                Some(r) => r * Mat3::from_mat4(to_world).determinant().abs().cbrt(),
                None => match auto_radius(&mesh, points) {
                    Some(rule) => rule.radius(),
                    None => return Err(node.error("cannot choose a sphere radius: give raylab_radius")),
                },
            };
            if !(radius > 0.0 && radius.is_finite()) {
                return Err(node.error(format!("the sphere radius {radius} is not a positive finite number")));
            }
            let material = self.material(bsdf, Vec3::ZERO)?;
            let spheres = vertex_spheres(points, radius);
            self.scene.spheres.extend(spheres.into_iter().map(|sphere| SphereObject { sphere, material }));
            return Ok(());
        }
        if mesh.indices.is_empty() {
            return Err(node.error("the mesh has no faces (a point cloud): load it with raylab_spheres=true"));
        }
        let emission = radiance.unwrap_or(Vec3::ZERO);
        if let Some(l) = radiance {
            match emitter_point_light(&mesh, l) {
                Some(light) => self.scene.point_lights.push(light),
                None => {
                    let e = node.error(
                        "an area emitter on a closed or strongly curved mesh cannot be approximated by a point \
                         light (only flat emitters and spheres are supported)",
                    );
                    self.unsupported(e)?;
                }
            }
        }
        let material = self.material(bsdf, emission)?;
        self.scene.meshes.push(MeshObject { mesh, material });
        Ok(())
    }

    fn load_mesh_file(
        &mut self,
        shape: usize,
        fnode: &super::resolve::Node,
        filename: &str,
        format: MeshFormat,
    ) -> Result<LoadedMesh, LoadError> {
        let Some(path) = self.r.find_file(shape, filename) else {
            let folders: Vec<String> = self.r.search_folders(shape).iter().map(|d| d.display().to_string()).collect();
            return Err(LoadError {
                location: Some(fnode.attr_location("value")),
                message: format!(
                    "mesh file '{filename}' not found (searched: {}); for the report's models run \
                     `raylab models fetch` or pass --models DIR",
                    folders.join(", ")
                ),
            });
        };
        if let Some(m) = self.meshes.get(&path) {
            return Ok(m.clone());
        }
        // The shape's type picks the reader, as in Mitsuba, whatever the extension.
        let bytes = read_file_limited(&path, MESH_FILE_LIMIT)?;
        let m = parse_mesh(&bytes, format, &path)?;
        self.files.push(path.clone());
        self.meshes.insert(path, m.clone());
        Ok(m)
    }

    // ----- emitters -----------------------------------------------------------------------------------------

    /// The radiance of an `area` emitter attached to a shape.
    fn area_emitter(&mut self, o: Obj) -> Result<Option<Vec3>, LoadError> {
        let ty = self.node_type(o.node)?;
        if ty != "area" {
            let e = self.r.node(o.at).error(format!("an emitter inside a shape must be 'area', found '{ty}'"));
            self.unsupported(e)?;
            return Ok(None);
        }
        let mut p = Props::new(self.r, o.node)?;
        let l = p.color("radiance", &mut |e| self.unsupported(e))?.unwrap_or(Vec3::ONE);
        self.finish(&p)?;
        if l.min_element() < 0.0 {
            return Err(self.r.node(o.node).error("radiance must not be negative"));
        }
        Ok(Some(l))
    }

    /// A scene-level emitter; returns the radiance of a `constant` one.
    fn emitter(&mut self, o: Obj) -> Result<Option<Vec3>, LoadError> {
        let ty = self.node_type(o.node)?;
        let node = self.r.node(o.node);
        if ty == "area" {
            if !self.referenced.contains(&o.node) {
                let e = node.error("an area emitter must be inside a shape (or referenced from one)");
                self.unsupported(e)?;
            }
            return Ok(None);
        }
        let mut p = Props::new(self.r, o.node)?;
        let result = match ty {
            "point" => {
                let to_world = p.transform("to_world")?;
                let position = p.vec3("position", "point")?;
                let position = match (to_world, position) {
                    (Some(_), Some(_)) => return Err(node.error("give either position or to_world, not both")),
                    (Some(m), None) => m.transform_point3(V3::ZERO).into(),
                    (None, p) => p.unwrap_or(Vec3::ZERO),
                };
                let i = p.color("intensity", &mut |e| self.unsupported(e))?.unwrap_or(Vec3::ONE);
                // Mitsuba's intensity I (W/sr) gives a diffuse surface radiance ρ I cosθ / (π d²); raylab's
                // I' gives ρ I' cosθ / (4π d²): the same image for I' = 4 I.
                self.scene.point_lights.push(PointLight { position, intensity: i * 4.0 });
                None
            }
            "constant" => Some(p.color("radiance", &mut |e| self.unsupported(e))?.unwrap_or(Vec3::ONE)),
            "directional" => {
                let to_world = p.transform("to_world")?;
                let dir = p.vec3("direction", "vector")?;
                let dir = match (to_world, dir) {
                    (Some(_), Some(_)) => return Err(node.error("give either direction or to_world, not both")),
                    (Some(m), None) => m.transform_vector3(V3::Z).into(),
                    (None, d) => d.unwrap_or(Vec3::Z),
                };
                let Some(dir) = dir.try_normalize() else {
                    return Err(node.error("the direction must not be zero"));
                };
                let e = p.color("irradiance", &mut |e| self.unsupported(e))?.unwrap_or(Vec3::ONE);
                self.directional.push((dir, e));
                None
            }
            _ => {
                drop(p);
                self.unsupported(node.error(format!("unsupported emitter type '{ty}'")))?;
                return Ok(None);
            }
        };
        self.finish(&p)?;
        Ok(result)
    }

    /// A directional emitter becomes a point light far away (1000 scene radii) along the opposite of its
    /// direction, bright enough to give the scene the irradiance E: raylab I' = 4 E D².
    fn place_directional(&mut self) {
        if self.directional.is_empty() {
            return;
        }
        let b = self.scene.bounds();
        let (center, radius) =
            if b.is_empty() { (Vec3::ZERO, 1.0) } else { (b.center(), (b.extent().length() * 0.5).max(1e-3)) };
        let dist = 1000.0 * radius;
        for &(dir, e) in &self.directional {
            self.scene
                .point_lights
                .push(PointLight { position: center - dir * dist, intensity: e * (4.0 * dist * dist) });
        }
    }

    /// Without a sensor, look at the scene's bounds from +z (Mitsuba's default sensor does the same).
    fn frame_scene(&mut self) {
        let b = self.scene.bounds();
        if b.is_empty() {
            return;
        }
        let vfov = 40f32;
        let radius = (b.extent().length() * 0.5).max(1e-6);
        let dist = radius / (vfov.to_radians() * 0.5).sin();
        self.scene.camera =
            CameraDesc { position: b.center() + Vec3::Z * dist, look_at: b.center(), up: Vec3::Y, vfov_degrees: vfov };
    }
}

fn parse_mm(s: &str) -> Option<f32> {
    let v: f32 = s.trim().trim_end_matches("mm").trim().parse().ok()?;
    (v > 0.0 && v.is_finite()).then_some(v)
}

/// Mitsuba's rectangle: [−1, 1]² in the z = 0 plane, facing +z.
fn rectangle() -> Mesh {
    let mut m = Mesh::default();
    let v = |x, y| Vec3::new(x, y, 0.0);
    m.push_quad(v(-1.0, -1.0), v(1.0, -1.0), v(1.0, 1.0), v(-1.0, 1.0));
    m
}

/// Mitsuba's cube: [−1, 1]³, faces pointing outwards.
fn cube() -> Mesh {
    let positions = (0..8)
        .map(|i| {
            let c = |bit: i32| if i & bit != 0 { 1.0 } else { -1.0 };
            Vec3::new(c(1), c(2), c(4))
        })
        .collect();
    let mut m = Mesh { positions, ..Default::default() };
    // Each face as a counter-clockwise quad seen from outside.
    for q in [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]] {
        m.indices.push([q[0], q[1], q[2]]);
        m.indices.push([q[0], q[2], q[3]]);
    }
    m
}

/// Area-weighted vertex normals (what Mitsuba computes for a mesh file without normals).
fn smooth_normals(mesh: &Mesh) -> Vec<Vec3> {
    let mut n = vec![Vec3::ZERO; mesh.positions.len()];
    for &[a, b, c] in &mesh.indices {
        let (pa, pb, pc) = (mesh.positions[a as usize], mesh.positions[b as usize], mesh.positions[c as usize]);
        let f = (pb - pa).cross(pc - pa);
        for i in [a, b, c] {
            n[i as usize] += f;
        }
    }
    n.into_iter().map(|v| v.normalize_or_zero()).collect()
}

/// Applies `m` to positions and (by the inverse transpose) normals; a mirroring transform or `flip` reverses
/// the winding so the geometric normal keeps facing the same side as the shading normals.
fn transform_mesh(mesh: &mut Mesh, m: Mat4, flip: bool) {
    for p in &mut mesh.positions {
        *p = m.transform_point3(V3::from(*p)).into();
    }
    let normal_m = Mat3::from_mat4(m).inverse().transpose();
    if let Some(ns) = &mut mesh.normals {
        for n in ns.iter_mut() {
            let t: Vec3 = (normal_m * V3::from(*n)).normalize_or_zero().into();
            *n = if flip { -t } else { t };
        }
    }
    if (Mat3::from_mat4(m).determinant() < 0.0) != flip {
        for t in &mut mesh.indices {
            t.swap(1, 2);
        }
    }
}

/// The point light standing in for a flat area emitter of radiance `l` on `mesh` (world space): at the
/// area-weighted centroid, nudged off the surface along its mean normal (so the emitter's own triangles do not
/// shadow it), with raylab intensity 4·L·A — the emitter's radiant intensity along its normal, L·A, in Mitsuba's
/// units, converted as for point lights. Surfaces facing the emitter are lit as Mitsuba lights them; surfaces to
/// the side get somewhat more (the point has no cosine fall-off), which roughly stands in for the indirect
/// light a Whitted tracer lacks. `None` when the mesh is not flat enough (|Σ n dA| < A / 2) for one point.
fn emitter_point_light(mesh: &Mesh, l: Vec3) -> Option<PointLight> {
    let (mut area, mut centroid, mut nsum) = (0f32, Vec3::ZERO, Vec3::ZERO);
    for i in 0..mesh.indices.len() {
        let t = mesh.triangle(i);
        let c = (t.v[1] - t.v[0]).cross(t.v[2] - t.v[0]);
        let a = 0.5 * c.length();
        area += a;
        centroid += (t.v[0] + t.v[1] + t.v[2]) * (a / 3.0);
        nsum += c * 0.5;
    }
    if area <= 0.0 || !area.is_finite() || nsum.length() < 0.5 * area {
        return None;
    }
    let normal = nsum.normalize();
    let position = centroid / area + normal * (1e-3 * area.sqrt());
    Some(PointLight { position, intensity: l * (4.0 * area) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cube_faces_point_outwards() {
        let m = cube();
        for i in 0..m.indices.len() {
            let t = m.triangle(i);
            let c = (t.v[0] + t.v[1] + t.v[2]) / 3.0;
            assert!(t.normal().dot(c) > 0.0, "triangle {i}");
        }
    }

    #[test]
    fn flat_emitter_light() {
        let l = emitter_point_light(&rectangle(), Vec3::ONE).unwrap();
        assert!((l.intensity.x - 16.0).abs() < 1e-4);
        assert!(l.position.z > 0.0 && l.position.x.abs() < 1e-6);
        assert!(emitter_point_light(&cube(), Vec3::ONE).is_none());
    }

    #[test]
    fn mitsuba_ior_default() {
        assert_eq!(IOR_TABLE.iter().find(|e| e.0 == "bk7").unwrap().1, 1.5046);
    }
}
