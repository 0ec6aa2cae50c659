//! Mitsuba's `disk`, `cylinder`, `serialized`, `shapegroup` and `instance` shapes: geometry, light, files
//! written here in Mitsuba's serialized format (versions 3 and 4, single and double precision, several meshes
//! per file) and hostile ones, and instancing within the memory budget.

mod common;

use flate2::Compression;
use flate2::write::ZlibEncoder;
use raylab::accel::AccelParams;
use raylab::geometry::{Mesh, Vec3};
use raylab::render::{self, RenderOptions};
use raylab::scene::RenderScene;
use raylab::scene::xml::{LoadOptions, LoadedScene, load_scene_str};
use std::io::Write;
use std::path::Path;

fn scene(body: &str) -> String {
    format!("<scene version=\"3.0.0\">\n{body}\n</scene>\n")
}

fn load_in(dir: &Path, body: &str, o: &LoadOptions) -> Result<LoadedScene, String> {
    load_scene_str(&scene(body), &dir.join("test.xml"), o).map_err(|e| e.to_string())
}

fn load(body: &str) -> Result<LoadedScene, String> {
    load_in(Path::new("/nonexistent-dir"), body, &LoadOptions::default())
}

fn area(m: &Mesh) -> f32 {
    (0..m.indices.len()).map(|i| m.triangle(i)).map(|t| 0.5 * (t.v[1] - t.v[0]).cross(t.v[2] - t.v[0]).length()).sum()
}

fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
    (a - b).length() <= tol
}

// ----- disk and cylinder --------------------------------------------------------------------------------------

