//! Memory: the mesh loaders decode entries one at a time into arrays allocated once at their exact size, so
//! a file of millions of empty or tiny faces costs no per-entry heap list (a 100 MB PLY of empty faces took
//! 3.5 GB); meshes that would decode to much more than the file (polygons of hundreds of one-byte indices)
//! are refused before being allocated; devices and pipes are refused rather than read without end. The
//! framebuffer estimate behind `--memory-limit` is checked against what a render and its write allocate.
//!
//! An allocator counting the bytes each thread holds measures the peaks (tests run on their own threads).

use raylab::scene::mesh_io::{DECODE_RATIO, DECODE_SLACK, load_mesh, parse_obj, parse_ply};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::Path;

struct Counting;

thread_local! {
    static CURRENT: Cell<isize> = const { Cell::new(0) };
    static PEAK: Cell<isize> = const { Cell::new(0) };
}

fn add(n: isize) {
    // `try_with`: the thread-locals may be gone while a thread is being torn down.
    let _ = CURRENT.try_with(|c| {
        let v = c.get() + n;
        c.set(v);
        let _ = PEAK.try_with(|p| p.set(p.get().max(v)));
    });
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        add(l.size() as isize);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        add(-(l.size() as isize));
        unsafe { System.dealloc(p, l) }
    }
    // No realloc of our own: the default allocates anew and copies, so a growing array is counted at its
    // true peak (old and new blocks both held).
}

#[global_allocator]
static A: Counting = Counting;

/// Runs `f` and returns its result with the most bytes it held at once beyond what was held before.
fn peak_of<T>(f: impl FnOnce() -> T) -> (T, u64) {
    let base = CURRENT.with(Cell::get);
    PEAK.with(|p| p.set(base));
    let r = f();
    let peak = PEAK.with(Cell::get) - base;
    (r, peak.max(0) as u64)
}

const MIB: u64 = 1 << 20;

fn ply_header(format: &str, vertices: usize, faces: usize, count: &str, index: &str) -> Vec<u8> {
    format!(
        "ply\nformat {format} 1.0\nelement vertex {vertices}\nproperty float x\nproperty float y\nproperty float z\n\
         element face {faces}\nproperty list {count} {index} vertex_indices\nend_header\n"
    )
    .into_bytes()
}

#[test]
fn ply_triangles_decode_at_their_exact_size() {
    // 2.5 million binary triangles of one-byte indices (4 bytes each) over 256 vertices.
    let faces = 2_500_000;
    let mut b = ply_header("binary_little_endian", 256, faces, "uchar", "uchar");
    for i in 0..256u32 {
        for c in [i as f32, (i * 7 % 13) as f32, 0.0] {
            b.extend(c.to_le_bytes());
        }
    }
    for i in 0..faces {
        let a = (i % 254) as u8;
        b.extend([3, a, a + 1, a + 2]);
    }
    let (m, peak) = peak_of(|| parse_ply(&b, Path::new("t.ply")).unwrap());
    assert_eq!(m.mesh.indices.len(), faces);
    let decoded = 256 * 16 + faces as u64 * 12;
    // Exactly the arrays (no doubling growth, nothing per entry), plus small change.
    assert!(peak <= decoded + MIB, "peak {peak} for {decoded} decoded bytes");
    assert!(peak + b.len() as u64 <= 4 * b.len() as u64 + DECODE_SLACK);
}

#[test]
fn ply_of_empty_faces_takes_no_memory() {
    // The 100 MB file of empty faces that took 3.5 GB, at a tenth of the size: refused at its first face.
    let faces = 10_000_000;
    let mut b = ply_header("binary_little_endian", 1, faces, "uchar", "int");
    b.extend([0u8; 12]);
    b.resize(b.len() + faces, 0);
    let (r, peak) = peak_of(|| parse_ply(&b, Path::new("t.ply")));
    let e = r.unwrap_err().to_string();
    assert!(e.contains("face entry 0") && e.contains("at least 3"), "{e}");
    assert!(peak < MIB, "peak {peak}");
    // ASCII, the same.
    let mut a = ply_header("ascii", 1, 1_000_000, "uchar", "int");
    a.extend(b"0 0 0\n");
    a.extend("0\n".repeat(1_000_000).bytes());
    let (r, peak) = peak_of(|| parse_ply(&a, Path::new("t.ply")));
    assert!(r.unwrap_err().to_string().contains("at least 3"));
    assert!(peak < MIB, "peak {peak}");
}

