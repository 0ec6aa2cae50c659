//! Fuzz-style robustness: random bytes, randomly mutated valid files and inputs generated from each format's
//! grammar (hostile shapes: deep nesting, reference cycles, doubling defaults, include fan-out, huge counts,
//! polygons of many corners) through the parsers (OBJ, PLY, serialized, Mitsuba XML, the last through all three
//! loading stages). None may panic, and each case must finish within [`CASE_SECONDS`] and hold less than
//! [`CASE_BYTES`] at once (an allocator counting each thread's bytes measures it; past [`HARD_BYTES`] it
//! refuses, so a blow-up fails the run instead of exhausting the machine; a watchdog aborts the run, printing
//! the input, if one case hangs).
//!
//! `RAYLAB_FUZZ_CASES` sets the cases per generator: a few thousand by default (seconds, in CI), and for a
//! long campaign `RAYLAB_FUZZ_CASES=100000 cargo test --release --test fuzz_loaders` (several hundred thousand
//! inputs per parser, minutes). The `cargo fuzz` targets in `fuzz/` run the same parsers under libFuzzer.

mod common;

use proptest::prelude::*;
use raylab::scene::mesh_io::{parse_curves, parse_obj, parse_ply, parse_serialized};
use raylab::scene::xml::{LoadOptions, load_scene_str};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

/// Longest a case may take.
const CASE_SECONDS: f64 = 2.0;

/// Most bytes a case may hold at once: the inputs are at most a few kilobytes.
const CASE_BYTES: isize = 96 << 20;

/// Past this, allocations fail (and the run aborts): a blow-up must not take the machine with it.
const HARD_BYTES: isize = 1 << 30;

/// A case running this long is taken to hang: the watchdog prints it and aborts the run.
const HANG_SECONDS: u64 = 60;

struct Counting;

