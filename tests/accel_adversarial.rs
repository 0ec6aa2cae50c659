//! Adversarial agreement with brute force: every registered structure, with its default parameters and with
//! each `--accel-param` key set away from its default, answers every query exactly as `none` does (the same
//! primitive at the same `t`, the same any-hit answer) on the scenes and rays where rounding bites.
//!
//! Scenes: random and clustered primitives, lattices of touching spheres, closed box meshes sharing faces,
//! nested and 1-ulp-offset spheres, huge and tiny primitives together, planar and degenerate scenes, each at a
//! power-of-two scale across the supported range (`geometry::SupportedRange`) and shifted away from the origin.
//! Rays: axis-aligned at primitive-bound coordinates with ±0 components, lying in kd-tree split planes and grid
//! cell planes, starting on surfaces and inside spheres, aimed at vertices, edges, centroids and silhouettes,
//! grazing, along edges, with tiny and subnormal direction components, from far away. Queries: the whole line,
//! a negative `t_min`, peeling (`t_min` = the previous hit), `t_max` and `t_min` one, four and sixteen floats
//! either side of a hit, random intervals; closest and any hit.
//!
//! Cases come from proptest with a fixed seed, so a failure shrinks to a small scene and one ray.
//! `RAYLAB_ACCEL_CASES=N` sets the number of cases of each property (the default is a few seconds' worth) and
//! `RAYLAB_ACCEL_SEED=S` the seed; each property prints how many queries it compared.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};
use raylab::accel::{
    self, AccelParams, Accelerator, BruteForce, Build, KdTree, RayQuery, TraversalCounters, UniformGrid,
};
use raylab::geometry::robust::{next_down, next_up};
use raylab::geometry::{Ray, Sphere, Triangle, Vec3};
use raylab::scene::Geometry;
use std::sync::atomic::{AtomicU64, Ordering};

mod adversarial;

use adversarial::rays::{RAY_KINDS, RaySpec, feature_point, make_ray, ray_spec, unit};
use adversarial::scenes::{FAMILIES, Rng, box_mesh, geometry, in_range, scaled, unit_scene, v};

// ---------------------------------------------------------------------------------------------------------------
// Structures and queries
// ---------------------------------------------------------------------------------------------------------------

/// Values other than the default for every `--accel-param` key of every registered structure; a key missing
/// here fails the suite, so new parameters get tested.
fn param_values(structure: &str, key: &str) -> &'static [&'static str] {
    match (structure, key) {
        ("grid", "lambda") => &["0.01", "64"],
        ("grid", "max_cells") => &["1", "64"],
        ("grid", "separate_large") => &["0"],
        ("kdtree", "traversal_cost") => &["0.001", "100"],
        ("kdtree", "intersection_cost") => &["100"],
        ("kdtree", "empty_bonus") => &["0.99"],
        ("kdtree", "max_depth") => &["1", "4"],
        ("kdtree", "leaf_size") => &["6"],
        ("bvh", "bins") => &["2"],
        ("bvh", "max_leaf") => &["1", "64"],
        ("bvh", "traversal_cost") => &["0", "100"],
        ("bvh", "intersection_cost") => &["0.05", "100"],
        // Every packet traced together whatever its spread, or only packets of one direction, or of one origin.
        ("bvh", "packet_cos") => &["-1", "1"],
        ("bvh", "packet_spread") => &["1e30", "0"],
        ("lbvh", "max_leaf") => &["1", "64"],
        _ => &[],
    }
}