#[test]
fn disk_is_the_unit_disk_under_its_transform() {
    let s = load(
        r#"<shape type="disk"><transform name="to_world"><scale x="2" y="3" z="1"/><translate z="1"/></transform></shape>"#,
    )
    .unwrap()
    .scene;
    let m = &s.meshes[0].mesh;
    // An ellipse of semi-axes 2 and 3: area 6π.
    assert!((area(m) - 6.0 * std::f32::consts::PI).abs() < 1e-3, "{}", area(m));
    let b = m.bounds();
    assert!(close(b.min, Vec3::new(-2.0, -3.0, 1.0), 1e-3) && close(b.max, Vec3::new(2.0, 3.0, 1.0), 1e-3), "{b:?}");
    for i in 0..m.indices.len() {
        assert!(m.triangle(i).normal().z > 0.999);
    }
    assert!(m.uvs.is_some());
    let flipped = load(r#"<shape type="disk"><boolean name="flip_normals" value="true"/></shape>"#).unwrap().scene;
    let m = &flipped.meshes[0].mesh;
    for i in 0..m.indices.len() {
        assert!(m.triangle(i).normal().z < -0.999);
    }
}

#[test]
fn cylinder_follows_p0_p1_radius_and_is_open() {
    let s = load(
        r#"<shape type="cylinder"><point name="p0" value="1, 0, 0"/><point name="p1" value="1, 4, 0"/>
           <float name="radius" value="0.5"/><transform name="to_world"><translate z="2"/></transform></shape>"#,
    )
    .unwrap()
    .scene;
    let m = &s.meshes[0].mesh;
    let exact = 2.0 * std::f32::consts::PI * 0.5 * 4.0;
    assert!((area(m) - exact).abs() < 1e-4 * exact, "{}", area(m));
    let b = m.bounds();
    assert!(close(b.min, Vec3::new(0.5, 0.0, 1.5), 1e-3) && close(b.max, Vec3::new(1.5, 4.0, 2.5), 1e-3), "{b:?}");
    let normals = m.normals.as_ref().unwrap();
    for i in 0..m.indices.len() {
        let t = m.triangle(i);
        // No end caps: every face is parallel to the axis (y) and faces away from it.
        assert!(t.normal().y.abs() < 1e-3, "triangle {i}");
        let c = (t.v[0] + t.v[1] + t.v[2]) / 3.0;
        let out = Vec3::new(c.x - 1.0, 0.0, c.z - 2.0);
        assert!(t.normal().dot(out) > 0.0);
        let [a, _, _] = m.indices[i];
        assert!(normals[a as usize].dot(out) > 0.0);
    }
    let inward = load(r#"<shape type="cylinder"><boolean name="flip_normals" value="true"/></shape>"#).unwrap().scene;
    let m = &inward.meshes[0].mesh;
    let t = m.triangle(0);
    let c = (t.v[0] + t.v[1] + t.v[2]) / 3.0;
    assert!(t.normal().dot(Vec3::new(c.x, c.y, 0.0)) < 0.0);
    assert!(m.normals.as_ref().unwrap()[m.indices[0][0] as usize].dot(Vec3::new(c.x, c.y, 0.0)) < 0.0);

    for bad in [
        r#"<shape type="cylinder"><float name="radius" value="0"/></shape>"#,
        r#"<shape type="cylinder"><point name="p1" value="0, 0, 0"/></shape>"#,
    ] {
        let e = load(bad).unwrap_err();
        assert!(e.contains("test.xml:2:1") && e.contains("cylinder"), "{e}");
    }
}

/// An emitting disk of radius R at height h lights the floor point below its centre with irradiance
/// π·L·R²/(h² + R²), so a diffuse floor of albedo ρ reflects ρ·L·R²/(h² + R²): the tessellated disk, sampled by
/// area, must give that.
#[test]
fn an_emitting_disk_gives_the_exact_irradiance() {
    let body = r#"
        <integrator type="path"><integer name="max_depth" value="2"/></integrator>
        <sensor type="perspective"><float name="fov" value="0.5"/>
            <transform name="to_world"><lookat origin="0, 0.9, 3" target="0, 0, 0" up="0, 1, 0"/></transform>
            <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/>
                <rfilter type="box"/></film>
            <sampler type="independent"><integer name="sample_count" value="256"/></sampler>
        </sensor>
        <shape type="rectangle">
            <transform name="to_world"><rotate x="1" angle="-90"/><scale value="10"/></transform>
            <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>
        </shape>
        <shape type="disk">
            <transform name="to_world"><scale value="0.5"/><rotate x="1" angle="90"/><translate y="1"/></transform>
            <emitter type="area"><rgb name="radiance" value="10"/></emitter>
        </shape>"#;
    let s = load(body).unwrap().scene;
    let settings = s.settings.clone();
    let rs = RenderScene::build(s, "bvh", &AccelParams::default()).unwrap();
    let integrator = render::integrator::create(&rs.integrator, &settings);
    let img = render::render(&rs, &settings, integrator.as_ref(), RenderOptions::default()).unwrap().image;
    let mean = img.pixels.iter().copied().sum::<Vec3>() / img.pixels.len() as f32;
    let expected = 0.5 * 10.0 * 0.25 / (1.0 + 0.25);
    for c in [mean.x, mean.y, mean.z] {
        assert!((c - expected).abs() < 0.02 * expected, "{mean} vs {expected}");
    }
}

// ----- serialized ---------------------------------------------------------------------------------------------

/// One mesh of a serialized file: flags, positions, optional normals and uvs, triangles.
#[derive(Clone)]
struct Part {
    positions: Vec<[f64; 3]>,
    normals: Option<Vec<[f64; 3]>>,
    uvs: Option<Vec<[f64; 2]>>,
    triangles: Vec<[u32; 3]>,
    double: bool,
}

fn part(positions: &[[f64; 3]], triangles: &[[u32; 3]]) -> Part {
    Part { positions: positions.to_vec(), normals: None, uvs: None, triangles: triangles.to_vec(), double: false }
}

fn quad() -> Part {
    part(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]], &[[0, 1, 2], [0, 2, 3]])
}

