//! `raylab info FILE`: what a scene file or a mesh holds.

use crate::cli::InfoArgs;
use crate::render_cmd::{CmdError, load_scene_file};
use raylab::geometry::Aabb;
use raylab::scene::mesh_io::{MeshFormat, load_mesh};
use raylab::scene::phong::{PhongKind, PhongView};
use raylab::scene::vertex_spheres::auto_radius;
use raylab::scene::{EmitterDesc, Projection, Scene};
use std::io::Write;
use std::time::Instant;

/// Appends a line to the output text (printed at the end in one write, whose failure, such as a closed pipe
/// after `| head`, is ignored rather than a panic as `println!` would make it).
macro_rules! out {
    ($o:expr, $($t:tt)*) => {{
        use std::fmt::Write as _;
        let _ = writeln!($o, $($t)*);
    }};
}

fn bounds(b: &Aabb) -> String {
    if b.is_empty() {
        return "empty".into();
    }
    let e = b.extent();
    format!(
        "[{:.4}, {:.4}, {:.4}] to [{:.4}, {:.4}, {:.4}] (size {:.4} x {:.4} x {:.4})",
        b.min.x, b.min.y, b.min.z, b.max.x, b.max.y, b.max.z, e.x, e.y, e.z
    )
}

fn v3(v: raylab::geometry::Vec3) -> String {
    format!("({:.4}, {:.4}, {:.4})", v.x, v.y, v.z)
}

/// Runs `raylab info`.
pub fn run(args: &InfoArgs) -> Result<(), CmdError> {
    let mut o = String::new();
    let result = info(args, &mut o);
    let _ = std::io::stdout().write_all(o.as_bytes());
    result
}

fn info(args: &InfoArgs, o: &mut String) -> Result<(), CmdError> {
    let path = &args.file;
    if !path.exists() {
        return Err(CmdError::Runtime(format!("'{}' does not exist", path.display())));
    }
    if MeshFormat::of_path(path).is_some() {
        let t = Instant::now();
        let m = load_mesh(path).map_err(|e| CmdError::Runtime(e.to_string()))?;
        let secs = t.elapsed().as_secs_f64();
        out!(o, "{}: {} mesh, loaded in {:.1} ms", path.display(), m.format, secs * 1e3);
        out!(o, "  vertices:  {} (one sphere each)", m.file_vertices);
        out!(o, "  triangles: {}", m.mesh.indices.len());
        out!(o, "  normals:   {}", if m.mesh.normals.is_some() { "per vertex" } else { "none" });
        out!(o, "  bounds:    {}", bounds(&m.mesh.bounds()));
        match auto_radius(&m.mesh, m.vertices()) {
            Some(rule) => out!(o, "  automatic sphere radius: {:.4e} ({rule})", rule.radius()),
            None => out!(o, "  automatic sphere radius: none (fewer than two distinct vertices)"),
        }
        return Ok(());
    }
    let t = Instant::now();
    let (loaded, _) = load_scene_file(path, &args.define, args.lenient, args.models.as_deref(), None, false)?;
    let secs = t.elapsed().as_secs_f64();
    print_scene(o, &loaded.scene, secs);
    for f in &loaded.files {
        out!(o, "  file:      {}", f.display());
    }
    Ok(())
}

/// The summary of scene `s`, loaded in `secs` seconds.
fn print_scene(o: &mut String, s: &Scene, secs: f64) {
    let st = &s.settings;
    let area_lights = s.spheres.iter().filter(|o| s.materials[o.material as usize].is_emissive()).count();
    out!(o, "scene '{}', loaded in {:.1} ms", s.name, secs * 1e3);
    out!(o, "  spheres:   {} ({area_lights} emissive: area lights)", s.spheres.len());
    out!(o, "  meshes:    {} with {} triangles", s.meshes.len(), s.triangle_count());
    if !s.sdf_grids.is_empty() {
        let voxels: usize = s.sdf_grids.iter().map(|g| g.grid.voxel_count()).sum();
        out!(o, "  SDF grids: {} with {voxels} voxels on their surfaces", s.sdf_grids.len());
    }
    if !s.curves.is_empty() {
        let segments: usize = s.curves.iter().map(|c| c.curves.segment_count()).sum();
        out!(o, "  curves:    {} linearcurve shapes with {segments} segments", s.curves.len());
    }
    out!(o, "  bounds:    {}", bounds(&s.bounds()));
    out!(
        o,
        "  settings:  {}x{}, {} spp, max depth {}, {} light samples, accel {}, seed {}",
        st.width,
        st.height,
        st.samples_per_pixel,
        st.max_depth,
        st.light_samples,
        st.accel,
        st.seed
    );
    if let Some(c) = st.crop {
        out!(o, "  crop:      the {}x{} window at ({}, {})", c.width, c.height, c.x, c.y);
    }
    let view = PhongView::of(s);
    print_view(o, s, &view);
    print_materials(o, s, &view);
    print_emitters(o, s);
    for w in &view.warnings {
        out!(o, "  phong view: {w}");
    }
}