/// Every structure configuration: `(name, parameters)`, the defaults first.
fn configurations() -> Vec<(&'static str, Vec<String>)> {
    let mut out: Vec<(&'static str, Vec<String>)> = accel::NAMES.iter().map(|&n| (n, vec![])).collect();
    for &name in accel::NAMES {
        for spec in accel::params_of(name).unwrap_or(&[]) {
            let values = param_values(name, spec.key);
            assert!(!values.is_empty(), "no test values for parameter '{}' of structure '{name}'", spec.key);
            out.extend(values.iter().map(|val| (name, vec![format!("{}={val}", spec.key)])));
        }
    }
    out
}

/// One built structure under test, over its own copy of the primitives (reordered into its leaf order when
/// `remapped`), with the brute force over the same copy.
struct Subject {
    label: String,
    g: Geometry,
    accel: Box<dyn Accelerator<Geometry>>,
    reference: BruteForce,
}

fn subject(g: &Geometry, name: &str, params: &[String], remapped: bool) -> Result<Subject, String> {
    let p = AccelParams::parse(params).map_err(|e| e.to_string())?;
    let mut g = g.clone();
    let mut a = accel::build(name, &g, &p).map_err(|e| format!("{name} {params:?}: build failed: {e}"))?;
    if remapped && let Some(order) = a.leaf_order().filter(|o| o.len() == g.primitive_count()) {
        let new_id = g.reorder(&order);
        a.remap_primitives(&new_id);
    }
    a.validate(&g).map_err(|e| format!("{name} {params:?}: invalid after build: {e}"))?;
    let reference = BruteForce::build(&g, &AccelParams::default()).map_err(|e| e.to_string())?;
    let label = format!("{name} {params:?}{}", if remapped { " (leaf order)" } else { "" });
    Ok(Subject { label, g, accel: a, reference })
}

static QUERIES: AtomicU64 = AtomicU64::new(0);

/// The intervals to query along `ray`: the whole line and a negative start, then around the first hit in front
/// of the origin (and behind it): one float either side, and the peeling sequence of later hits.
fn intervals(bf: &BruteForce, g: &Geometry, ray: &Ray, span: f32, s: &RaySpec) -> Vec<(f32, f32)> {
    let mut c = TraversalCounters::default();
    let inf = f32::INFINITY;
    let mut out = vec![(0.0, inf), (f32::NEG_INFINITY, inf), (-span, inf), (span * s.a.abs(), span * (1.0 + s.b))];
    // `t` moved by `k` floats.
    let step = |t: f32, k: i32| (0..k.abs()).fold(t, |x, _| if k > 0 { next_up(x) } else { next_down(x) });
    let around = |t: f32, out: &mut Vec<(f32, f32)>| {
        out.extend([
            (0.0, next_down(t)),
            (0.0, t),
            (0.0, next_up(t)),
            (next_down(t), inf),
            (t, next_up(t)),
            (next_down(t), next_up(t)),
            (next_up(t), inf),
            (0.0, step(t, -4)),
            (0.0, step(t, 16)),
            (step(t, -16), inf),
            (step(t, 4), inf),
        ]);
    };
    if let Some(h) = bf.closest_hit(g, ray, 0.0, inf, &mut c) {
        around(h.t, &mut out);
        // Peeling: each query starts at the previous hit.
        let mut t = h.t;
        for _ in 0..6 {
            out.push((t, inf));
            match bf.closest_hit(g, ray, t, inf, &mut c) {
                Some(next) => t = next.t,
                None => break,
            }
        }
    }
    if let Some(h) = bf.closest_hit(g, ray, f32::NEG_INFINITY, inf, &mut c).filter(|h| h.t < 0.0) {
        around(h.t, &mut out);
        out.push((h.t, inf));
        out.push((f32::NEG_INFINITY, h.t));
    }
    out.retain(|&(lo, hi)| lo <= hi);
    out
}

/// Every query of `rays` on `subject`, against brute force; the first disagreement.
fn compare(sub: &Subject, rays: &[(Ray, RaySpec)], span: f32) -> Result<(), String> {
    let mut c = TraversalCounters::default();
    for (ray, spec) in rays {
        for (t_min, t_max) in intervals(&sub.reference, &sub.g, ray, span, spec) {
            let want = sub.reference.closest_hit(&sub.g, ray, t_min, t_max, &mut c);
            let got = sub.accel.closest_hit(&sub.g, ray, t_min, t_max, &mut c);
            let describe = || {
                format!(
                    "origin {:?} dir {:?} (bits {:?} / {:?}), interval ({t_min:e}, {t_max:e})",
                    ray.origin,
                    ray.dir,
                    ray.origin.to_array().map(f32::to_bits),
                    ray.dir.to_array().map(f32::to_bits)
                )
            };
            if want != got {
                return Err(format!("{}: closest hit {got:?}, brute force {want:?}; {}", sub.label, describe()));
            }
            let (w, h) = (
                sub.reference.any_hit(&sub.g, ray, t_min, t_max, &mut c),
                sub.accel.any_hit(&sub.g, ray, t_min, t_max, &mut c),
            );
            if w != h {
                return Err(format!("{}: any hit {h}, brute force {w}; {}", sub.label, describe()));
            }
            QUERIES.fetch_add(2, Ordering::Relaxed);
        }
    }
    Ok(())
}

/// Rays in a packet of [`packet_of`].
const PACKET_RAYS: usize = 16;

/// Sixteen queries around `ray`, for the structures' group queries (the BVHs' packets): the ray itself and rays
/// a few floats away from it in origin and direction (so still in its split plane, grazing its silhouette, on its
/// surface; a zero component stepped to a subnormal), each with one of `intervals` in turn.
fn packet_of(ray: &Ray, intervals: &[(f32, f32)]) -> Vec<RayQuery> {
    let step = |x: f32, k: usize| {
        let mut y = x;
        for _ in 0..k % 3 {
            y = if k & 4 == 0 { next_up(y) } else { next_down(y) };
        }
        y
    };
    (0..PACKET_RAYS)
        .map(|j| {
            let d = Vec3::new(step(ray.dir.x, j), step(ray.dir.y, j >> 1), step(ray.dir.z, j >> 2));
            let o = if j < 8 {
                ray.origin
            } else {
                Vec3::new(step(ray.origin.x, j >> 1), ray.origin.y, step(ray.origin.z, j))
            };
            let (t_min, t_max) = intervals[j % intervals.len()];
            RayQuery { ray: Ray::leaving(o, d, ray.leaves_prim), t_min, t_max }
        })
        .collect()
}

/// The queries of [`packet_of`] each ray, with the intervals that start at or after the origin (packets of
/// rays with a negative `t_min` are traced ray by ray), through the structure's group queries, against brute
/// force ray by ray. Packets traced together (their traversal work not the sum of their rays' alone) are counted
/// in [`PACKETS`].
fn compare_packets(sub: &Subject, rays: &[(Ray, RaySpec)], span: f32) -> Result<(), String> {
    let mut c = TraversalCounters::default();
    for (ray, spec) in rays {
        let iv: Vec<_> =
            intervals(&sub.reference, &sub.g, ray, span, spec).into_iter().filter(|iv| iv.0 >= 0.0).collect();
        if iv.is_empty() {
            continue;
        }
        let queries = packet_of(ray, &iv);
        let mut closest = vec![None; queries.len()];
        let mut any = vec![false; queries.len()];
        let (mut together, mut alone) = (TraversalCounters::default(), TraversalCounters::default());
        sub.accel.closest_hits(&sub.g, &queries, &mut closest, &mut together);
        sub.accel.any_hits(&sub.g, &queries, &mut any, &mut c);
        for (q, (got, hit)) in queries.iter().zip(closest.iter().zip(&any)) {
            let want = sub.reference.closest_hit(&sub.g, &q.ray, q.t_min, q.t_max, &mut c);
            sub.accel.closest_hit(&sub.g, &q.ray, q.t_min, q.t_max, &mut alone);
            let describe = || {
                format!(
                    "origin {:?} dir {:?} (bits {:?} / {:?}), interval ({:e}, {:e})",
                    q.ray.origin,
                    q.ray.dir,
                    q.ray.origin.to_array().map(f32::to_bits),
                    q.ray.dir.to_array().map(f32::to_bits),
                    q.t_min,
                    q.t_max
                )
            };
            if want != *got {
                return Err(format!("{}: packet closest hit {got:?}, brute force {want:?}; {}", sub.label, describe()));
            }
            let w = sub.reference.any_hit(&sub.g, &q.ray, q.t_min, q.t_max, &mut c);
            if w != *hit {
                return Err(format!("{}: packet any hit {hit}, brute force {w}; {}", sub.label, describe()));
            }
            QUERIES.fetch_add(2, Ordering::Relaxed);
        }
        if together != alone {
            PACKETS.set(PACKETS.get() + 1);
        }
    }
    Ok(())
}

thread_local! {
    /// Packets of [`compare_packets`] the structures traced together, on this test's thread.
    static PACKETS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// The planes rays are laid in: the kd-tree's splits and the grid's cell planes (default parameters).
fn planes(g: &Geometry) -> Vec<(usize, f32)> {
    let p = AccelParams::default();
    let mut out = KdTree::build(g, &p).map(|kd| kd.split_planes()).unwrap_or_default();
    if let Ok(grid) = UniformGrid::build(g, &p) {
        for (axis, ps) in grid.cell_planes().into_iter().enumerate() {
            out.extend(ps.into_iter().map(|x| (axis, x)));
        }
    }
    out
}

/// A case: a scene family at a scale and offset, and its rays.
#[derive(Clone, Debug)]
struct Case {
    family: usize,
    n: usize,
    seed: u64,
    scale: i32,
    offset: i32,
    /// The family's triangles alone: the set the BVHs hand whole leaves to, tested in packs.
    triangles_only: bool,
    rays: Vec<RaySpec>,
}

fn case() -> impl Strategy<Value = Case> {
    (
        0..FAMILIES.len(),
        1usize..40,
        any::<u64>(),
        -60i32..=56,
        0i32..4,
        any::<bool>(),
        prop::collection::vec(ray_spec(), 1..16),
    )
        .prop_map(|(family, n, seed, scale, offset, triangles_only, rays)| Case {
            family,
            n,
            seed,
            scale,
            offset,
            triangles_only,
            rays,
        })
}

/// The scene of a case, or `None` outside the supported range.
fn case_scene(c: &Case) -> Option<Geometry> {
    // Offsets of 0, a few sizes, and a thousand and a million sizes (where coordinates dwarf the features).
    let off = [0.0, 3.25, 1000.5, 1_048_576.0][c.offset as usize % 4];
    let mut g = scaled(FAMILIES[c.family], c.n, c.seed, c.scale, v(off, -off * 0.5, off * 0.25));
    if c.triangles_only {
        g = geometry(Vec::new(), g.triangles);
        g.pack_policy = raylab::scene::PackPolicy::Always;
    }
    (g.primitive_count() > 0 && in_range(&g)).then_some(g)
}

/// The structures with their own group queries (packets); the others answer them ray by ray.
const PACKET_STRUCTURES: &[&str] = &["bvh", "lbvh"];

/// Checks a case on the given configurations (and, for the defaults and for every configuration on triangles
/// alone, in leaf order, where the BVHs test packs of triangles).
fn check_case(c: &Case, configs: &[(&'static str, Vec<String>)]) -> Result<(), String> {
    let Some(g) = case_scene(c) else { return Ok(()) };
    let bb = g.bounds();
    let ps = planes(&g);
    let rays: Vec<(Ray, RaySpec)> = c.rays.iter().filter_map(|s| make_ray(&g, &bb, &ps, s).map(|r| (r, *s))).collect();
    for (name, params) in configs {
        let variants: &[bool] = if params.is_empty() || c.triangles_only { &[false, true] } else { &[false] };
        for &remapped in variants {
            let sub = subject(&g, name, params, remapped)?;
            for (ray, spec) in &rays {
                let span = bb.extent().length() / ray.dir.length();
                compare(&sub, &[(*ray, *spec)], span)?;
                if PACKET_STRUCTURES.contains(name) {
                    compare_packets(&sub, &[(*ray, *spec)], span)?;
                }
            }
        }
    }
    Ok(())
}

/// Runs a property over `default_cases` cases (or `RAYLAB_ACCEL_CASES`) from a fixed seed (or
/// `RAYLAB_ACCEL_SEED`), checking each case on the configurations `configs` picks for it, and prints the
/// number of queries compared.
fn run<S: Strategy<Value = Case>>(
    name: &str,
    default_cases: u32,
    strategy: S,
    configs: impl Fn(&Case) -> Vec<(&'static str, Vec<String>)>,
) -> u64 {
    let cases = std::env::var("RAYLAB_ACCEL_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(default_cases);
    let seed: u64 = std::env::var("RAYLAB_ACCEL_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(13);
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    let tag = &name.as_bytes()[..name.len().min(24)];
    key[8..8 + tag.len()].copy_from_slice(tag);
    let config = Config { cases, failure_persistence: None, ..Config::default() };
    let mut runner = TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &key));
    let (before, packets) = (QUERIES.load(Ordering::Relaxed), PACKETS.get());
    let result = runner.run(&strategy, |c| check_case(&c, &configs(&c)).map_err(TestCaseError::fail));
    let packets = PACKETS.get() - packets;
    eprintln!(
        "{name}: {cases} cases, {} queries compared, {packets} packets traced together",
        QUERIES.load(Ordering::Relaxed) - before
    );
    if let Err(e) = result {
        panic!("{name}: {e}");
    }
    packets
}

/// Defaults of every structure, plus one variation of each structure's parameters, picked by the case.
fn rotating_configs(seed: u64) -> Vec<(&'static str, Vec<String>)> {
    let all = configurations();
    let mut out: Vec<_> = all.iter().filter(|(_, p)| p.is_empty()).cloned().collect();
    for &name in accel::NAMES {
        let variations: Vec<_> = all.iter().filter(|(n, p)| *n == name && !p.is_empty()).collect();
        if !variations.is_empty() {
            out.push(variations[(seed % variations.len() as u64) as usize].clone());
        }
    }
    out
}

/// The configurations rotate with the case's seed, so a failure shrinks with the configuration it needs.
#[test]
fn adversarial_scenes_and_rays_agree_with_brute_force() {
    let packets = run("adversarial_scenes_and_rays_agree_with_brute_force", 48, case(), |c| rotating_configs(c.seed));
    assert!(packets > 0, "no packet was traced as one");
}

/// The structures with SIMD paths (the BVHs) on the same adversarial cases under every path this processor has.
/// (Other tests running meanwhile take whichever path is set: every path must answer exactly, so they pass
/// on any.)
#[test]
fn every_simd_path_agrees_with_brute_force() {
    let configs: Vec<_> = configurations().into_iter().filter(|(n, _)| *n == "bvh" || *n == "lbvh").collect();
    for path in accel::simd::available() {
        accel::simd::force(path).unwrap();
        eprintln!("SIMD path {}", path.name());
        let packets = run("every_simd_path_agrees_with_brute_force", 24, case(), |c| {
            let mut v: Vec<_> = configs.iter().filter(|(_, p)| p.is_empty()).cloned().collect();
            let varied: Vec<_> = configs.iter().filter(|(_, p)| !p.is_empty()).collect();
            if !varied.is_empty() {
                v.push(varied[(c.seed % varied.len() as u64) as usize].clone());
            }
            v
        });
        assert!(packets > 0, "{}: no packet was traced as one", path.name());
    }
}

/// Every configuration of every structure (each parameter key at its test values) on one case of every family,
/// at three scales: the coverage of the parameters does not depend on the random cases.
#[test]
fn every_parameter_of_every_structure_on_every_family() {
    let configs = configurations();
    let rays: Vec<RaySpec> = (0..RAY_KINDS)
        .flat_map(|kind| {
            (0..2u8).map(move |k| RaySpec {
                kind,
                prim: u16::from(k) * 7 + u16::from(kind),
                feature: k * 13 + kind,
                a: 0.3 - 0.2 * f32::from(k),
                b: -0.45 + 0.3 * f32::from(k),
                c: 0.7 - 0.35 * f32::from(k),
                zero: k.wrapping_mul(37).wrapping_add(kind),
                dir_exp: k as i8 - 2,
            })
        })
        .collect();
    for family in 0..FAMILIES.len() {
        for (scale, offset, triangles_only) in [(0, 0, false), (-40, 1, false), (37, 2, false), (0, 3, true)] {
            let (n, seed) = (9 + family, family as u64 * 101 + 5);
            let c = Case { family, n, seed, scale, offset, triangles_only, rays: rays.clone() };
            if let Err(e) = check_case(&c, &configs) {
                panic!("{e}\n{c:?}");
            }
        }
    }
}

/// The same rays on the default configurations only, at the extremes of the supported range.
#[test]
fn the_ends_of_the_supported_range() {
    let defaults = || configurations().into_iter().filter(|(_, p)| p.is_empty()).collect();
    let scale = prop_oneof![Just(-60i32), Just(-59), Just(55), Just(56)];
    let strategy =
        (0..FAMILIES.len(), 1usize..24, any::<u64>(), scale, 0i32..2, prop::collection::vec(ray_spec(), 1..12))
            .prop_map(|(family, n, seed, scale, offset, rays)| Case {
                family,
                n,
                seed,
                scale,
                offset,
                triangles_only: seed % 2 == 0,
                rays,
            });
    run("the_ends_of_the_supported_range", 24, strategy, |_| defaults());
}

/// Every registered structure (defaults) answers `ray` over `(t_min, t_max)` as brute force does, and that
/// answer is `expected` (a hit's `t` within `1e-6` relative, or none).
fn assert_known(g: &Geometry, ray: &Ray, t_min: f32, t_max: f32, expected: Option<f32>) {
    let mut c = TraversalCounters::default();
    let bf = BruteForce::build(g, &AccelParams::default()).unwrap();
    let want = bf.closest_hit(g, ray, t_min, t_max, &mut c);
    match (want, expected) {
        (Some(h), Some(t)) => assert!((h.t - t).abs() <= 1e-6 * t.abs().max(1e-30), "brute force {h:?}, expected {t}"),
        (None, None) => {}
        _ => panic!("brute force {want:?}, expected {expected:?}"),
    }
    for name in accel::NAMES {
        let a = accel::build(name, g, &AccelParams::default()).unwrap();
        assert_eq!(a.closest_hit(g, ray, t_min, t_max, &mut c), want, "{name}: closest hit of {ray:?}");
        assert_eq!(a.any_hit(g, ray, t_min, t_max, &mut c), want.is_some(), "{name}: any hit of {ray:?}");
    }
}

/// A ray lying in the root box's min face (`d.x = 0`, origin on `x = 0`) meets a unit-cube mesh at its edge:
/// the slab test's `0 · ∞` must not cull the box. The same in the max face, and with `-0`.
#[test]
fn ray_in_the_min_face_of_the_scene_box() {
    let mut t = Vec::new();
    box_mesh(Vec3::ZERO, Vec3::ONE, false, &mut t);
    let g = geometry(vec![], t);
    for (x, zero) in [(0.0, 0.0), (0.0, -0.0), (1.0, 0.0), (1.0, -0.0)] {
        assert_known(&g, &Ray::new(v(x, 0.5, -1.0), v(zero, 0.0, 1.0)), 0.0, f32::INFINITY, Some(1.0));
    }
}

/// A direction component of `7·2⁻¹⁴⁹` in a unit scene: its reciprocal overflows, and the grid's plane parameters
/// must not become `∞ − ∞`.
#[test]
fn subnormal_direction_component() {
    let g = geometry(vec![Sphere::new(v(3.0, 3.0, -3.0), 2.0), Sphere::new(v(-4.0, 5.0, 5.0), 0.5)], vec![]);
    let ray = Ray::new(v(-30.45, 3.19, -15.15), v(0.911, 7.0 * 1.4e-45, 0.383));
    let mut c = TraversalCounters::default();
    let want =
        BruteForce::build(&g, &AccelParams::default()).unwrap().closest_hit(&g, &ray, 0.0, f32::INFINITY, &mut c);
    assert_eq!(want.map(|h| h.prim), Some(0));
    assert_known(&g, &ray, 0.0, f32::INFINITY, want.map(|h| h.t));
}

/// A ray from the centre of a sphere of radius 10⁻⁸ at x = 1, along +x, with `t_min = 10⁻³⁰`: the sphere's box
/// must contain the sphere (rounded outward), or the hit at the surface lies outside it.
#[test]
fn ray_from_the_centre_of_a_tiny_sphere() {
    let g = geometry(vec![Sphere::new(v(1.0, 0.0, 0.0), 1e-8)], vec![]);
    assert_known(&g, &Ray::new(v(1.0, 0.0, 0.0), Vec3::X), 1e-30, f32::INFINITY, Some(1e-8));
}

/// A negative `t_min` finds the triangle behind the origin (at `t = −2`), in every structure.
#[test]
fn negative_t_min_finds_what_lies_behind() {
    let tri = Triangle::new(v(-1.0, -1.0, -2.0), v(1.0, -1.0, -2.0), v(0.0, 1.0, -2.0));
    let g = geometry(vec![], vec![tri]);
    let ray = Ray::new(Vec3::ZERO, Vec3::Z);
    assert_known(&g, &ray, -10.0, f32::INFINITY, Some(-2.0));
    assert_known(&g, &ray, 0.0, f32::INFINITY, None);
    assert_known(&g, &ray, -10.0, -3.0, None);
}

/// Rays from ten million units away into a unit scene of small spheres and triangles: the grid's entry point
/// and walk round by about `|origin|·u`, far more than its cells' margin.
#[test]
fn origins_ten_million_units_away() {
    let mut r = Rng(77);
    let spheres: Vec<Sphere> = (0..60).map(|_| Sphere::new(r.vec(1.0), r.range(0.01, 0.1))).collect();
    let triangles: Vec<Triangle> = (0..40)
        .map(|_| {
            let a = r.vec(1.0);
            Triangle::new(a, a + r.vec(0.1), a + r.vec(0.1))
        })
        .collect();
    let g = geometry(spheres, triangles);
    let configs: Vec<_> = configurations().into_iter().filter(|(_, p)| p.is_empty()).collect();
    let mut c = TraversalCounters::default();
    let mut hits = 0;
    for (name, params) in &configs {
        let sub = subject(&g, name, params, false).unwrap();
        for k in 0..400u32 {
            let i = k as usize % g.primitive_count();
            let target = feature_point(&g, i, (k % 5) as u8, 0.3, -0.2, Vec3::X);
            let origin = target - unit((k as f32 * 0.37).sin(), (k as f32 * 0.91).cos(), 0.5) * 1e7;
            let ray = Ray::new(origin, target - origin);
            hits += usize::from(sub.reference.closest_hit(&sub.g, &ray, 0.0, f32::INFINITY, &mut c).is_some());
            let spec = RaySpec { kind: 7, prim: 0, feature: 0, a: 0.5, b: 0.5, c: 0.5, zero: 0, dir_exp: 0 };
            if let Err(e) = compare(&sub, &[(ray, spec)], 2.0 / ray.dir.length()) {
                panic!("{e}");
            }
        }
    }
    assert!(hits > 1000, "only {hits} of the far rays hit anything");
}

/// Rays outside the supported range (NaN or infinite directions and origins, a zero direction, NaN or reversed
/// intervals) get some answer from every structure, never a panic or an endless walk.
#[test]
fn rays_outside_the_supported_range_do_not_panic() {
    let (nan, inf) = (f32::NAN, f32::INFINITY);
    let dirs = [v(nan, 0.0, 1.0), v(nan, nan, nan), v(inf, 1.0, 0.0), v(inf, inf, inf), v(-inf, 0.0, 0.0), Vec3::ZERO];
    let origins = [v(0.0, 0.0, -5.0), v(nan, 0.0, 0.0), v(inf, 0.0, -5.0), v(-inf, -inf, -inf), v(1e30, 0.0, 0.0)];
    let intervals = [(0.0, inf), (f32::NEG_INFINITY, inf), (nan, inf), (0.0, nan), (5.0, 1.0), (inf, inf)];
    for family in FAMILIES {
        let (s, t) = unit_scene(family, 12, 3);
        let g = geometry(s, t);
        for name in accel::NAMES {
            let a = accel::build(name, &g, &AccelParams::default()).unwrap();
            let mut c = TraversalCounters::default();
            for o in origins {
                for d in dirs.iter().chain(&[v(0.3, -0.2, 1.0)]) {
                    let ray = Ray::new(o, *d);
                    for (lo, hi) in intervals {
                        let _ = a.closest_hit(&g, &ray, lo, hi, &mut c);
                        let _ = a.any_hit(&g, &ray, lo, hi, &mut c);
                    }
                }
            }
        }
    }
}

/// A case the suite shrank to: a ray from a corner of a zero-radius sphere's box, at scale 2⁻⁶⁰, where `|l|²`
/// underflowed and the sphere was "hit" off its box.
#[test]
fn zero_radius_sphere_at_the_small_end_of_the_range() {
    let ray = RaySpec { kind: 4, prim: 21181, feature: 14, a: 0.0, b: 0.5821558, c: -0.91991997, zero: 64, dir_exp: 0 };
    let c = Case {
        family: 8,
        n: 23,
        seed: 3986674065438443,
        scale: -60,
        offset: 0,
        triangles_only: false,
        rays: vec![ray],
    };
    let configs: Vec<_> = configurations().into_iter().filter(|(_, p)| p.is_empty()).collect();
    if let Err(e) = check_case(&c, &configs) {
        panic!("{e}");
    }
}
