//! Unit tests of the kd-tree's build and traversal.

use super::*;
use crate::accel::BruteForce;
use crate::geometry::{Mesh, Sphere, Triangle};
use crate::render::Rng;
use crate::scene::Geometry;

fn scene(spheres: Vec<Sphere>, triangles: Vec<Triangle>) -> Geometry {
    Geometry::from_primitives(spheres, triangles)
}

fn rng(seed: u64) -> Rng {
    Rng::for_sample(seed, 0, 0xdead_beef)
}

fn uniform(r: &mut Rng, lo: f32, hi: f32) -> f32 {
    lo + (hi - lo) * r.next_f32()
}

fn point(r: &mut Rng, lo: f32, hi: f32) -> Vec3 {
    Vec3::new(uniform(r, lo, hi), uniform(r, lo, hi), uniform(r, lo, hi))
}

fn direction(r: &mut Rng) -> Vec3 {
    loop {
        let d = point(r, -1.0, 1.0);
        if d.length_squared() > 1e-4 && d.length_squared() <= 1.0 {
            return d.normalize();
        }
    }
}

fn build(g: &Geometry, params: &[&str]) -> KdTree {
    let p = AccelParams::parse(params).unwrap();
    p.check_known("kdtree", KdTree::PARAMS).unwrap();
    let kd = KdTree::build(g, &p).unwrap();
    Accelerator::<Geometry>::validate(&kd, g).unwrap();
    kd
}

/// A query: ray, t_min, t_max.
type Query = (Ray, f32, f32);

/// Compares closest and any hit against brute force for every query; returns the number of ties (a
/// different primitive at the same distance).
fn compare(g: &Geometry, kd: &KdTree, queries: &[Query], what: &str) -> usize {
    let bf = BruteForce::build(g, &AccelParams::default()).unwrap();
    let mut c = TraversalCounters::default();
    let mut ties = 0;
    let mut hits = 0;
    for (k, (ray, t0, t1)) in queries.iter().enumerate() {
        let want = bf.closest_hit(g, ray, *t0, *t1, &mut c);
        let got = kd.closest_hit(g, ray, *t0, *t1, &mut c);
        match (want, got) {
            (None, None) => {}
            (Some(w), Some(h)) => {
                hits += 1;
                let tol = 1e-5 * w.t.abs().max(h.t.abs());
                assert!(
                    (w.t - h.t).abs() <= tol,
                    "{what}: query {k} {ray:?} [{t0}, {t1}]: brute force {w:?}, kdtree {h:?}"
                );
                if w.prim != h.prim {
                    ties += 1;
                } else {
                    assert_eq!(w, h, "{what}: query {k}: same primitive, different hit");
                }
            }
            (w, h) => panic!("{what}: query {k} {ray:?} [{t0}, {t1}]: brute force {w:?}, kdtree {h:?}"),
        }
        let want_any = bf.any_hit(g, ray, *t0, *t1, &mut c);
        let got_any = kd.any_hit(g, ray, *t0, *t1, &mut c);
        assert_eq!(want_any, got_any, "{what}: any-hit of query {k} {ray:?} [{t0}, {t1}]");
    }
    // A scene where nothing is hit tests nothing; the callers' scenes are built to be hit.
    assert!(queries.is_empty() || g.is_empty() || hits > 0, "{what}: no query hit anything");
    ties
}