#[test]
fn meshes_that_would_decode_to_many_times_their_size_are_refused_first() {
    // Faces of 255 one-byte indices: 256 bytes in, 253 triangles (3036 bytes) out.
    let faces = 40_000;
    let mut b = ply_header("binary_little_endian", 255, faces, "uchar", "uchar");
    b.resize(b.len() + 255 * 12, 0);
    let face: Vec<u8> = std::iter::once(255u8).chain(0..255u8).collect();
    for _ in 0..faces {
        b.extend(&face);
    }
    let (r, peak) = peak_of(|| parse_ply(&b, Path::new("t.ply")));
    let e = r.unwrap_err().to_string();
    assert!(e.contains("would decode to") && e.contains(&format!("{DECODE_RATIO} times the file's size")), "{e}");
    assert!(peak < MIB, "peak {peak}");
    // The same in OBJ: one face of a million corners.
    let mut o = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf".to_vec();
    for i in 0..3_000_000 {
        o.extend(format!(" {}", i % 3 + 1).bytes());
    }
    o.push(b'\n');
    let (r, _) = peak_of(|| parse_obj(&o, Path::new("t.obj")));
    // 6 MB of corners is 36 MB of triangles: within the slack, so it loads; eleven times as many would not.
    assert_eq!(r.unwrap().mesh.indices.len(), 2_999_998);
}

#[test]
fn obj_decodes_without_a_list_of_corners() {
    let n = 200_000;
    let mut o = String::new();
    for i in 0..n {
        o.push_str(&format!("v {} {} 0\nvn 0 0 1\n", i % 1000, i / 1000));
    }
    for i in 1..n - 1 {
        o.push_str(&format!("f {}//{} {}//{} {}//{}\n", i, i, i + 1, i + 1, i + 2, i + 2));
    }
    let (m, peak) = peak_of(|| parse_obj(o.as_bytes(), Path::new("t.obj")).unwrap());
    let decoded = (n as u64) * 16 * 3 + (n as u64 - 2) * 12;
    assert_eq!(m.mesh.indices.len(), n - 2);
    // Positions, normals of the file and of the vertices, triangles, and the middle pass's 8 bytes per vertex
    // (the texture coordinate and normal each vertex is first used with).
    assert!(peak <= decoded + 8 * n as u64 + MIB, "peak {peak} for {decoded}");
}

#[test]
fn devices_and_pipes_are_refused() {
    let e = load_mesh(Path::new("/dev/zero.ply")).unwrap_err().to_string();
    assert!(e.contains("cannot open"), "{e}");
    let d = tempfile::tempdir().unwrap();
    let dev = d.path().join("zero.ply");
    std::os::unix::fs::symlink("/dev/zero", &dev).unwrap();
    let (r, peak) = peak_of(|| load_mesh(&dev));
    assert!(r.unwrap_err().to_string().contains("not a regular file"));
    assert!(peak < MIB);
    // A named pipe with no writer: opening it must not wait.
    let fifo = d.path().join("pipe.obj");
    assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let e = load_mesh(&fifo).unwrap_err().to_string();
    assert!(e.contains("not a regular file"), "{e}");
}

#[test]
fn the_framebuffer_estimate_covers_a_render_and_its_write() {
    use raylab::accel::AccelParams;
    use raylab::render::{self, PhongIntegrator, RenderOptions};
    use raylab::scene::{Defines, RenderScene, builtin};
    use raylab::settings::{BYTES_PER_PIXEL, Framebuffer};
    let mut scene = builtin::build("cornell", &Defines::default()).unwrap();
    (scene.settings.width, scene.settings.height) = (320, 240);
    (scene.settings.samples_per_pixel, scene.settings.light_samples, scene.settings.threads) = (1, 1, 1);
    let settings = scene.settings.clone();
    let rs = RenderScene::build(scene, "bvh", &AccelParams::default()).unwrap();
    let integrator = PhongIntegrator { max_depth: 2, light_samples: 1 };
    let d = tempfile::tempdir().unwrap();
    let pixels = 320 * 240;
    for name in ["o.ppm", "o.png"] {
        let (_, peak) = peak_of(|| {
            let out = render::render(&rs, &settings, &integrator, RenderOptions::default()).unwrap();
            render::write_image(&d.path().join(name), &out.image).unwrap();
        });
        // Within the estimate (plus the thread pool's and the encoder's fixed buffers), and not far below it.
        assert!(peak <= BYTES_PER_PIXEL * pixels + MIB / 4, "{name}: peak {peak}");
        assert!(peak >= (BYTES_PER_PIXEL - 4) * pixels, "{name}: peak {peak}");
    }
    // A heat map of a wide, low image: its legend makes the written image taller than the render.
    let mut hs = settings.clone();
    (hs.width, hs.height) = (600, 20);
    let need = hs.framebuffer_bytes(Framebuffer::HeatMap);
    assert!(need > 600 * 20 * BYTES_PER_PIXEL, "the legend's canvas is counted");
    let (_, peak) = peak_of(|| {
        let map = render::heatmap(&rs, &hs).unwrap();
        let (w, h, rgb) = raylab::bench::charts::heatmap_with_legend(&map, map.max_cost().max(1), "bvh").unwrap();
        assert_eq!((w, h), render::legend_canvas(600, 20));
        render::write_rgb8(&d.path().join("h.png"), w, h, &rgb).unwrap();
    });
    assert!(peak <= need + MIB / 4, "heat map: peak {peak}, estimate {need}");
    hs.memory_limit = need - 1;
    assert!(hs.validate_for(Framebuffer::HeatMap).is_err() && hs.validate().is_ok());
}
