//! Fuzz-style robustness: random bytes and randomly mutated valid files through all three parsers (OBJ, PLY,
//! Mitsuba XML, the last through all three loading stages). None may panic; each either loads or returns an
//! error. Thousands of cases in a few seconds (inputs are small).

use proptest::prelude::*;
use raylab::scene::mesh_io::{parse_obj, parse_ply};
use raylab::scene::xml::{LoadOptions, load_scene_str};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const OBJ_SEED: &str = "# a quad, a triangle, normals\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 0.5 1\nvn 0 0 1\n\
vt 0 0\nf 1//1 2//1 3//1 4//1\nf -1 -2 -3\no name\ng group\nusemtl m\nf 1/1 2/1 5/1\n";

fn ply_ascii_seed() -> Vec<u8> {
    b"ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
property float nx\nproperty float ny\nproperty float nz\nelement face 2\nproperty list uchar int vertex_indices\n\
element tristrips 1\nproperty list int int vertex_indices\nend_header\n0 0 0 0 0 1\n1 0 0 0 0 1\n1 1 0 0 0 1\n\
0 1 0 0 0 1\n3 0 1 2\n4 0 1 2 3\n7 0 1 2 -1 1 2 3\n"
        .to_vec()
}

fn ply_binary_seed(le: bool) -> Vec<u8> {
    let mut out = format!(
        "ply\nformat {} 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty double z\n\
         element face 1\nproperty list uchar uint vertex_indices\nelement tristrips 1\n\
         property list int int vertex_indices\nend_header\n",
        if le { "binary_little_endian" } else { "binary_big_endian" }
    )
    .into_bytes();
    let f = |x: f32| if le { x.to_le_bytes() } else { x.to_be_bytes() };
    let d = |x: f64| if le { x.to_le_bytes() } else { x.to_be_bytes() };
    let i = |x: i32| if le { x.to_le_bytes() } else { x.to_be_bytes() };
    for v in [[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]] {
        out.extend(f(v[0] as f32));
        out.extend(f(v[1] as f32));
        out.extend(d(v[2]));
    }
    out.push(4);
    for k in [0, 1, 2, 3] {
        out.extend(i(k));
    }
    out.extend(i(6));
    for k in [0, 1, 2, -1, 2, 3] {
        out.extend(i(k));
    }
    out
}

const XML_SEED: &str = r#"<scene version="3.0.0">
    <default name="spp" value="4"/>
    <default name="r" value="0.5"/>
    <rgb name="raylab_ambient" value="0.1"/>
    <integrator type="moment"><integrator type="path"><integer name="max_depth" value="6"/></integrator></integrator>
    <sensor type="perspective">
        <string name="fov_axis" value="smaller"/><float name="fov" value="39.3"/>
        <transform name="to_world"><lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm"><integer name="width" value="64"/><integer name="height" value="48"/><rfilter type="box"/></film>
    </sensor>
    <bsdf type="twosided" id="white"><bsdf type="diffuse"><rgb name="reflectance" value="0.8, 0.7, 0.6"/></bsdf></bsdf>
    <shape type="obj"><string name="filename" value="t.obj"/><ref id="white"/><ref id="light"/>
        <transform name="to_world"><translate x="0" y="-0.5" z="0"/></transform></shape>
    <shape type="ply"><string name="filename" value="t.ply"/><boolean name="raylab_spheres" value="true"/>
        <float name="raylab_radius" value="$r"/><bsdf type="plastic"/></shape>
    <shape type="sphere"><transform name="to_world"><scale value="0.5"/><rotate x="1" angle="30"/>
        <matrix value="1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1"/></transform><bsdf type="conductor"/></shape>
    <shape type="rectangle"><bsdf type="dielectric"><string name="int_ior" value="water"/></bsdf></shape>
    <shape type="cube"><bsdf type="roughconductor"><float name="alpha" value="0.2"/></bsdf></shape>
    <emitter type="area" id="light"><spectrum name="radiance" value="5"/></emitter>
    <emitter type="point"><point name="position" x="1" y="2" z="3"/><rgb name="intensity" value="10"/></emitter>
    <emitter type="directional"><vector name="direction" value="0, -1, 0"/></emitter>
    <emitter type="constant"><rgb name="radiance" value="0.2"/></emitter>
</scene>
"#;

/// A folder with the files the XML seed names.
fn xml_dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        // A fixed folder (rewritten each run, same content), so runs leave no trail of temporary folders.
        let d = std::env::temp_dir().join("raylab-fuzz-seeds");
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("t.obj"), OBJ_SEED).unwrap();
        std::fs::write(d.join("t.ply"), ply_ascii_seed()).unwrap();
        d
    })
}

