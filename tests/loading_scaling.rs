//! Loading stays O(n log n) on every input: each input family is loaded at size n and 10n, and the time may
//! grow at most 15 times (linear is 10, n log n a little more). Timing belongs in benchmarks, so the timed
//! version is an ignored test, run on demand:
//!
//! ```sh
//! cargo test --release --test loading_scaling -- --ignored --nocapture
//! ```
//!
//! CI runs the operation-count version: the nearest-neighbour search behind the automatic sphere radius
//! (which hung on identical or clustered points) counts the points it examines.

use raylab::geometry::Vec3;
use raylab::scene::mesh_io::{parse_obj, parse_ply};
use raylab::scene::vertex_spheres::{NN_MAX_LEAVES, NN_SAMPLE, mean_nearest_neighbour, nearest_neighbour_work};
use raylab::scene::xml::{LoadOptions, load_scene_str};
use std::fmt::Write as _;
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

/// Point clouds that defeat a uniform grid: all at one place but one, a tight cluster beside a far outlier, a
/// line, and a uniform spread.
fn clouds(n: usize) -> Vec<(&'static str, Vec<Vec3>)> {
    let mut rng = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 40) as f32 / (1u64 << 24) as f32
    };
    let mut same = vec![Vec3::ONE; n - 1];
    same.push(Vec3::splat(1000.0));
    let mut cluster: Vec<Vec3> = (0..n - 1).map(|_| Vec3::new(next(), next(), next()) * 1e-4).collect();
    cluster.push(Vec3::splat(1e6));
    let line: Vec<Vec3> = (0..n).map(|i| Vec3::new(i as f32 * 1e-3, 0.0, 0.0)).collect();
    let uniform: Vec<Vec3> = (0..n).map(|_| Vec3::new(next(), next(), next())).collect();
    vec![("identical", same), ("cluster", cluster), ("line", line), ("uniform", uniform)]
}

#[test]
fn nearest_neighbour_work_grows_at_most_15_times_for_10_times_the_points() {
    for ((name, small), (_, large)) in clouds(20_000).into_iter().zip(clouds(200_000)) {
        let (a, b) = (nearest_neighbour_work(&small), nearest_neighbour_work(&large));
        assert!(b <= 15 * a.max(1), "{name}: {a} then {b} points examined");
        assert!(b <= (NN_SAMPLE * NN_MAX_LEAVES * 8) as u64, "{name}: {b}");
        assert!(mean_nearest_neighbour(&large).is_some(), "{name}");
    }
}

/// The best of five timings of `f`, in seconds (the machine is shared: the best is the least disturbed).
fn time(f: impl Fn()) -> f64 {
    time_best_of(5, f)
}

