//! Criterion benchmarks of every registered acceleration structure (`cargo bench`): the build, and traversal of
//! the three ray classes tinybvh separates — camera rays (coherent, closest hit), shadow rays towards the point
//! light (early-exit any hit) and diffuse rays (incoherent: cosine-weighted about the normal, closest hit) — on
//! the report's bunny as spheres. Every result is consumed through `black_box`, so nothing is optimised away.
//!
//! Filter as usual: `cargo bench --bench accel -- traverse/shadow`. The bunny is looked for as `raylab bench` looks
//! for it (`RAYLAB_MODELS`, the fetch cache, `$RAYLAB_DATA/models`, `../shared/models`); when it is absent the
//! sphereflake at level 4 stands in, and the benchmark says so.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use raylab::accel::{self, AccelParams, TraversalCounters};
use raylab::bench::{Primitives, model_scene};
use raylab::geometry::{Ray, offset_ray_origin};
use raylab::render::{Camera, Rng};
use raylab::scene::{Defines, RenderScene, Scene, builtin};
use std::hint::black_box;
use std::time::Duration;

/// Camera rays: one through the centre of each pixel of an image this size.
const IMAGE: (u32, u32) = (160, 120);
/// Brute force traces every this-many-th ray only (its time per ray is what matters; throughput is per ray).
const NONE_RAY_STRIDE: usize = 64;

/// The bunny as spheres, or the sphereflake at level 4 when the bunny is unavailable.
fn scene() -> Scene {
    match model_scene("bunny", Primitives::Spheres, None) {
        Ok(m) => m.scene,
        Err(e) => {
            eprintln!("benches/accel: {e}; benchmarking the sphereflake at level 4 instead");
            let defines = Defines::parse(&["level=4"]).expect("valid definition");
            builtin::build("sphereflake", &defines).expect("built-in scene")
        }
    }
}

/// The three ray sets, made with the BVH: camera rays, and from each camera hit a shadow ray to the first
/// point light (with its distance) and a diffuse ray.
struct Rays {
    camera: Vec<Ray>,
    shadow: Vec<(Ray, f32)>,
    diffuse: Vec<Ray>,
}

fn rays(scene: &Scene) -> Rays {
    let rs = RenderScene::build(scene.clone(), "bvh", &AccelParams::default()).expect("bvh builds");
    let cam = Camera::new(&rs.camera, IMAGE.0, IMAGE.1);
    let light = rs.phong.point_lights.first().map(|l| l.position);
    let mut out = Rays { camera: Vec::new(), shadow: Vec::new(), diffuse: Vec::new() };
    let mut c = TraversalCounters::default();
    for y in 0..IMAGE.1 {
        for x in 0..IMAGE.0 {
            let ray = cam.ray((x as f32 + 0.5) / IMAGE.0 as f32, (y as f32 + 0.5) / IMAGE.1 as f32);
            out.camera.push(ray);
            let Some(hit) = rs.accel.closest_hit(&rs.geometry, &ray, 0.0, f32::INFINITY, &mut c) else { continue };
            let sp = rs.geometry.surface(&ray, &hit);
            let origin = offset_ray_origin(sp.position, sp.normal);
            if let Some(p) = light {
                let to = p - origin;
                let d = to.length();
                if d > 0.0 {
                    out.shadow.push((Ray::new(origin, to / d), d));
                }
            }
            // Cosine-weighted direction about the normal (Malley's method).
            let mut rng = Rng::for_sample(u64::from(y * IMAGE.0 + x), 0, 7);
            let (u1, u2) = (rng.next_f32(), rng.next_f32());
            let (r, phi) = (u1.sqrt(), 2.0 * std::f32::consts::PI * u2);
            let n = sp.normal;
            let t = n.any_orthonormal_vector();
            let b = n.cross(t);
            let dir = t * (r * phi.cos()) + b * (r * phi.sin()) + n * (1.0 - u1).max(0.0).sqrt();
            out.diffuse.push(Ray::new(origin, dir.normalize_or(n)));
        }
    }
    out
}

fn thin<T: Copy>(v: &[T], accel: &str) -> Vec<T> {
    if accel == "none" { v.iter().step_by(NONE_RAY_STRIDE).copied().collect() } else { v.to_vec() }
}

/// One traversal benchmark: `f` traces a ray set and returns a value depending on every answer.
fn traverse(c: &mut Criterion, kind: &str, accel: &str, rays: usize, mut f: impl FnMut() -> u64) {
    let mut g = c.benchmark_group(format!("traverse/{kind}"));
    g.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(3));
    g.throughput(Throughput::Elements(rays as u64));
    g.bench_function(BenchmarkId::from_parameter(accel), |b| b.iter(|| black_box(f())));
    g.finish();
}

fn benches(c: &mut Criterion) {
    let scene = scene();
    let rays = rays(&scene);
    let flat = RenderScene::build(scene.clone(), "none", &AccelParams::default()).expect("none builds").geometry;
    let params = AccelParams::default();

    let mut g = c.benchmark_group("build");
    g.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(3));
    g.throughput(Throughput::Elements(flat.primitive_count() as u64));
    for name in accel::NAMES {
        g.bench_function(BenchmarkId::from_parameter(name), |b| {
            b.iter(|| {
                let a = accel::build(name, black_box(&flat), &params).expect("registered structure builds");
                black_box(a.stats().nodes)
            })
        });
    }
    g.finish();

    for name in accel::NAMES {
        let rs = RenderScene::build(scene.clone(), name, &params).expect("registered structure builds");
        let (g_ref, a) = (&rs.geometry, rs.accel.as_ref());
        let camera = thin(&rays.camera, name);
        traverse(c, "camera", name, camera.len(), || {
            let mut k = TraversalCounters::default();
            camera
                .iter()
                .filter_map(|r| a.closest_hit(g_ref, black_box(r), 0.0, f32::INFINITY, &mut k))
                .map(|h| u64::from(h.prim))
                .sum::<u64>()
                + k.nodes_visited
        });
        let shadow = thin(&rays.shadow, name);
        traverse(c, "shadow", name, shadow.len(), || {
            let mut k = TraversalCounters::default();
            shadow.iter().filter(|(r, d)| a.any_hit(g_ref, black_box(r), 0.0, *d, &mut k)).count() as u64
                + k.nodes_visited
        });
        let diffuse = thin(&rays.diffuse, name);
        traverse(c, "diffuse", name, diffuse.len(), || {
            let mut k = TraversalCounters::default();
            diffuse
                .iter()
                .filter_map(|r| a.closest_hit(g_ref, black_box(r), 0.0, f32::INFINITY, &mut k))
                .map(|h| u64::from(h.prim))
                .sum::<u64>()
                + k.nodes_visited
        });
    }
}

criterion_group!(accel_benches, benches);
criterion_main!(accel_benches);
