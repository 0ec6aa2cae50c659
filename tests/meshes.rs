//! The three models of the report load with exactly their vertex and triangle counts, quickly; OBJ and PLY
//! features (polygons, strips, normals, point clouds, all encodings) and their errors.

mod common;

use glam::Vec2;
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

#[test]
fn igea_loads_well_under_a_second() {
    let Some(path) = common::data_file("models/igea.ply") else { return };
    let _ = load_mesh(&path).unwrap(); // warm the file cache
    let t = Instant::now();
    let m = load_mesh(&path).unwrap();
    let secs = t.elapsed().as_secs_f64();
    println!("igea.ply: {} vertices, {} triangles in {:.1} ms", m.file_vertices, m.mesh.indices.len(), secs * 1e3);
    // Optimised builds take a few tens of milliseconds; unoptimised test builds are allowed more.
    let limit = if cfg!(debug_assertions) { 5.0 } else { 1.0 };
    assert!(secs < limit, "loading igea.ply took {secs} s");
}

/// Our OBJ reader and tobj agree on every triangle of the bunny (tobj re-indexes, so compare positions).
#[test]
fn obj_triangles_match_tobj() {
    let Some(path) = common::data_file("models/bunny.obj") else { return };
    let ours = load_mesh(&path).unwrap();
    let opts = tobj::LoadOptions { triangulate: true, single_index: true, ..Default::default() };
    let (models, _) = tobj::load_obj(&path, &opts).unwrap();
    let m = &models[0].mesh;
    assert_eq!(m.indices.len() / 3, ours.mesh.indices.len());
    for (k, tri) in ours.mesh.indices.iter().enumerate() {
        for (c, &v) in tri.iter().enumerate() {
            let i = m.indices[3 * k + c] as usize;
            let theirs = Vec3::new(m.positions[3 * i], m.positions[3 * i + 1], m.positions[3 * i + 2]);
            assert_eq!(ours.mesh.positions[v as usize], theirs, "triangle {k} corner {c}");
        }
    }
}

fn obj(text: &str) -> Result<raylab::scene::mesh_io::LoadedMesh, raylab::scene::LoadError> {
    parse_obj(text.as_bytes(), Path::new("t.obj"))
}

#[test]
fn obj_polygons_relative_indices_and_unreferenced_vertices() {
    let m = obj("# c\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 5 5 5\nf 1 2 3 4\nf -5 -4 -3\ng x\nusemtl y\n").unwrap();
    assert_eq!(m.file_vertices, 5, "the unreferenced vertex is kept");
    assert_eq!(m.mesh.indices, vec![[0, 1, 2], [0, 2, 3], [0, 1, 2]]);
    assert!(m.mesh.normals.is_none());
    // A pentagon is fan-triangulated; texture and normal indices are accepted.
    let m =
        obj("v 0 0 0\nv 1 0 0\nv 2 1 0\nv 1 2 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\nf 1/1/1 2/1/1 3/1/1 4//1 5//1\n").unwrap();
    assert_eq!(m.mesh.indices.len(), 3);
    assert_eq!(m.mesh.normals.as_ref().unwrap().len(), 5);
}

#[test]
fn obj_vertex_with_two_normals_is_split_after_the_file_vertices() {
    let m =
        obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvn 0 0 1\nvn 1 0 0\nf 1//1 2//1 3//1\nf 1//2 3//2 4//2\n").unwrap();
    assert_eq!(m.file_vertices, 4);
    assert_eq!(m.mesh.positions.len(), 6, "vertices 1 and 3 copied for their second normal");
    assert_eq!(m.vertices().len(), 4);
    let n = m.mesh.normals.unwrap();
    assert_eq!(n[m.mesh.indices[1][0] as usize], Vec3::X);
}

#[test]
fn obj_point_cloud() {
    let m = obj("v 0 0 0\nv 1 0 0\nv 0 2 0\n").unwrap();
    assert_eq!((m.file_vertices, m.mesh.indices.len()), (3, 0));
    let rule = auto_radius(&m.mesh, m.vertices()).unwrap();
    assert!(matches!(rule, RadiusRule::NearestNeighbour(d) if (d - 4.0 / 3.0).abs() < 1e-5), "{rule:?}");
}

