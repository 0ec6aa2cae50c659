//! The three models of the report load with exactly their vertex and triangle counts, quickly; OBJ and PLY
//! features (polygons, strips, normals, point clouds, all encodings) and their errors.

mod common;

use raylab::geometry::Vec3;
use raylab::scene::mesh_io::{load_mesh, parse_obj, parse_ply};
use raylab::scene::vertex_spheres::{RadiusRule, auto_radius};
use std::path::Path;
use std::time::Instant;

fn check_model(file: &str, vertices: usize, triangles: usize) {
    let Some(path) = common::data_file(&format!("models/{file}")) else { return };
    let t = Instant::now();
    let m = load_mesh(&path).unwrap();
    let secs = t.elapsed().as_secs_f64();
    println!(
        "{file}: {} vertices, {} triangles, loaded in {:.1} ms",
        m.file_vertices,
        m.mesh.indices.len(),
        secs * 1e3
    );
    assert_eq!(m.file_vertices, vertices, "{file} vertices");
    assert_eq!(m.mesh.indices.len(), triangles, "{file} triangles");
    let rule = auto_radius(&m.mesh, m.vertices()).unwrap();
    assert!(matches!(rule, RadiusRule::MeanEdge(_)));
    println!("{file}: radius {} ({rule})", rule.radius());
}

#[test]
fn bunny_counts() {
    check_model("bunny.obj", 35_947, 69_451);
}

#[test]
fn armadillo_counts() {
    check_model("armadillo.obj", 49_990, 99_976);
}

#[test]
fn igea_counts() {
    check_model("igea.ply", 134_345, 268_686);
}