/// Queries of every kind for a scene: from outside towards its primitives, from inside spheres and from
/// their surfaces, axis-parallel (zero direction components), grazing spheres and triangle edges, lying in
/// and crossing the tree's split planes exactly, with and without finite intervals.
fn queries(g: &Geometry, kd: &KdTree, seed: u64, count: usize) -> Vec<Query> {
    let mut r = rng(seed);
    let b = g.bounds();
    let (center, size) = if b.is_empty() { (Vec3::ZERO, 1.0) } else { (b.center(), b.extent().max_element()) };
    let size = size.max(1e-3);
    let target = |r: &mut Rng| -> Vec3 {
        let n = g.primitive_count() as u32;
        if n == 0 {
            return center;
        }
        let i = r.next_u32() % n;
        let pb = PrimitiveSet::bounds(g, i);
        if pb.is_empty() || !pb.min.is_finite() || !pb.max.is_finite() {
            return center;
        }
        pb.min + (pb.max - pb.min) * Vec3::new(r.next_f32(), r.next_f32(), r.next_f32())
    };
    let axes = [Vec3::X, Vec3::Y, Vec3::Z, -Vec3::X, -Vec3::Y, -Vec3::Z];
    let splits: Vec<(usize, f32)> = kd.nodes.iter().filter(|n| !n.is_leaf()).map(|n| (n.axis(), n.split())).collect();
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        let kind = r.next_u32() % 10;
        let (o, d) = match kind {
            // From outside, at a primitive.
            0 | 1 => {
                let o = center + direction(&mut r) * size * 2.0;
                (o, target(&mut r) - o)
            }
            // From anywhere inside the bounds, any direction.
            2 => (center + point(&mut r, -0.5, 0.5) * size, direction(&mut r)),
            // Axis-parallel through a primitive.
            3 => {
                let d = axes[(r.next_u32() % 6) as usize];
                let t = target(&mut r);
                (t - d * size * 2.0, d)
            }
            // One zero direction component.
            4 => {
                let mut d = direction(&mut r);
                d[(r.next_u32() % 3) as usize] = 0.0;
                let t = target(&mut r);
                (t - d * size, d)
            }
            // From inside a sphere, or from its surface (as shadow and reflection rays start).
            5 if !g.spheres.is_empty() => {
                let s = g.spheres[(r.next_u32() as usize) % g.spheres.len()];
                let dir = direction(&mut r);
                let o = if r.next_u32().is_multiple_of(2) {
                    s.center + dir * s.radius * r.next_f32()
                } else {
                    s.center + dir * s.radius
                };
                (o, direction(&mut r))
            }
            // Grazing a sphere's silhouette.
            6 if !g.spheres.is_empty() => {
                let s = g.spheres[(r.next_u32() as usize) % g.spheres.len()];
                let d = direction(&mut r);
                let u = d.any_orthonormal_vector();
                let p = s.center + u * s.radius;
                (p - d * size * 2.0, d)
            }
            // At a triangle's vertex or edge.
            6 | 7 if !g.triangles.is_empty() => {
                let t = g.triangles[(r.next_u32() as usize) % g.triangles.len()];
                let (a, bb) = (t.v[(r.next_u32() % 3) as usize], t.v[(r.next_u32() % 3) as usize]);
                let p = if r.next_u32().is_multiple_of(2) { a } else { (a + bb) * 0.5 };
                let o = center + direction(&mut r) * size * 2.0;
                (o, p - o)
            }
            // Lying in a split plane (zero component, origin on the plane), or crossing one at a target.
            8 | 9 if !splits.is_empty() => {
                let (axis, pos) = splits[(r.next_u32() as usize) % splits.len()];
                let mut t = target(&mut r);
                t[axis] = pos;
                let mut d =
                    if r.next_u32().is_multiple_of(3) { axes[(r.next_u32() % 6) as usize] } else { direction(&mut r) };
                if kind == 8 {
                    d[axis] = 0.0;
                    if d == Vec3::ZERO {
                        d[(axis + 1) % 3] = 1.0;
                    }
                    (t - d * size * 2.0, d)
                } else {
                    (t, d)
                }
            }
            _ => {
                let o = center + direction(&mut r) * size * 2.0;
                (o, target(&mut r) - o)
            }
        };
        if d == Vec3::ZERO || !d.is_finite() {
            continue;
        }
        let ray = Ray::new(o, d);
        // Mostly the whole ray, sometimes a segment (shadow rays) or a negative t_min.
        let (t0, t1) = match r.next_u32() % 6 {
            0 => (0.0, uniform(&mut r, 0.0, 3.0)),
            1 => (uniform(&mut r, 0.0, 1.0), uniform(&mut r, 1.0, 4.0)),
            2 => (-uniform(&mut r, 0.0, 1.0), f32::INFINITY),
            _ => (0.0, f32::INFINITY),
        };
        out.push((ray, t0, t1));
    }
    out
}

fn check(g: &Geometry, what: &str, seed: u64, count: usize) {
    for params in [&[][..], &["leaf_size=4"], &["traversal_cost=0.01", "empty_bonus=0.9"], &["max_depth=4"]] {
        let kd = build(g, params);
        let q = queries(g, &kd, seed, count);
        let ties = compare(g, &kd, &q, &format!("{what} {params:?}"));
        assert!(ties * 100 <= q.len(), "{what}: {ties} ties in {} queries", q.len());
    }
}