#[test]
fn obj_errors_name_the_line() {
    for (text, line, what) in [
        ("v 0 0 0\nv 1 0 0\nf 1 2 3\n", 3, "out of range"),
        ("v 0 0 0\nv 1 0 0\nv 1 1 1\nf 1 2 -4\n", 4, "out of range"),
        ("v 0 0 0\nf 0 1 1\n", 2, "out of range"),
        ("v 0 nan 0\n", 1, "not finite"),
        ("v 0 inf 0\n", 1, "not finite"),
        ("\n\nv 0 x 0\n", 3, "bad number"),
        ("v 0 0\n", 1, "3 coordinates"),
        ("v 0 0 0\nv 1 0 0\nf 1 2\n", 3, "at least 3"),
        ("v 0 0 0\nvn 0 0 1\nf 1/1/1/1 1 1\n", 3, "bad face corner"),
        ("v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1//1 2//1 3//1\n", 4, "normal index"),
    ] {
        let e = obj(text).unwrap_err().to_string();
        assert!(e.starts_with(&format!("t.obj:{line}: ")), "{text:?}: {e}");
        assert!(e.contains(what), "{text:?}: {e}");
    }
}

/// A square (one quad face) plus a triangle strip, as PLY in any encoding.
fn ply_bytes(format: &str) -> Vec<u8> {
    let header = format!(
        "ply\nformat {format} 1.0\ncomment test\nelement vertex 5\nproperty float x\nproperty float y\n\
         property double z\nproperty uchar red\nelement face 1\nproperty list uchar int vertex_indices\n\
         element tristrips 1\nproperty list int int vertex_indices\nend_header\n"
    );
    let verts: [[f64; 3]; 5] = [[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.], [2., 2., 2.]];
    let face = [0i32, 1, 2, 3];
    let strip = [0i32, 1, 2, 3, -1, 1, 2, 4, 4, 3];
    let mut out = header.into_bytes();
    if format == "ascii" {
        for v in verts {
            out.extend(format!("{} {} {} 7\n", v[0], v[1], v[2]).bytes());
        }
        out.extend(b"4 0 1 2 3\n");
        out.extend(format!("{} {}\n", strip.len(), strip.map(|i| i.to_string()).join(" ")).bytes());
        return out;
    }
    let le = format == "binary_little_endian";
    let f32b = |x: f32| if le { x.to_le_bytes() } else { x.to_be_bytes() };
    let f64b = |x: f64| if le { x.to_le_bytes() } else { x.to_be_bytes() };
    let i32b = |x: i32| if le { x.to_le_bytes() } else { x.to_be_bytes() };
    for v in verts {
        out.extend(f32b(v[0] as f32));
        out.extend(f32b(v[1] as f32));
        out.extend(f64b(v[2]));
        out.push(7);
    }
    out.push(4);
    for i in face {
        out.extend(i32b(i));
    }
    out.extend(i32b(strip.len() as i32));
    for i in strip {
        out.extend(i32b(i));
    }
    out
}

#[test]
fn ply_all_encodings_agree() {
    for format in ["ascii", "binary_little_endian", "binary_big_endian"] {
        let m = parse_ply(&ply_bytes(format), Path::new("t.ply")).unwrap_or_else(|e| panic!("{format}: {e}"));
        assert_eq!(m.file_vertices, 5, "{format}");
        assert_eq!(m.mesh.positions[4], Vec3::splat(2.0), "{format}");
        // Quad: 2 triangles. Strip 0 1 2 3: 2 triangles; strip 1 2 4 4 3: (1 2 4), (2 4 4) degenerate,
        // (4 4 3) degenerate: 1 triangle.
        assert_eq!(
            m.mesh.indices,
            vec![[0, 1, 2], [0, 2, 3], [0, 1, 2], [2, 1, 3], [1, 2, 4]],
            "{format}: strips alternate winding"
        );
    }
}