/// One edit of a byte string.
#[derive(Clone, Debug)]
enum Edit {
    Flip(usize, u8),
    Insert(usize, Vec<u8>),
    Delete(usize, usize),
    Truncate(usize),
    Duplicate(usize, usize),
}

/// Fragments that make parsers take unusual paths.
const TOKENS: &[&[u8]] = &[
    b"-1",
    b"0",
    b"4294967295",
    b"1000000000000",
    b"nan",
    b"inf",
    b"-inf",
    b"1e39",
    b"/",
    b"//",
    b"\n",
    b"f ",
    b"v ",
    b"element vertex ",
    b"property list uchar int vertex_indices\n",
    b"end_header\n",
    b"$",
    b"$spp",
    b"<",
    b">",
    b"</",
    b"/>",
    b"\"",
    b"&amp;",
    b"<ref id=\"white\"/>",
    b"<include filename=\"t.obj\"/>",
    b"<transform name=\"to_world\"><scale value=\"0\"/></transform>",
    b"<shape type=\"sphere\"/>",
    b"\xff\xfe",
];

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Flip(i, b)),
        (any::<usize>(), prop::sample::select(TOKENS)).prop_map(|(i, t)| Edit::Insert(i, t.to_vec())),
        (any::<usize>(), prop::collection::vec(any::<u8>(), 1..8)).prop_map(|(i, b)| Edit::Insert(i, b)),
        (any::<usize>(), 1usize..16).prop_map(|(i, n)| Edit::Delete(i, n)),
        any::<usize>().prop_map(Edit::Truncate),
        (any::<usize>(), 1usize..64).prop_map(|(i, n)| Edit::Duplicate(i, n)),
    ]
}

fn apply(mut data: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    for e in edits {
        let n = data.len().max(1);
        match e {
            Edit::Flip(i, b) if !data.is_empty() => data[i % n] ^= b | 1,
            Edit::Insert(i, t) => {
                let at = i % (data.len() + 1);
                data.splice(at..at, t.iter().copied());
            }
            Edit::Delete(i, k) if !data.is_empty() => {
                let at = i % n;
                data.drain(at..(at + k).min(data.len()));
            }
            Edit::Truncate(i) => data.truncate(i % (data.len() + 1)),
            Edit::Duplicate(i, k) if !data.is_empty() => {
                let at = i % n;
                let chunk: Vec<u8> = data[at..(at + k).min(data.len())].to_vec();
                data.splice(at..at, chunk);
            }
            _ => {}
        }
    }
    data
}

fn run_all(data: &[u8]) {
    let _ = parse_obj(data, Path::new("f.obj"));
    let _ = parse_ply(data, Path::new("f.ply"));
    if let Ok(text) = std::str::from_utf8(data) {
        for lenient in [false, true] {
            let o = LoadOptions { lenient, ..Default::default() };
            let _ = load_scene_str(text, &xml_dir().join("f.xml"), &o);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(data in prop::collection::vec(any::<u8>(), 0..512)) {
        run_all(&data);
    }

    #[test]
    fn random_text_never_panics(data in "[ -~\n]{0,300}") {
        run_all(data.as_bytes());
    }

    #[test]
    fn mutated_obj_never_panics(edits in prop::collection::vec(edit(), 1..6)) {
        let data = apply(OBJ_SEED.as_bytes().to_vec(), &edits);
        let _ = parse_obj(&data, Path::new("f.obj"));
    }

    #[test]
    fn mutated_ply_never_panics(edits in prop::collection::vec(edit(), 1..6), which in 0..3usize) {
        let seed = match which { 0 => ply_ascii_seed(), 1 => ply_binary_seed(true), _ => ply_binary_seed(false) };
        let data = apply(seed, &edits);
        let _ = parse_ply(&data, Path::new("f.ply"));
    }

    #[test]
    fn mutated_xml_never_panics(edits in prop::collection::vec(edit(), 1..6)) {
        let data = apply(XML_SEED.as_bytes().to_vec(), &edits);
        run_all(&data);
    }
}

#[test]
fn the_seeds_are_valid() {
    assert!(parse_obj(OBJ_SEED.as_bytes(), Path::new("s.obj")).is_ok());
    for seed in [ply_ascii_seed(), ply_binary_seed(true), ply_binary_seed(false)] {
        let m = parse_ply(&seed, Path::new("s.ply")).unwrap();
        assert_eq!(m.file_vertices, 4);
    }
    let l = load_scene_str(XML_SEED, &xml_dir().join("s.xml"), &LoadOptions::default()).unwrap();
    assert_eq!(l.scene.spheres.len(), 5, "{:?}", l.warnings);
}