/// The best of `runs` timings of `f`, in seconds.
fn time_best_of(runs: usize, f: impl Fn()) -> f64 {
    (0..runs)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn spheres_xml(n: usize) -> String {
    let mut s = String::from(r#"<scene version="3.0.0"><bsdf type="diffuse" id="m"/>"#);
    for i in 0..n {
        write!(
            s,
            "\n<shape type=\"sphere\"><point name=\"center\" x=\"{}\" y=\"{}\" z=\"0\"/><float name=\"radius\" \
             value=\"0.1\"/><ref id=\"m\"/></shape>",
            i % 300,
            i / 300
        )
        .unwrap();
    }
    s + "</scene>"
}

fn one_line_xml(n: usize) -> String {
    // The whole scene on one line: columns, not lines, grow.
    spheres_xml(n).replace('\n', " ")
}

fn properties_xml(n: usize) -> String {
    let mut s = String::from(r#"<scene version="3.0.0"><shape type="sphere">"#);
    for i in 0..n {
        write!(s, r#"<float name="p{i}" value="1"/>"#).unwrap();
    }
    s + "</shape></scene>"
}

fn obj(n: usize) -> Vec<u8> {
    let mut s = String::new();
    for i in 0..n {
        writeln!(s, "v {} {} 0\nvn 0 0 1", i % 1000, i / 1000).unwrap();
    }
    for i in 1..n - 1 {
        writeln!(s, "f {i}//{i} {}//{} {}//{}", i + 1, i + 1, i + 2, i + 1).unwrap();
    }
    s.into_bytes()
}

fn ply(n: usize) -> Vec<u8> {
    let mut s = format!(
        "ply\nformat ascii 1.0\nelement vertex {n}\nproperty float x\nproperty float y\nproperty float z\n\
         element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        n - 2
    );
    for i in 0..n {
        writeln!(s, "{} {} 0", i % 1000, i / 1000).unwrap();
    }
    for i in 0..n - 2 {
        writeln!(s, "3 {i} {} {}", i + 1, i + 2).unwrap();
    }
    s.into_bytes()
}

#[test]
#[ignore = "timed benchmark: run with --ignored"]
fn loading_time_grows_at_most_15_times_for_10_times_the_input() {
    let lenient = LoadOptions { lenient: true, ..Default::default() };
    let xml = |text: String, o: &LoadOptions| {
        let o = o.clone();
        move || {
            drop(black_box(load_scene_str(&text, Path::new("t.xml"), &o)));
        }
    };
    // Sizes past the processor's caches at both ends, so the ratio measures the algorithm, not the memory
    // hierarchy (a 10^4-vertex mesh fits in cache, a 10^5-vertex one does not); the XML sizes stay under the
    // node limit.
    type Case = (&'static str, usize, Box<dyn Fn(usize) -> Box<dyn Fn()>>);
    let cases: Vec<Case> = vec![
        ("xml spheres", 15_000, Box::new(move |n| Box::new(xml(spheres_xml(n), &LoadOptions::default())))),
        ("xml on one line", 15_000, Box::new(move |n| Box::new(xml(one_line_xml(n), &LoadOptions::default())))),
        ("xml properties", 50_000, Box::new(move |n| Box::new(xml(properties_xml(n), &lenient)))),
        (
            "obj",
            100_000,
            Box::new(|n| {
                let b = obj(n);
                Box::new(move || drop(black_box(parse_obj(&b, Path::new("t.obj")).unwrap())))
            }),
        ),
        (
            "ply",
            100_000,
            Box::new(|n| {
                let b = ply(n);
                Box::new(move || drop(black_box(parse_ply(&b, Path::new("t.ply")).unwrap())))
            }),
        ),
    ];
    let mut failures = Vec::new();
    for (name, n, make) in &cases {
        let (a, b) = (time(make(*n)), time(make(10 * n)));
        println!("{name:16} n = {n}: {a:.4} s, 10n: {b:.4} s, ratio {:.1}", b / a);
        if b > 15.0 * a {
            failures.push(format!("{name}: {:.1}x", b / a));
        }
    }
    // The search copies the points to sort them: at 3·10^6 points (36 MB) both sizes are past the system
    // allocator's largest reused block (glibc's mmap threshold grows to at most 32 MiB), so both copies are
    // fresh pages and the ratio is the algorithm's, not the allocator's (at 10^6, 12 MB, the small copy reused
    // warm memory and the identical cloud's ratio read 25 for a linear pass).
    for ((name, small), (_, large)) in clouds(3_000_000).into_iter().zip(clouds(30_000_000)) {
        let (a, b) = (
            time_best_of(3, || {
                black_box(mean_nearest_neighbour(&small));
            }),
            time_best_of(3, || {
                black_box(mean_nearest_neighbour(&large));
            }),
        );
        println!("radius {name:9} n = 3·10^6: {a:.4} s, 3·10^7: {b:.4} s, ratio {:.1}", b / a);
        if b > 15.0 * a {
            failures.push(format!("radius {name}: {:.1}x", b / a));
        }
    }
    assert!(failures.is_empty(), "super-linear: {failures:?}");
}