/// A PLY file with extra vertex and face properties (the colours as `uchar`, the rest `float`), ASCII or
/// binary little-endian; the second face a quad.
fn ply_with_attributes(format: &str) -> Vec<u8> {
    let vertex = ["red", "green", "blue", "rough_0", "dir_x", "dir_y", "pair_0", "pair_1", "lone", "n_1", "n_2", "n_3"];
    let mut header =
        format!("ply\nformat {format} 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n");
    for (i, name) in vertex.iter().enumerate() {
        header += &format!("property {} {name}\n", if i < 3 { "uchar" } else { "float" });
    }
    header += "element face 2\nproperty list uchar int vertex_indices\nproperty float weight_0\n\
               property float tint_r\nproperty float tint_g\nproperty float tint_b\nend_header\n";
    let colours = [[255u8, 0, 0], [0, 255, 0], [0, 0, 255], [10, 20, 30]];
    let positions = [[0f32, 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]];
    let faces: [(&[i32], [f32; 4]); 2] = [(&[0, 1, 2], [0.25, 0.1, 0.2, 0.3]), (&[0, 1, 2, 3], [0.75, 0.4, 0.5, 0.6])];
    let vertex_floats = |v: usize| {
        let k = v as f32;
        [0.1 * (k + 1.0), 1.0, 0.0, 5.0, 6.0, 7.0, 3.0 * k + 1.0, 3.0 * k + 2.0, 3.0 * k + 3.0]
    };
    let mut out = header.into_bytes();
    for v in 0..4 {
        if format == "ascii" {
            let mut line: Vec<String> = positions[v].iter().map(f32::to_string).collect();
            line.extend(colours[v].iter().map(u8::to_string));
            line.extend(vertex_floats(v).iter().map(f32::to_string));
            out.extend(format!("{}\n", line.join(" ")).bytes());
        } else {
            positions[v].iter().for_each(|x| out.extend(x.to_le_bytes()));
            out.extend(colours[v]);
            vertex_floats(v).iter().for_each(|x| out.extend(x.to_le_bytes()));
        }
    }
    for (corners, values) in faces {
        if format == "ascii" {
            let mut line = vec![corners.len().to_string()];
            line.extend(corners.iter().map(i32::to_string));
            line.extend(values.iter().map(f32::to_string));
            out.extend(format!("{}\n", line.join(" ")).bytes());
        } else {
            out.push(corners.len() as u8);
            corners.iter().for_each(|i| out.extend(i.to_le_bytes()));
            values.iter().for_each(|x| out.extend(x.to_le_bytes()));
        }
    }
    out
}

/// The attributes Mitsuba 3.9.1's PLY reader makes of the same file (`mesh.attribute_buffer`): `red green
/// blue` as `vertex_color` with their raw values, `rough_0` as `vertex_rough`, `n_1 n_2 n_3` as `vertex_n`,
/// `weight_0` as `face_weight`, `tint_r tint_g tint_b` as `face_tint_color`; two-value runs (`dir_x dir_y`,
/// `pair_0 pair_1`) and names without a one-letter suffix (`lone`) left out. A polygon's values go to each
/// triangle of its fan.
#[test]
fn ply_extra_properties_become_mitsubas_mesh_attributes() {
    for format in ["ascii", "binary_little_endian"] {
        let m = parse_ply(&ply_with_attributes(format), Path::new("a.ply")).unwrap_or_else(|e| panic!("{format}: {e}"));
        let got: Vec<(&str, usize, &[f32])> =
            m.mesh.attributes.iter().map(|a| (a.name.as_str(), a.dim, a.values.as_slice())).collect();
        let want: Vec<(&str, usize, &[f32])> = vec![
            ("vertex_color", 3, &[255., 0., 0., 0., 255., 0., 0., 0., 255., 10., 20., 30.]),
            ("vertex_rough", 1, &[0.1, 0.2, 0.3, 0.4]),
            ("vertex_n", 3, &[1., 2., 3., 4., 5., 6., 7., 8., 9., 10., 11., 12.]),
            ("face_weight", 1, &[0.25, 0.75, 0.75]),
            ("face_tint_color", 3, &[0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.4, 0.5, 0.6]),
        ];
        assert_eq!(got, want, "{format}");
        assert_eq!(m.mesh.indices, vec![[0, 1, 2], [0, 1, 2], [0, 2, 3]], "{format}");
    }
}

#[test]
fn ply_point_cloud_and_normals() {
    let text = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
                property float nx\nproperty float ny\nproperty float nz\nend_header\n0 0 0 0 0 2\n1 0 0 0 0 1\n0 1 0 0 0 1\n";
    let m = parse_ply(text.as_bytes(), Path::new("p.ply")).unwrap();
    assert_eq!((m.file_vertices, m.mesh.indices.len()), (3, 0));
    assert_eq!(m.mesh.normals.unwrap()[0], Vec3::Z);
}

