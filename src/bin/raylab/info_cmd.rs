//! `raylab info FILE`: what a scene file or a mesh holds.

use crate::cli::InfoArgs;
use crate::render_cmd::{CmdError, load_scene_file};
use raylab::geometry::Aabb;
use raylab::scene::mesh_io::{MeshFormat, load_mesh};
use raylab::scene::vertex_spheres::auto_radius;
use raylab::scene::{MaterialKind, Scene};
use std::time::Instant;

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
    let path = &args.file;
    if MeshFormat::of_path(path).is_some() {
        let t = Instant::now();
        let m = load_mesh(path).map_err(|e| CmdError::Runtime(e.to_string()))?;
        let secs = t.elapsed().as_secs_f64();
        println!("{}: {} mesh, loaded in {:.1} ms", path.display(), m.format, secs * 1e3);
        println!("  vertices:  {} (one sphere each)", m.file_vertices);
        println!("  triangles: {}", m.mesh.indices.len());
        println!("  normals:   {}", if m.mesh.normals.is_some() { "per vertex" } else { "none" });
        println!("  bounds:    {}", bounds(&m.mesh.bounds()));
        match auto_radius(&m.mesh, m.vertices()) {
            Some(rule) => println!("  automatic sphere radius: {:.4e} ({rule})", rule.radius()),
            None => println!("  automatic sphere radius: none (fewer than two distinct vertices)"),
        }
        return Ok(());
    }
    let t = Instant::now();
    let loaded = load_scene_file(path, &args.define, args.lenient, args.models.as_deref(), false)?;
    let secs = t.elapsed().as_secs_f64();
    print_scene(&loaded.scene, secs);
    for f in &loaded.files {
        println!("  mesh file: {}", f.display());
    }
    Ok(())
}

fn print_scene(s: &Scene, secs: f64) {
    let st = &s.settings;
    let area_lights = s.spheres.iter().filter(|o| s.materials[o.material as usize].is_emissive()).count();
    println!("scene '{}', loaded in {:.1} ms", s.name, secs * 1e3);
    println!("  spheres:   {} ({area_lights} emissive: area lights)", s.spheres.len());
    println!("  meshes:    {} with {} triangles", s.meshes.len(), s.triangle_count());
    println!("  bounds:    {}", bounds(&s.bounds()));
    println!(
        "  settings:  {}x{}, {} spp, max depth {}, {} light samples, accel {}, seed {}",
        st.width, st.height, st.samples_per_pixel, st.max_depth, st.light_samples, st.accel, st.seed
    );
    println!("  background {}, ambient {}", v3(st.background), v3(s.ambient));
    let c = &s.camera;
    println!(
        "  camera:    at {} looking at {}, up {}, vertical fov {:.2} deg",
        v3(c.position),
        v3(c.look_at),
        v3(c.up),
        c.vfov_degrees
    );
    println!("  materials: {}", s.materials.len());
    for (i, m) in s.materials.iter().enumerate() {
        let kind = match m.kind {
            MaterialKind::Diffuse => "diffuse".to_string(),
            MaterialKind::Glossy { specular, shininess } => format!("glossy k_s {specular} exponent {shininess}"),
            MaterialKind::Reflective { reflectance } => format!("mirror reflectance {}", v3(reflectance)),
            MaterialKind::Refractive { ior } => format!("glass ior {ior}"),
        };
        let emit = if m.is_emissive() { format!(", emission {}", v3(m.emission)) } else { String::new() };
        println!("    {i}: {kind}, colour {}{emit}", v3(m.color));
    }
    println!("  point lights: {}", s.point_lights.len());
    for l in &s.point_lights {
        println!("    at {} intensity {}", v3(l.position), v3(l.intensity));
    }
}