thread_local! {
    static CURRENT: Cell<isize> = const { Cell::new(0) };
    static PEAK: Cell<isize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let size = l.size() as isize;
        let ok = CURRENT
            .try_with(|c| {
                let v = c.get() + size;
                if v > HARD_BYTES {
                    return false;
                }
                c.set(v);
                let _ = PEAK.try_with(|p| p.set(p.get().max(v)));
                true
            })
            .unwrap_or(true);
        if ok { unsafe { System.alloc(l) } } else { std::ptr::null_mut() }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        let _ = CURRENT.try_with(|c| c.set(c.get() - l.size() as isize));
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static A: Counting = Counting;

/// Cases per generator: `RAYLAB_FUZZ_CASES`, else 2000.
fn cases() -> u32 {
    std::env::var("RAYLAB_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(2000)
}

/// The cases running now (thread, start, the input shown), for the watchdog.
static RUNNING: Mutex<Vec<(std::thread::ThreadId, Instant, String)>> = Mutex::new(Vec::new());

fn watchdog() {
    static STARTED: OnceLock<()> = OnceLock::new();
    STARTED.get_or_init(|| {
        std::thread::spawn(|| {
            loop {
                std::thread::sleep(Duration::from_secs(1));
                let running = RUNNING.lock().unwrap_or_else(|e| e.into_inner());
                if let Some((_, _, input)) =
                    running.iter().find(|(_, t, _)| t.elapsed() > Duration::from_secs(HANG_SECONDS))
                {
                    eprintln!("fuzz case hangs (over {HANG_SECONDS} s); input: {input}");
                    std::process::abort();
                }
            }
        });
    });
}

/// Runs one case under the time and memory budget.
fn budgeted(data: &[u8], f: impl FnOnce()) -> Result<(), TestCaseError> {
    watchdog();
    let id = std::thread::current().id();
    let shown = format!("{:?}", String::from_utf8_lossy(&data[..data.len().min(4000)]));
    RUNNING.lock().unwrap_or_else(|e| e.into_inner()).push((id, Instant::now(), shown));
    let base = CURRENT.with(Cell::get);
    PEAK.with(|p| p.set(base));
    let t = Instant::now();
    f();
    let secs = t.elapsed().as_secs_f64();
    let peak = PEAK.with(Cell::get) - base;
    RUNNING.lock().unwrap_or_else(|e| e.into_inner()).retain(|(t, _, _)| *t != id);
    prop_assert!(secs <= CASE_SECONDS, "case took {secs:.2} s");
    prop_assert!(peak <= CASE_BYTES, "case held {peak} bytes at once");
    Ok(())
}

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
        // Includes for the generated scenes to name: one that fans out, one that includes itself, one of
        // nothing but defaults.
        let v = r#"<scene version="3.0.0">"#;
        std::fs::write(d.join("fan.xml"), format!("{v}{}</scene>", r#"<include filename="leaf.xml"/>"#.repeat(8)))
            .unwrap();
        std::fs::write(d.join("leaf.xml"), format!(r#"{v}<default name="leaf" value="1"/></scene>"#)).unwrap();
        std::fs::write(d.join("self.xml"), format!(r#"{v}<include filename="self.xml"/></scene>"#)).unwrap();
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

/// Budget handed to the serialized reader (the scene's memory limit in a real load).
const SERIALIZED_BUDGET: u64 = 64 << 20;

/// The decompressed stream of a serialized mesh (version 4): a quad with normals and texture coordinates.
fn serialized_stream_seed() -> Vec<u8> {
    let mut raw = 0x1003u32.to_le_bytes().to_vec();
    raw.extend(b"quad\0");
    raw.extend(4u64.to_le_bytes());
    raw.extend(2u64.to_le_bytes());
    let floats: [f32; 32] = [
        0., 0., 0., 1., 0., 0., 1., 1., 0., 0., 1., 0., // positions
        0., 0., 1., 0., 0., 1., 0., 0., 1., 0., 0., 1., // normals
        0., 0., 1., 0., 1., 1., 0., 1., // texture coordinates
    ];
    floats.iter().for_each(|x| raw.extend(x.to_le_bytes()));
    [0u32, 1, 2, 0, 2, 3].iter().for_each(|i| raw.extend(i.to_le_bytes()));
    raw
}

/// A serialized file of two meshes (the stream twice) with its dictionary.
fn serialized_file(stream: &[u8]) -> Vec<u8> {
    use std::io::Write;
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    z.write_all(stream).unwrap();
    let one = [vec![0x1C, 0x04, 4, 0], z.finish().unwrap()].concat();
    let mut out = [one.clone(), one.clone()].concat();
    out.extend(0u64.to_le_bytes());
    out.extend((one.len() as u64).to_le_bytes());
    out.extend(2u32.to_le_bytes());
    out
}

fn run_serialized(data: &[u8]) {
    for index in 0..3 {
        let _ = parse_serialized(data, index, Path::new("f.serialized"), SERIALIZED_BUDGET);
    }
}

fn run_all(data: &[u8]) {
    let _ = parse_obj(data, Path::new("f.obj"));
    let _ = parse_ply(data, Path::new("f.ply"));
    run_serialized(data);
    run_xml(data);
    run_curves(data);
    run_sdf(data);
}

/// A curve file: parsed, and if it parses, its curves built and crossed by a few rays.
fn run_curves(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok((points, curves)) = parse_curves(text, Path::new("f.txt")) else { return };
    if let Ok(c) = raylab::geometry::LinearCurves::new(points, &curves) {
        for s in 0..c.segment_count() as u32 {
            for ray in rays() {
                let _ = c.intersect(s, &ray, 0.0, f32::INFINITY);
            }
        }
    }
}

/// A grid volume file: parsed, and if it has one channel, built as an SDF grid whose voxels a few rays cross.
fn run_sdf(data: &[u8]) {
    let Ok(v) = raylab::medium::VolumeGrid::parse(data) else { return };
    if v.channels != 1 {
        return;
    }
    let Ok(g) = raylab::geometry::SdfGrid::new(v.res, v.data.into(), glam::Affine3A::IDENTITY, true) else { return };
    for p in g.voxels(0) {
        if let raylab::geometry::ShapeKind::Voxel { cell, .. } = p.kind {
            for ray in rays() {
                if let Some(t) = g.intersect(cell, &ray, 0.0, f32::INFINITY) {
                    let _ = g.normals(ray.at(t));
                }
            }
        }
    }
}

/// Rays through the unit cube from several sides.
fn rays() -> [raylab::geometry::Ray; 3] {
    use raylab::geometry::{Ray, Vec3};
    [
        Ray::new(Vec3::new(0.5, 0.5, -1.0), Vec3::Z),
        Ray::new(Vec3::new(-1.0, 0.3, 0.7), Vec3::new(1.0, 0.1, -0.2)),
        Ray::new(Vec3::new(2.0, 2.0, 2.0), Vec3::new(-1.0, -1.1, -0.9)),
    ]
}

/// A 3 x 3 x 3 grid of distances to a sphere about the unit cube's centre, as a `.vol` file.
fn sdf_seed() -> Vec<u8> {
    let values: Vec<f32> = (0..27)
        .map(|k| {
            let p = [(k % 3) as f32 / 2.0 - 0.5, ((k / 3) % 3) as f32 / 2.0 - 0.5, (k / 9) as f32 / 2.0 - 0.5];
            (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt() - 0.4
        })
        .collect();
    common::vol_file([3, 3, 3], 1, &values)
}

/// A curve file of two curves.
const CURVE_SEED: &str = "-1 0 -1 0.1\n-0.5 0 1 0.2\n0 0 -1 0.05\n\n0 1 0 0.3\n1 1 1 0.3\n";

fn run_xml(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        for lenient in [false, true] {
            let o = LoadOptions { lenient, ..Default::default() };
            let _ = load_scene_str(text, &xml_dir().join("f.xml"), &o);
        }
    }
}

/// Scenes from a grammar of Mitsuba XML: known and unknown elements nested at random, ids and references
/// (cycles included) among a few names, defaults that use one another, includes of the seed folder's files.
fn xml_scene() -> impl Strategy<Value = String> {
    let tags = prop::sample::select(vec![
        "integrator",
        "sensor",
        "film",
        "sampler",
        "shape",
        "bsdf",
        "emitter",
        "texture",
        "float",
        "integer",
        "rgb",
        "point",
        "vector",
        "transform",
        "translate",
        "scale",
        "rotate",
        "matrix",
        "lookat",
        "string",
        "boolean",
        "spectrum",
        "ref",
        "default",
        "include",
        "path",
        "scene",
        "weird",
    ]);
    let types = prop::sample::select(vec![
        "moment",
        "path",
        "direct",
        "perspective",
        "hdrfilm",
        "independent",
        "sphere",
        "obj",
        "ply",
        "rectangle",
        "cube",
        "diffuse",
        "twosided",
        "conductor",
        "dielectric",
        "plastic",
        "point",
        "area",
        "constant",
        "x",
    ]);
    let values = prop::sample::select(vec![
        "1",
        "0",
        "-1",
        "1e39",
        "nan",
        "0, 0, 1",
        "1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1",
        "$a",
        "$b$b",
        "$a$a$a$a",
        "$undefined",
        "t.obj",
        "t.ply",
        "fan.xml",
        "self.xml",
        "leaf.xml",
        "/dev/zero",
        ".",
        "true",
        "bk7",
    ]);
    let ids = prop::sample::select(vec!["a", "b", "c"]);
    let leaf = (tags.clone(), types, values.clone(), ids.clone(), any::<u8>()).prop_map(|(tag, ty, v, id, bits)| {
        let mut s = format!("<{tag}");
        if bits & 1 != 0 {
            s += &format!(r#" type="{ty}""#);
        }
        if bits & 2 != 0 {
            s += &format!(r#" id="{id}""#);
        }
        if bits & 4 != 0 {
            s += &format!(r#" name="{}""#, if bits & 8 != 0 { id } else { "to_world" });
        }
        if bits & 16 != 0 {
            s += &format!(r#" value="{v}""#);
        }
        if bits & 32 != 0 {
            s += &format!(r#" filename="{v}""#);
        }
        (s, tag.to_string())
    });
    let tree_ids = ids.clone();
    let tree = leaf.prop_map(|(open, tag)| format!("{open}></{tag}>")).prop_recursive(6, 64, 6, move |inner| {
        (tags.clone(), tree_ids.clone(), prop::collection::vec(inner, 0..6))
            .prop_map(|(tag, id, kids)| format!(r#"<{tag} type="x" id="{id}">{}</{tag}>"#, kids.concat()))
    });
    let defaults = prop::collection::vec((ids, values), 0..6)
        .prop_map(|d| d.iter().map(|(n, v)| format!(r#"<default name="{n}" value="{v}"/>"#)).collect::<String>());
    (defaults, prop::collection::vec(tree, 0..8))
        .prop_map(|(d, body)| format!(r#"<scene version="3.0.0">{d}{}</scene>"#, body.concat()))
}

/// OBJ text from its statements, with indices in and out of range, relative ones and polygons of many corners.
fn obj_text() -> impl Strategy<Value = String> {
    let index = prop_oneof![-8i64..12, Just(0), Just(i64::MAX), Just(-4_294_967_296), Just(4_294_967_295)];
    let corner =
        (index.clone(), prop::option::of(index.clone()), prop::option::of(index)).prop_map(|(p, t, n)| match (t, n) {
            (None, None) => p.to_string(),
            (Some(t), None) => format!("{p}/{t}"),
            (None, Some(n)) => format!("{p}//{n}"),
            (Some(t), Some(n)) => format!("{p}/{t}/{n}"),
        });
    let number = prop::sample::select(vec!["0", "1", "-1.5", "1e38", "1e39", "nan", "inf", "x", "0x10", ""]);
    let line = prop_oneof![
        (number.clone(), number.clone(), number.clone()).prop_map(|(x, y, z)| format!("v {x} {y} {z}")),
        (number.clone(), number.clone(), number).prop_map(|(x, y, z)| format!("vn {x} {y} {z}")),
        prop::collection::vec(corner, 0..40).prop_map(|c| format!("f {}", c.join(" "))),
        prop::sample::select(vec!["vt 0 0", "o x", "g", "s 1", "usemtl m", "# c", "", "\r", "f", "v"])
            .prop_map(String::from),
    ];
    prop::collection::vec(line, 0..60).prop_map(|l| l.join("\n"))
}

/// PLY files from their header grammar: any formats, elements, property types and counts (huge ones too),
/// followed by random bytes or by ASCII lines of numbers.
fn ply_file() -> impl Strategy<Value = Vec<u8>> {
    let scalar = prop::sample::select(vec!["char", "uchar", "short", "ushort", "int", "uint", "float", "double"]);
    let name = prop::sample::select(vec!["x", "y", "z", "nx", "ny", "nz", "red", "vertex_indices", "vertex_index"]);
    let property = prop_oneof![
        (scalar.clone(), name.clone()).prop_map(|(t, n)| format!("property {t} {n}")),
        (scalar.clone(), scalar, name).prop_map(|(c, t, n)| format!("property list {c} {t} {n}")),
    ];
    let count = prop_oneof![0u64..6, Just(255), Just(1 << 32), Just(u64::MAX)];
    let element = (
        prop::sample::select(vec!["vertex", "face", "tristrips", "edge"]),
        count,
        prop::collection::vec(property, 0..5),
    )
        .prop_map(|(n, c, p)| format!("element {n} {c}\n{}", p.iter().map(|p| format!("{p}\n")).collect::<String>()));
    let format = prop::sample::select(vec!["ascii", "binary_little_endian", "binary_big_endian", "weird"]);
    let ascii = prop::collection::vec(
        prop::sample::select(vec!["0", "1", "2", "3", "-1", "255", "256", "1e39", "nan", "\n"]),
        0..80,
    )
    .prop_map(|t| t.join(" ").into_bytes());
    let body = prop_oneof![prop::collection::vec(any::<u8>(), 0..200), ascii];
    (format, prop::collection::vec(element, 0..4), body).prop_map(|(f, e, b)| {
        let mut out = format!("ply\nformat {f} 1.0\n{}end_header\n", e.concat()).into_bytes();
        out.extend(b);
        out
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(data in prop::collection::vec(any::<u8>(), 0..512)) {
        budgeted(&data, || run_all(&data))?;
    }

    #[test]
    fn random_text_never_panics(data in "[ -~\n]{0,300}") {
        budgeted(data.as_bytes(), || run_all(data.as_bytes()))?;
    }

    #[test]
    fn mutated_obj_never_panics(edits in prop::collection::vec(edit(), 1..6)) {
        let data = apply(OBJ_SEED.as_bytes().to_vec(), &edits);
        budgeted(&data, || drop(parse_obj(&data, Path::new("f.obj"))))?;
    }

    #[test]
    fn mutated_ply_never_panics(edits in prop::collection::vec(edit(), 1..6), which in 0..3usize) {
        let seed = match which { 0 => ply_ascii_seed(), 1 => ply_binary_seed(true), _ => ply_binary_seed(false) };
        let data = apply(seed, &edits);
        budgeted(&data, || drop(parse_ply(&data, Path::new("f.ply"))))?;
    }

    #[test]
    fn mutated_serialized_never_panics(edits in prop::collection::vec(edit(), 1..6)) {
        let data = apply(serialized_file(&serialized_stream_seed()), &edits);
        budgeted(&data, || run_serialized(&data))?;
    }

    #[test]
    fn mutated_serialized_streams_never_panic(edits in prop::collection::vec(edit(), 1..6)) {
        // Edits inside the compressed stream reach the counts and indices past zlib's checks.
        let data = serialized_file(&apply(serialized_stream_seed(), &edits));
        budgeted(&data, || run_serialized(&data))?;
    }

    #[test]
    fn mutated_xml_never_panics(edits in prop::collection::vec(edit(), 1..6)) {
        let data = apply(XML_SEED.as_bytes().to_vec(), &edits);
        budgeted(&data, || run_all(&data))?;
    }

    #[test]
    fn mutated_sdf_grids_never_panic(edits in prop::collection::vec(edit(), 1..6)) {
        let data = apply(sdf_seed(), &edits);
        budgeted(&data, || run_sdf(&data))?;
    }

    #[test]
    fn mutated_curve_files_never_panic(edits in prop::collection::vec(edit(), 1..6)) {
        let data = apply(CURVE_SEED.as_bytes().to_vec(), &edits);
        budgeted(&data, || run_curves(&data))?;
    }

    #[test]
    fn generated_xml_never_panics(text in xml_scene()) {
        budgeted(text.as_bytes(), || run_xml(text.as_bytes()))?;
    }

    #[test]
    fn generated_obj_never_panics(text in obj_text()) {
        budgeted(text.as_bytes(), || drop(parse_obj(text.as_bytes(), Path::new("f.obj"))))?;
    }

    #[test]
    fn generated_ply_never_panics(data in ply_file()) {
        budgeted(&data, || drop(parse_ply(&data, Path::new("f.ply"))))?;
    }
}

#[test]
fn the_seeds_are_valid() {
    let file = serialized_file(&serialized_stream_seed());
    for index in 0..2 {
        let m = parse_serialized(&file, index, Path::new("s.serialized"), SERIALIZED_BUDGET).unwrap();
        assert_eq!((m.mesh.positions.len(), m.mesh.indices.len()), (4, 2));
        assert!(m.mesh.normals.is_some() && m.mesh.uvs.is_some());
    }
    assert!(parse_obj(OBJ_SEED.as_bytes(), Path::new("s.obj")).is_ok());
    let (points, curves) = parse_curves(CURVE_SEED, Path::new("s.txt")).unwrap();
    assert_eq!(raylab::geometry::LinearCurves::new(points, &curves).unwrap().segment_count(), 3);
    let v = raylab::medium::VolumeGrid::parse(&sdf_seed()).unwrap();
    let g = raylab::geometry::SdfGrid::new(v.res, v.data.into(), glam::Affine3A::IDENTITY, true).unwrap();
    assert_eq!(g.voxel_count(), 8);
    for seed in [ply_ascii_seed(), ply_binary_seed(true), ply_binary_seed(false)] {
        let m = parse_ply(&seed, Path::new("s.ply")).unwrap();
        assert_eq!(m.file_vertices, 4);
    }
    let l = load_scene_str(XML_SEED, &xml_dir().join("s.xml"), &LoadOptions::default()).unwrap();
    assert_eq!(l.scene.spheres.len(), 5, "{:?}", l.warnings);
}