/// The integrator, the output variables and the camera of `s`.
fn print_view(o: &mut String, s: &Scene, view: &PhongView) {
    let st = &s.settings;
    out!(
        o,
        "  integrator: {}; phong background {}, ambient {}",
        s.integrator.name(),
        v3(st.background),
        v3(view.ambient)
    );
    if !s.aovs.is_empty() {
        let names: Vec<String> = s.aovs.iter().map(|a| format!("{}:{}", a.name, a.kind.name())).collect();
        out!(o, "  outputs:   {} (written beside the image in .exr files)", names.join(", "));
    }
    let c = &s.camera;
    let projection = match c.projection {
        Projection::Perspective => format!("vertical fov {:.2} deg", c.vfov_degrees),
        Projection::Orthographic { x, y, .. } => {
            let aspect = st.width as f32 / st.height as f32;
            format!("orthographic, {:.4} x {:.4} across", 2.0 * x.length(), 2.0 * y.length() / aspect)
        }
    };
    out!(o, "  camera:    at {} looking at {}, up {}, {projection}", v3(c.position), v3(c.look_at), v3(c.up));
    if c.aperture_radius > 0.0 {
        out!(o, "  lens:      aperture radius {}, in focus at {}", c.aperture_radius, c.focus_distance);
    }
}

/// The materials of `s`, each with the Phong terms the report's integrator sees.
fn print_materials(o: &mut String, s: &Scene, view: &PhongView) {
    out!(o, "  materials: {}", s.materials.len());
    for (i, m) in s.materials.iter().enumerate() {
        let p = &view.mesh_materials[i];
        let kind = match p.kind {
            PhongKind::Diffuse => "diffuse".to_string(),
            PhongKind::Glossy { specular, shininess } => format!("glossy k_s {specular} exponent {shininess}"),
            PhongKind::Reflective { reflectance } => format!("mirror reflectance {}", v3(reflectance)),
            PhongKind::Refractive { ior } => format!("glass ior {ior}"),
        };
        let emit = match m.emission {
            Some(e) if m.is_emissive() => match m.emission_texture {
                Some(t) => format!(", emits radiance {} times texture {t}", v3(e)),
                None => format!(", emits radiance {}", v3(e)),
            },
            _ => String::new(),
        };
        out!(o, "    {i}: {}{emit} (phong: {kind}, colour {})", m.bsdf.plugin_name(), v3(p.color));
    }
}

/// The emitters and the participating media of `s`.
fn print_emitters(o: &mut String, s: &Scene) {
    out!(o, "  emitters: {}", s.emitters.len());
    for e in &s.emitters {
        match e {
            EmitterDesc::Point { position, intensity } => {
                out!(o, "    point at {} intensity {}", v3(*position), v3(*intensity))
            }
            EmitterDesc::Spot { intensity, cutoff_angle, .. } => {
                out!(o, "    spot intensity {} cutoff {cutoff_angle} deg", v3(*intensity))
            }
            EmitterDesc::Directional { direction, irradiance } => {
                out!(o, "    directional towards {} irradiance {}", v3(*direction), v3(*irradiance))
            }
            EmitterDesc::Constant { radiance } => out!(o, "    constant radiance {}", v3(*radiance)),
            EmitterDesc::Envmap { scale, .. } => out!(o, "    envmap scale {scale}"),
            EmitterDesc::Projector { scale, tan_half_fov_x, .. } => {
                let fov = 2.0 * tan_half_fov_x.atan().to_degrees();
                out!(o, "    projector scale {scale} horizontal fov {fov:.1} deg")
            }
        }
    }
    if !s.media.is_empty() {
        out!(o, "  media: {} (rendered by volpath)", s.media.len());
        for m in &s.media {
            match &m.heterogeneous {
                None => out!(o, "    homogeneous sigma_t {} albedo {}", v3(m.sigma_t), v3(m.albedo)),
                Some(h) => {
                    out!(o, "    heterogeneous, scale {}, largest sigma_t {}", h.scale, h.sigma_t.max() * h.scale)
                }
            }
        }
    }
}