#[test]
fn ply_errors() {
    let p = Path::new("t.ply");
    // 10^12 vertices claimed in a 1 KB file: refused from the header, before anything is read or allocated.
    let mut huge = b"ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float x\n\
                     property float y\nproperty float z\nend_header\n"
        .to_vec();
    huge.resize(1024, 0);
    let t = Instant::now();
    let e = parse_ply(&huge, p).unwrap_err().to_string();
    assert!(t.elapsed().as_secs_f64() < 0.1);
    assert!(e.contains("only") && e.contains("bytes follow"), "{e}");

    // Truncated binary data: the byte offset where reading stopped.
    let full = ply_bytes("binary_little_endian");
    let e = parse_ply(&full[..full.len() - 7], p).unwrap_err().to_string();
    assert!(e.contains("byte offset"), "{e}");

    // Index out of range, negative index, NaN, too-small face, unknown format, missing vertex element.
    let base = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
                element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n";
    for (face, what) in [("3 0 1 3\n", "out of range"), ("3 0 -1 2\n", "out of range"), ("2 0 1\n", "at least 3")] {
        let e = parse_ply(format!("{base}{face}").as_bytes(), p).unwrap_err().to_string();
        assert!(e.contains(what) && e.starts_with("t.ply:13: "), "{face:?}: {e}");
    }
    let nan = base.replace("1 0 0\n", "1 nan 0\n") + "3 0 1 2\n";
    let e = parse_ply(nan.as_bytes(), p).unwrap_err().to_string();
    assert!(e.contains("vertex entry 1: a coordinate is not finite") && e.starts_with("t.ply:11: "), "{e}");
    let mut bin = ply_bytes("binary_little_endian");
    let first_y = bin.windows(11).position(|w| w == b"end_header\n").unwrap() + 11 + 4;
    bin[first_y..first_y + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    let e = parse_ply(&bin, p).unwrap_err().to_string();
    assert!(e.contains("vertex entry 0: a coordinate is not finite") && e.contains("byte offset"), "{e}");
    for bad in ["ply\nformat weird 1.0\nend_header\n", "not a ply\n", "ply\nformat ascii 1.0\nend_header\n", ""] {
        assert!(parse_ply(bad.as_bytes(), p).is_err(), "{bad:?}");
    }
    // Missing file: names the file.
    let e = load_mesh(Path::new("/nonexistent/x.ply")).unwrap_err().to_string();
    assert!(e.starts_with("/nonexistent/x.ply: cannot open"), "{e}");
}

#[test]
fn texture_coordinates_are_read_and_seams_split() {
    // A quad whose two triangles give vertex 1 different texture coordinates (a seam): it is copied.
    let m = obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0.5 0.5\n\
                 f 1/1 2/2 3/3\nf 1/5 3/3 4/4\n")
    .unwrap();
    assert_eq!((m.file_vertices, m.mesh.positions.len()), (4, 5));
    let uvs = m.mesh.uvs.as_ref().unwrap();
    let [a, b, c] = m.mesh.indices[1];
    assert_eq!((uvs[a as usize], uvs[b as usize], uvs[c as usize]), (Vec2::splat(0.5), Vec2::ONE, Vec2::new(0.0, 1.0)));
    assert_eq!(m.mesh.positions[a as usize], Vec3::ZERO);
    // Texture coordinates are kept only when every corner has one.
    let m = obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nf 1/1 2/1 3\n").unwrap();
    assert!(m.mesh.uvs.is_none());
    assert!(
        obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nf 1/2 2/1 3/1\n")
            .unwrap_err()
            .to_string()
            .contains("texture coordinate")
    );
    // PLY: u, v (or s, t, texture_u, ...).
    let text = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
                property float s\nproperty float t\nelement face 1\nproperty list uchar int vertex_indices\n\
                end_header\n0 0 0 0 0\n1 0 0 1 0\n0 1 0 0 1\n3 0 1 2\n";
    let m = parse_ply(text.as_bytes(), Path::new("p.ply")).unwrap();
    assert_eq!(m.mesh.uvs.unwrap(), vec![Vec2::ZERO, Vec2::X, Vec2::Y]);
}