/// The decompressed stream of one mesh.
fn raw(p: &Part, version: u16) -> Vec<u8> {
    let mut flags = if p.double { 0x2000 } else { 0x1000 };
    if p.normals.is_some() {
        flags |= 1;
    }
    if p.uvs.is_some() {
        flags |= 2;
    }
    let mut out = Vec::new();
    out.extend(u32::to_le_bytes(flags));
    if version == 4 {
        out.extend(b"part\0");
    }
    out.extend((p.positions.len() as u64).to_le_bytes());
    out.extend((p.triangles.len() as u64).to_le_bytes());
    let mut put = |xs: &[f64]| {
        for &x in xs {
            if p.double {
                out.extend(x.to_le_bytes());
            } else {
                out.extend((x as f32).to_le_bytes());
            }
        }
    };
    p.positions.iter().for_each(|v| put(v));
    if let Some(n) = &p.normals {
        n.iter().for_each(|v| put(v));
    }
    if let Some(t) = &p.uvs {
        t.iter().for_each(|v| put(v));
    }
    for t in &p.triangles {
        t.iter().for_each(|i| out.extend(i.to_le_bytes()));
    }
    out
}

fn zlib(data: &[u8]) -> Vec<u8> {
    let mut z = ZlibEncoder::new(Vec::new(), Compression::default());
    z.write_all(data).unwrap();
    z.finish().unwrap()
}

/// A whole file: each mesh's header and stream, then the dictionary of offsets and the count.
fn serialized(parts: &[Part], version: u16) -> Vec<u8> {
    let mut out = Vec::new();
    let mut offsets = Vec::new();
    for p in parts {
        offsets.push(out.len() as u64);
        out.extend([0x1C, 0x04]);
        out.extend(version.to_le_bytes());
        out.extend(zlib(&raw(p, version)));
    }
    for o in offsets {
        if version == 4 {
            out.extend(o.to_le_bytes());
        } else {
            out.extend((o as u32).to_le_bytes());
        }
    }
    out.extend((parts.len() as u32).to_le_bytes());
    out
}