fn random_spheres(r: &mut Rng, n: usize, rmin: f32, rmax: f32) -> Vec<Sphere> {
    (0..n).map(|_| Sphere::new(point(r, -1.0, 1.0), uniform(r, rmin, rmax))).collect()
}

fn random_triangles(r: &mut Rng, n: usize, size: f32) -> Vec<Triangle> {
    (0..n)
        .map(|_| {
            let a = point(r, -1.0, 1.0);
            Triangle::new(a, a + point(r, -size, size), a + point(r, -size, size))
        })
        .collect()
}

#[test]
fn node_is_eight_bytes() {
    assert_eq!(std::mem::size_of::<Node>(), 8);
    let n = Node::interior(2, -1.5, 12345);
    assert!(!n.is_leaf());
    assert_eq!((n.axis(), n.split(), n.above()), (2, -1.5, 12345));
    let l = Node::leaf(7, 99);
    assert!(l.is_leaf());
    assert_eq!((l.count(), l.data), (7, 99));
}

#[test]
fn random_spheres_match_brute_force() {
    for seed in 0..4 {
        let mut r = rng(seed);
        let g = scene(random_spheres(&mut r, 400, 0.01, 0.15), vec![]);
        check(&g, "uniform spheres", seed, 1500);
    }
}

#[test]
fn clustered_and_mixed_size_spheres_match_brute_force() {
    let mut r = rng(10);
    let mut s = Vec::new();
    for _ in 0..8 {
        let c = point(&mut r, -1.0, 1.0);
        for _ in 0..60 {
            s.push(Sphere::new(c + point(&mut r, -0.05, 0.05), uniform(&mut r, 0.001, 0.02)));
        }
    }
    // Huge and tiny together: a sphere containing everything, one far away, specks.
    s.push(Sphere::new(Vec3::ZERO, 50.0));
    s.push(Sphere::new(Vec3::new(1000.0, 0.0, 0.0), 300.0));
    s.extend((0..50).map(|_| Sphere::new(point(&mut r, -1.0, 1.0), 1e-4)));
    let g = scene(s, vec![]);
    check(&g, "clustered", 10, 3000);
}

#[test]
fn random_triangles_match_brute_force() {
    for seed in 20..23 {
        let mut r = rng(seed);
        let mut t = random_triangles(&mut r, 500, 0.2);
        // Long slivers across the scene: their boxes overlap many cells the triangles do not reach, so
        // perfect splits drop them there.
        t.extend((0..40).map(|_| {
            let a = point(&mut r, -1.0, 1.0);
            let b = point(&mut r, -1.0, 1.0);
            Triangle::new(a, b, b + point(&mut r, -0.01, 0.01))
        }));
        let g = scene(vec![], t);
        check(&g, "triangles", seed, 1500);
    }
}

#[test]
fn crossing_slivers_stay_bounded() {
    // Long thin triangles through the whole scene in all directions: their boxes overlap nearly everything,
    // so references could multiply; the budget and the SAH keep the tree small and the build quick.
    let mut r = rng(25);
    let t: Vec<Triangle> = (0..3000)
        .map(|_| {
            let a = point(&mut r, -1.0, 1.0);
            let b = point(&mut r, -1.0, 1.0);
            Triangle::new(a, b, b + point(&mut r, -0.002, 0.002))
        })
        .collect();
    let g = scene(vec![], t);
    let kd = build(&g, &[]);
    let st = Accelerator::<Geometry>::stats(&kd);
    assert!(st.primitive_refs <= 32 * 3000, "{} references", st.primitive_refs);
    compare(&g, &kd, &queries(&g, &kd, 26, 1000), "slivers");
    let kd = build(&g, &["traversal_cost=0.001", "empty_bonus=0.99"]);
    let st = Accelerator::<Geometry>::stats(&kd);
    assert!(st.primitive_refs <= 32 * 3000, "{} references with cheap traversal", st.primitive_refs);
    compare(&g, &kd, &queries(&g, &kd, 27, 1000), "slivers, cheap traversal");
}