fn serialized_shape(file: &str, extra: &str) -> String {
    format!(r#"<shape type="serialized"><string name="filename" value="{file}"/>{extra}</shape>"#)
}

#[test]
fn serialized_meshes_load_by_shape_index_in_both_versions() {
    let dir = tempfile::tempdir().unwrap();
    let mut second = part(&[[0.0, 0.0, 5.0], [2.0, 0.0, 5.0], [0.0, 2.0, 5.0]], &[[0, 1, 2]]);
    second.double = true;
    second.normals = Some(vec![[0.0, 0.0, 1.0]; 3]);
    second.uvs = Some(vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]);
    for version in [3, 4] {
        let parts = [quad(), part(&[[0.0; 3]; 3], &[[0, 1, 2]]), second.clone()];
        std::fs::write(dir.path().join("m.serialized"), serialized(&parts, version)).unwrap();
        let body = [
            serialized_shape("m.serialized", ""),
            serialized_shape("m.serialized", r#"<integer name="shape_index" value="2"/>"#),
            serialized_shape(
                "m.serialized",
                r#"<integer name="shape_index" value="2"/><boolean name="face_normals" value="true"/>
                   <transform name="to_world"><translate x="10"/></transform>"#,
            ),
        ]
        .concat();
        let s = load_in(dir.path(), &body, &LoadOptions::default()).unwrap().scene;
        assert_eq!(s.meshes.len(), 3, "version {version}");
        assert_eq!(s.meshes[0].mesh.positions.len(), 4);
        assert_eq!(s.meshes[0].mesh.indices, vec![[0, 1, 2], [0, 2, 3]]);
        let m = &s.meshes[1].mesh;
        assert_eq!(m.positions[1], Vec3::new(2.0, 0.0, 5.0));
        assert_eq!(m.normals.as_ref().unwrap()[0], Vec3::new(0.0, 0.0, 1.0));
        assert_eq!(m.uvs.as_ref().unwrap()[2], glam::Vec2::new(0.0, 1.0));
        let m = &s.meshes[2].mesh;
        assert!(m.normals.is_none());
        assert_eq!(m.positions[0], Vec3::new(10.0, 0.0, 5.0));

        let e = load_in(
            dir.path(),
            &serialized_shape("m.serialized", r#"<integer name="shape_index" value="3"/>"#),
            &LoadOptions::default(),
        )
        .unwrap_err();
        assert!(e.contains("m.serialized") && e.contains("shape_index 3") && e.contains("3 meshes"), "{e}");
    }
}

#[test]
fn bad_serialized_files_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let good = serialized(&[quad()], 4);
    let try_file = |bytes: &[u8]| -> String {
        std::fs::write(dir.path().join("bad.serialized"), bytes).unwrap();
        let e = load_in(dir.path(), &serialized_shape("bad.serialized", ""), &LoadOptions::default()).unwrap_err();
        assert!(e.contains("bad.serialized"), "{e}");
        e
    };
    // Every truncation, and every single corrupted byte of the compressed stream.
    for n in 0..good.len() - 12 {
        try_file(&good[..n]);
    }
    for i in 4..good.len() - 12 {
        let mut b = good.clone();
        b[i] ^= 0x5A;
        std::fs::write(dir.path().join("bad.serialized"), &b).unwrap();
        // A flipped byte may still decode to a valid mesh; it must never panic.
        let _ = load_in(dir.path(), &serialized_shape("bad.serialized", ""), &LoadOptions::default());
    }
    assert!(try_file(b"PK\x03\x04 not a mesh").contains("not a Mitsuba serialized mesh"));
    assert!(try_file(&[0x1C, 0x04, 9, 0, 0, 0]).contains("version 9"));

    // Counts the compressed bytes cannot hold are refused before anything is decoded.
    let mut huge = raw(&quad(), 4);
    huge[9..17].copy_from_slice(&(1u64 << 31).to_le_bytes());
    let mut b = vec![0x1C, 0x04, 4, 0];
    b.extend(zlib(&huge));
    assert!(try_file(&b).contains("compressed bytes can hold"), "{}", try_file(&b));

    // An index past the vertices.
    let mut p = quad();
    p.triangles[1] = [0, 2, 4];
    let e = try_file(&serialized(&[p], 4));
    assert!(e.contains("triangle 1") && e.contains("vertex 4"), "{e}");

    // A non-finite position.
    let mut p = quad();
    p.positions[2][1] = f64::NAN;
    assert!(try_file(&serialized(&[p], 4)).contains("not finite"));

    // A mesh past the memory budget: a highly compressible one (all its vertices at the origin).
    let n = 1 << 20;
    let p = part(&vec![[0.0; 3]; n], &vec![[0, 0, 0]; n]);
    std::fs::write(dir.path().join("big.serialized"), serialized(&[p], 4)).unwrap();
    let small = LoadOptions { memory_limit: Some(1 << 20), ..Default::default() };
    let e = load_in(dir.path(), &serialized_shape("big.serialized", ""), &small).unwrap_err();
    assert!(e.contains("big.serialized") && e.contains("memory limit"), "{e}");
    assert!(load_in(dir.path(), &serialized_shape("big.serialized", ""), &LoadOptions::default()).is_ok());
}

// ----- shapegroup and instance --------------------------------------------------------------------------------

const GROUP: &str = r#"
    <shape type="shapegroup" id="g">
        <shape type="sphere"><point name="center" value="1, 0, 0"/><float name="radius" value="0.5"/></shape>
        <shape type="rectangle"><transform name="to_world"><translate z="-1"/></transform></shape>
    </shape>"#;

#[test]
fn instances_are_their_group_under_their_transform() {
    let body = format!(
        r#"{GROUP}
        <shape type="instance"><ref id="g"/></shape>
        <shape type="instance"><ref id="g"/>
            <transform name="to_world"><scale value="2"/><translate y="10"/></transform></shape>"#
    );
    let loaded = load(&body).unwrap();
    let s = &loaded.scene;
    assert_eq!(s.spheres.len(), 2);
    assert_eq!(s.meshes.len(), 2);
    assert!(close(s.spheres[0].sphere.center, Vec3::new(1.0, 0.0, 0.0), 1e-6));
    // The shape's own transform first, then the instance's.
    assert!(close(s.spheres[1].sphere.center, Vec3::new(2.0, 10.0, 0.0), 1e-5));
    assert!((s.spheres[1].sphere.radius - 1.0).abs() < 1e-6);
    let b = s.meshes[1].mesh.bounds();
    assert!(close(b.min, Vec3::new(-2.0, 8.0, -2.0), 1e-5) && close(b.max, Vec3::new(2.0, 12.0, -2.0), 1e-5));
    assert!(loaded.warnings.is_empty(), "{:?}", loaded.warnings);

    // A group nobody instantiates renders nothing, with a note.
    let loaded = load(GROUP).unwrap();
    assert!(loaded.scene.spheres.is_empty() && loaded.scene.meshes.is_empty());
    assert!(loaded.warnings.iter().any(|w| w.to_string().contains("no instance")));

    let e = load(r#"<shape type="sphere" id="s"/><shape type="instance"><ref id="s"/></shape>"#).unwrap_err();
    assert!(e.contains("test.xml:2:") && e.contains("shape group"), "{e}");
    let e = load(r#"<shape type="instance"/>"#).unwrap_err();
    assert!(e.contains("needs a shape group"), "{e}");
}

#[test]
fn nested_instances_compose_and_copies_count_against_the_budget() {
    let body = format!(
        r#"{GROUP}
        <shape type="shapegroup" id="outer">
            <shape type="instance"><ref id="g"/><transform name="to_world"><translate x="1"/></transform></shape>
        </shape>
        <shape type="instance"><ref id="outer"/><transform name="to_world"><translate x="100"/></transform></shape>"#
    );
    let s = load(&body).unwrap().scene;
    assert_eq!(s.spheres.len(), 1);
    assert!(close(s.spheres[0].sphere.center, Vec3::new(102.0, 0.0, 0.0), 1e-4));

    // 2000 instances of a group of two 256-triangle disks: about 60 MB of copies, over a 16 MiB budget.
    let mut body = String::from(r#"<shape type="shapegroup" id="d"><shape type="disk"/><shape type="disk"/></shape>"#);
    for i in 0..2000 {
        body += &format!(
            r#"<shape type="instance"><ref id="d"/><transform name="to_world"><translate x="{i}"/></transform></shape>"#
        );
    }
    let small = LoadOptions { memory_limit: Some(16 << 20), ..Default::default() };
    let e = load_in(Path::new("/nonexistent-dir"), &body, &small).unwrap_err();
    assert!(e.contains("memory limit"), "{e}");
}

/// Mitsuba's parameterisations of its rectangle ((x + 1)/2, (y + 1)/2) and cube (each face onto [0, 1]²).
#[test]
fn rectangle_and_cube_have_mitsubas_texture_coordinates() {
    let s = load(r#"<shape type="rectangle"/><shape type="cube"/>"#).unwrap().scene;
    let r = &s.meshes[0].mesh;
    for (p, uv) in r.positions.iter().zip(r.uvs.as_ref().unwrap()) {
        assert_eq!((uv.x, uv.y), ((p.x + 1.0) / 2.0, (p.y + 1.0) / 2.0));
    }
    let c = &s.meshes[1].mesh;
    let uvs = c.uvs.as_ref().unwrap();
    assert_eq!(c.positions.len(), 24);
    for face in 0..6 {
        let corners: Vec<_> = (0..4).map(|k| uvs[face * 4 + k]).collect();
        for want in [(0.0, 0.0), (0.0, 1.0), (1.0, 0.0), (1.0, 1.0)] {
            assert!(corners.iter().any(|uv| (uv.x, uv.y) == want), "face {face}");
        }
    }
    // The bottom face (y = −1): u grows with z at x = 1, v with x (Mitsuba's table).
    assert_eq!(c.positions[0], Vec3::new(1.0, -1.0, -1.0));
    assert_eq!((uvs[0].x, uvs[0].y), (0.0, 1.0));
}

// ----- sdfgrid ------------------------------------------------------------------------------------------------

/// A `.vol` file of `res` samples with `channels` channels, each sample `value(x, y, z)` at grid point
/// `(x, y, z) / (res − 1)`.
fn vol_file(res: [usize; 3], channels: usize, value: impl Fn(Vec3) -> f32) -> Vec<u8> {
    let at = |i: usize, r: usize| i as f32 / (r.max(2) - 1) as f32;
    let mut values = Vec::new();
    for z in 0..res[2] {
        for y in 0..res[1] {
            for x in 0..res[0] {
                let f = value(Vec3::new(at(x, res[0]), at(y, res[1]), at(z, res[2])));
                values.extend(std::iter::repeat_n(f, channels));
            }
        }
    }
    common::vol_file(res, channels, &values)
}

/// A sphere of radius 0.3 about the unit cube's centre.
fn ball(p: Vec3) -> f32 {
    (p - Vec3::splat(0.5)).length() - 0.3
}

#[test]
fn sdf_grids_load_under_their_transforms_and_are_hit_where_their_surface_is() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("ball.vol"), vol_file([17, 17, 17], 1, ball)).unwrap();
    let body = r#"
        <shape type="shapegroup" id="g">
            <shape type="sdfgrid"><string name="filename" value="ball.vol"/></shape>
        </shape>
        <shape type="instance"><ref id="g"/><transform name="to_world"><translate x="-5"/></transform></shape>
        <shape type="sdfgrid">
            <string name="filename" value="ball.vol"/><string name="normals" value="analytic"/>
            <transform name="to_world"><scale value="2"/><translate x="5"/></transform>
        </shape>"#;
    let loaded = load_in(dir.path(), body, &LoadOptions::default()).unwrap();
    assert_eq!(loaded.scene.sdf_grids.len(), 2);
    assert_eq!(loaded.files.iter().filter(|f| f.ends_with("ball.vol")).count(), 1, "the file is read once");
    let rs = RenderScene::build(loaded.scene, "bvh", &AccelParams::default()).unwrap();
    let mut c = raylab::accel::TraversalCounters::default();
    // The instance's ball: centre (−4.5, 0.5, 0.5), radius 0.3; the other: centre (6, 1, 1), radius 0.6.
    for (centre, r) in [(Vec3::new(-4.5, 0.5, 0.5), 0.3), (Vec3::new(6.0, 1.0, 1.0), 0.6)] {
        let ray = raylab::geometry::Ray::new(centre + Vec3::new(0.0, 0.0, 10.0), Vec3::NEG_Z);
        let hit = rs.accel.closest_hit(&rs.geometry, &ray, 0.0, f32::INFINITY, &mut c).expect("the ball is hit");
        // The interpolant of a distance function lies within a small part of a voxel of the sphere.
        assert!((hit.t - (10.0 - r)).abs() < 0.01 * r, "t {} for radius {r}", hit.t);
        let si = rs.geometry.interaction(&ray, &hit);
        // At the pole, a corner of four voxels: the geometric normal is one voxel's gradient (Mitsuba's), the
        // smooth one blends the four; the analytic grid's shading normal is its geometric one.
        assert!(si.ng.dot(Vec3::Z) > 0.98 && si.ns.dot(Vec3::Z) > 0.98, "{} {}", si.ng, si.ns);
    }
}

#[test]
fn bad_sdf_grids_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("rgb.vol"), vol_file([4, 4, 4], 3, ball)).unwrap();
    std::fs::write(dir.path().join("flat.vol"), vol_file([4, 1, 4], 1, ball)).unwrap();
    std::fs::write(dir.path().join("ball.vol"), vol_file([4, 4, 4], 1, ball)).unwrap();
    std::fs::write(dir.path().join("cut.vol"), &vol_file([4, 4, 4], 1, ball)[..100]).unwrap();
    let grid = |file: &str, extra: &str| {
        let body = format!(r#"<shape type="sdfgrid"><string name="filename" value="{file}"/>{extra}</shape>"#);
        load_in(dir.path(), &body, &LoadOptions::default()).unwrap_err()
    };
    let e = grid("missing.vol", "");
    assert!(e.contains("missing.vol") && e.contains("not found"), "{e}");
    let e = grid("rgb.vol", "");
    assert!(e.contains("rgb.vol") && e.contains("one channel"), "{e}");
    let e = grid("cut.vol", "");
    assert!(e.contains("cut.vol") && e.contains("bytes"), "{e}");
    assert!(grid("flat.vol", "").contains("at least 2 samples"));
    assert!(grid("ball.vol", r#"<string name="normals" value="flat"/>"#).contains("smooth or analytic"));
    let e = grid("ball.vol", r#"<emitter type="area"><rgb name="radiance" value="1"/></emitter>"#);
    assert!(e.contains("area emitter"), "{e}");
    let e = load("<shape type=\"sdfgrid\"/>").unwrap_err();
    assert!(e.contains("needs a filename"), "{e}");

    // Every instance has voxels of its own: 2000 copies of a finer ball (hundreds of voxels each, some 50 KB)
    // are over a 16 MiB budget.
    std::fs::write(dir.path().join("fine.vol"), vol_file([17, 17, 17], 1, ball)).unwrap();
    let mut body = String::from(
        r#"<shape type="shapegroup" id="g"><shape type="sdfgrid"><string name="filename" value="fine.vol"/></shape></shape>"#,
    );
    for i in 0..2000 {
        body += &format!(
            r#"<shape type="instance"><ref id="g"/><transform name="to_world"><translate x="{i}"/></transform></shape>"#
        );
    }
    let small = LoadOptions { memory_limit: Some(16 << 20), ..Default::default() };
    let e = load_in(dir.path(), &body, &small).unwrap_err();
    assert!(e.contains("memory limit"), "{e}");
}

// ----- linearcurve --------------------------------------------------------------------------------------------

#[test]
fn linear_curves_load_under_their_transform_with_their_radii_as_given() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("c.txt"), "0 0 0 0.5\n2 0 0 0.5\n\n0 4 0 0.1\n0 4 1 0.1\n0 4 2 0.1\n").unwrap();
    let body = r#"<shape type="linearcurve"><string name="filename" value="c.txt"/>
        <transform name="to_world"><scale value="2"/><translate z="1"/></transform></shape>"#;
    let loaded = load_in(dir.path(), body, &LoadOptions::default()).unwrap();
    assert_eq!(loaded.scene.curves.len(), 1);
    assert_eq!(loaded.scene.curves[0].curves.segment_count(), 3);
    let rs = RenderScene::build(loaded.scene, "bvh", &AccelParams::default()).unwrap();
    let mut c = raylab::accel::TraversalCounters::default();
    // The first tube runs from (0, 0, 1) to (4, 0, 1), its radius still 0.5 (Mitsuba does not scale radii).
    let ray = raylab::geometry::Ray::new(Vec3::new(3.0, 5.0, 1.0), Vec3::NEG_Y);
    let hit = rs.accel.closest_hit(&rs.geometry, &ray, 0.0, f32::INFINITY, &mut c).expect("the tube is hit");
    assert!((hit.t - 4.5).abs() < 1e-5, "{}", hit.t);
    let si = rs.geometry.interaction(&ray, &hit);
    assert!(si.ng.abs_diff_eq(Vec3::Y, 1e-5), "{}", si.ng);
    // v runs over all three segments: this hit is three quarters along the first.
    assert!((si.uv.y - 0.75 / 3.0).abs() < 1e-5, "{}", si.uv);
}

#[test]
fn bad_curve_files_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let curve = |text: &[u8], extra: &str| {
        std::fs::write(dir.path().join("c.txt"), text).unwrap();
        let body = format!(r#"<shape type="linearcurve"><string name="filename" value="c.txt"/>{extra}</shape>"#);
        load_in(dir.path(), &body, &LoadOptions::default()).unwrap_err()
    };
    let e = curve(b"0 0 0 1\n1 1 one 1\n", "");
    assert!(e.contains("c.txt:2") && e.contains("x y z radius"), "{e}");
    assert!(curve(b"0 0 0 1\n", "").contains("two control points"));
    assert!(curve(b"\xff\xfe\n", "").contains("must be text"));
    assert!(curve(b"", "").contains("no control points"));
    let e = curve(b"0 0 0 1\n1 1 1 1\n", r#"<emitter type="area"><rgb name="radiance" value="1"/></emitter>"#);
    assert!(e.contains("area emitter"), "{e}");
    let e = load(r#"<shape type="linearcurve"><string name="filename" value="nowhere.txt"/></shape>"#).unwrap_err();
    assert!(e.contains("nowhere.txt") && e.contains("not found"), "{e}");
}