#[test]
fn far_from_the_origin() {
    // Coordinates around 1000 (ulp 6e-5) with spheres of a few hundredths: the padding is relative to the
    // coordinates, not to the primitive.
    let mut r = rng(35);
    let base = Vec3::splat(1000.0);
    let s: Vec<Sphere> =
        (0..400).map(|_| Sphere::new(base + point(&mut r, -1.0, 1.0), uniform(&mut r, 0.005, 0.05))).collect();
    let t = random_triangles(&mut r, 200, 0.2)
        .into_iter()
        .map(|t| Triangle::new(t.v[0] + base, t.v[1] + base, t.v[2] + base));
    let g = scene(s, t.collect());
    check(&g, "far", 35, 1500);
}

#[test]
fn spheres_and_triangles_match_brute_force() {
    let mut r = rng(30);
    let s = random_spheres(&mut r, 300, 0.01, 0.1);
    let mut t = random_triangles(&mut r, 300, 0.3);
    // An axis-aligned floor quad and a box's faces: planar in one axis, on split planes.
    let mut m = Mesh::default();
    m.push_quad(
        Vec3::new(-2.0, -2.0, -1.0),
        Vec3::new(2.0, -2.0, -1.0),
        Vec3::new(2.0, 2.0, -1.0),
        Vec3::new(-2.0, 2.0, -1.0),
    );
    m.push_quad(
        Vec3::new(0.5, -1.0, -1.0),
        Vec3::new(0.5, 1.0, -1.0),
        Vec3::new(0.5, 1.0, 1.0),
        Vec3::new(0.5, -1.0, 1.0),
    );
    t.extend((0..m.indices.len()).map(|f| m.triangle(f)));
    let g = scene(s, t);
    check(&g, "mixed", 30, 3000);
}

#[test]
fn touching_grid_spheres_and_rays_in_split_planes() {
    // Spheres of radius 0.5 on an integer grid touch their neighbours, and their boxes share faces at
    // half-integers, where the splits go; rays along those planes must see the spheres on both sides.
    let mut s = Vec::new();
    for x in 0..6 {
        for y in 0..6 {
            for z in 0..3 {
                s.push(Sphere::new(Vec3::new(x as f32, y as f32, z as f32), 0.5));
            }
        }
    }
    let g = scene(s, vec![]);
    let kd = build(&g, &[]);
    let mut q = queries(&g, &kd, 40, 2000);
    // Exact plane rays: origin on a half-integer (a box face) or integer (through centres), axis-parallel.
    let mut r = rng(41);
    for _ in 0..2000 {
        let axis = (r.next_u32() % 3) as usize;
        let mut o = Vec3::new(
            (r.next_u32() % 14) as f32 * 0.5 - 1.0,
            (r.next_u32() % 14) as f32 * 0.5 - 1.0,
            (r.next_u32() % 8) as f32 * 0.5 - 1.0,
        );
        o[axis] = if r.next_u32().is_multiple_of(2) { -3.0 } else { 9.0 };
        let mut d = Vec3::ZERO;
        d[axis] = if o[axis] < 0.0 { 1.0 } else { -1.0 };
        q.push((Ray::new(o, d), 0.0, f32::INFINITY));
    }
    compare(&g, &kd, &q, "grid");
}

#[test]
fn degenerate_scenes() {
    // None.
    let g = scene(vec![], vec![]);
    let kd = build(&g, &[]);
    let mut c = TraversalCounters::default();
    let ray = Ray::new(Vec3::ZERO, Vec3::X);
    assert!(kd.closest_hit(&g, &ray, 0.0, f32::INFINITY, &mut c).is_none());
    assert!(!kd.any_hit(&g, &ray, 0.0, f32::INFINITY, &mut c));
    let st = Accelerator::<Geometry>::stats(&kd);
    assert_eq!((st.nodes, st.leaves, st.primitive_refs), (1, 1, 0));

    // One sphere, one triangle.
    let g = scene(vec![Sphere::new(Vec3::new(0.1, 0.2, 0.3), 0.5)], vec![]);
    let kd = build(&g, &[]);
    compare(&g, &kd, &queries(&g, &kd, 50, 500), "one sphere");
    let g = scene(vec![], vec![Triangle::new(Vec3::ZERO, Vec3::X, Vec3::Y)]);
    let kd = build(&g, &[]);
    compare(&g, &kd, &queries(&g, &kd, 51, 500), "one triangle");

    // All coincident: a tiny tree, no endless splitting.
    let g = scene(vec![Sphere::new(Vec3::new(1.0, 2.0, 3.0), 0.25); 300], vec![]);
    let kd = build(&g, &[]);
    assert!(kd.nodes.len() < 16, "{} nodes for coincident spheres", kd.nodes.len());
    compare(&g, &kd, &queries(&g, &kd, 52, 500), "coincident spheres");
    let tri = Triangle::new(Vec3::ZERO, Vec3::new(1.0, 0.0, 0.5), Vec3::new(0.0, 1.0, 0.25));
    let g = scene(vec![], vec![tri; 200]);
    let kd = build(&g, &[]);
    compare(&g, &kd, &queries(&g, &kd, 53, 500), "coincident triangles");

    // All in one plane (zero thickness in z), and degenerate triangles (segments and points).
    let mut r = rng(54);
    let flat: Vec<Triangle> = (0..400)
        .map(|_| {
            let a = Vec3::new(uniform(&mut r, -1.0, 1.0), uniform(&mut r, -1.0, 1.0), 0.0);
            let e = |r: &mut Rng| Vec3::new(uniform(r, -0.1, 0.1), uniform(r, -0.1, 0.1), 0.0);
            Triangle::new(a, a + e(&mut r), a + e(&mut r))
        })
        .collect();
    let g = scene(vec![], flat);
    check(&g, "planar", 54, 1000);
    let mut t = random_triangles(&mut r, 100, 0.2);
    t.extend((0..50).map(|_| {
        let a = point(&mut r, -1.0, 1.0);
        Triangle::new(a, a, a + point(&mut r, -0.1, 0.1))
    }));
    t.extend((0..50).map(|_| {
        let a = point(&mut r, -1.0, 1.0);
        Triangle::new(a, a, a)
    }));
    let g = scene(vec![Sphere::new(Vec3::ZERO, 0.0)], t);
    check(&g, "degenerate triangles", 55, 1000);

    // Spheres in one plane: centres on z = 0.
    let s: Vec<Sphere> = (0..300)
        .map(|_| Sphere::new(Vec3::new(uniform(&mut r, -1.0, 1.0), uniform(&mut r, -1.0, 1.0), 0.0), 0.02))
        .collect();
    let g = scene(s, vec![]);
    check(&g, "spheres in a plane", 56, 1000);
}

#[test]
fn primitives_without_finite_bounds_are_still_found() {
    // A sphere with a NaN centre or an infinite one has no finite box; one of negative radius acts as its
    // magnitude (its box too).
    let mut r = rng(60);
    let mut s = random_spheres(&mut r, 100, 0.01, 0.1);
    s.push(Sphere::new(Vec3::new(0.3, 0.3, 0.3), -0.2));
    s.push(Sphere::new(Vec3::new(f32::NAN, 0.0, 0.0), 0.1));
    s.push(Sphere::new(Vec3::new(0.0, f32::INFINITY, 0.0), 0.1));
    let g = scene(s, vec![]);
    let kd = build(&g, &[]);
    assert_eq!(kd.unbounded.len(), 2);
    let mut q = queries(&g, &kd, 61, 1000);
    q.push((Ray::new(Vec3::new(0.3, 0.3, -5.0), Vec3::Z), 0.0, f32::INFINITY));
    compare(&g, &kd, &q, "unbounded");
}

#[test]
fn odd_rays_do_not_panic() {
    let mut r = rng(70);
    let g = scene(random_spheres(&mut r, 200, 0.01, 0.1), random_triangles(&mut r, 100, 0.2));
    let kd = build(&g, &[]);
    let mut c = TraversalCounters::default();
    let nan = f32::NAN;
    let inf = f32::INFINITY;
    for (o, d) in [
        (Vec3::new(nan, 0.0, 0.0), Vec3::X),
        (Vec3::ZERO, Vec3::new(nan, 1.0, 0.0)),
        (Vec3::new(inf, 0.0, 0.0), -Vec3::X),
        (Vec3::ZERO, Vec3::new(1e-40, 1e-40, 1.0)),
        (Vec3::splat(1e30), -Vec3::ONE),
        (Vec3::ZERO, Vec3::new(1e30, 0.0, 0.0)),
    ] {
        let ray = Ray::new(o, d);
        for (t0, t1) in [(0.0, inf), (nan, nan), (1.0, 0.0), (-inf, inf)] {
            let _ = kd.closest_hit(&g, &ray, t0, t1, &mut c);
            let _ = kd.any_hit(&g, &ray, t0, t1, &mut c);
        }
    }
}

#[test]
fn statistics_are_consistent() {
    let mut r = rng(80);
    let g = scene(random_spheres(&mut r, 2000, 0.005, 0.05), vec![]);
    let kd = build(&g, &[]);
    let st = Accelerator::<Geometry>::stats(&kd);
    assert_eq!(st.nodes as usize, kd.nodes.len());
    assert_eq!(st.leaves * 2 - 1, st.nodes, "a full binary tree");
    assert!(st.max_depth >= 1 && st.max_depth <= kd.config.max_depth);
    assert!(st.primitive_refs >= 2000);
    assert_eq!(st.bytes as usize, kd.nodes.len() * 8 + kd.prim_indices.len() * 4);
    let cost = st.sah_cost.unwrap();
    assert!(cost > 0.0 && cost < kd.config.intersection_cost * 2000.0, "SAH cost {cost}");
    assert!(st.avg_prims_per_leaf >= 1.0);
    // Counters count.
    let mut c = TraversalCounters::default();
    let _ = kd.closest_hit(&g, &Ray::new(Vec3::new(-3.0, 0.0, 0.0), Vec3::X), 0.0, f32::INFINITY, &mut c);
    assert!(c.nodes_visited > 0 && c.intersection_tests > 0);
}

#[test]
fn build_is_deterministic_across_thread_counts() {
    let mut r = rng(90);
    let g = scene(random_spheres(&mut r, 20_000, 0.001, 0.03), random_triangles(&mut r, 2000, 0.1));
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(|| build(&g, &[]));
    let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap().install(|| build(&g, &[]));
    assert_eq!(one.nodes, two.nodes);
    assert_eq!(one.prim_indices, two.prim_indices);
    compare(&g, &one, &queries(&g, &one, 91, 2000), "large");
}

#[test]
fn leaf_order_and_remap() {
    let mut r = rng(100);
    let g = scene(random_spheres(&mut r, 500, 0.01, 0.1), vec![]);
    let mut kd = build(&g, &[]);
    let order = Accelerator::<Geometry>::leaf_order(&kd).unwrap();
    let mut sorted = order.clone();
    sorted.sort_unstable();
    assert_eq!(sorted, (0..500).collect::<Vec<u32>>(), "each primitive once");
    let mut new_id = vec![0u32; 500];
    for (new, &old) in order.iter().enumerate() {
        new_id[old as usize] = new as u32;
    }
    let reordered = scene(order.iter().map(|&i| g.spheres[i as usize]).collect(), vec![]);
    Accelerator::<Geometry>::remap_primitives(&mut kd, &new_id);
    Accelerator::<Geometry>::validate(&kd, &reordered).unwrap();
    compare(&reordered, &kd, &queries(&reordered, &kd, 101, 1000), "remapped");
}

#[test]
fn sphereflake_matches_brute_force() {
    // The benchmark scene at a small level: nine children touching each parent, and a floor quad.
    let defines = crate::scene::Defines::parse(&["level=3"]).unwrap();
    let s = crate::scene::builtin::build("sphereflake", &defines).unwrap();
    let rs = crate::scene::RenderScene::build(s, "none", &AccelParams::default()).unwrap();
    let g = rs.geometry;
    let kd = build(&g, &[]);
    compare(&g, &kd, &queries(&g, &kd, 110, 5000), "sphereflake");
}

#[test]
fn parameters_are_checked() {
    let g = scene(vec![Sphere::new(Vec3::ZERO, 1.0)], vec![]);
    let bad = |kv: &str| crate::accel::build("kdtree", &g, &AccelParams::parse(&[kv]).unwrap()).is_err();
    assert!(bad("nonsense=1"));
    assert!(bad("traversal_cost=-1"));
    assert!(bad("empty_bonus=1.5"));
    assert!(bad("max_depth=100"));
    assert!(bad("leaf_size=0"));
    assert!(bad("intersection_cost=nan"));
    assert!(!bad("max_depth=12"));
}
