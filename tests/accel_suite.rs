//! The shared structure suite: queries each structure's own tests once stressed for it alone, run for every
//! registered structure (`accel::NAMES`) on scenes large enough for deep trees and parallel builds, each answer
//! compared with brute force's exactly (the same primitive at the same `t`, the same any-hit answer):
//!
//! - rays lying in the planes where splits, box faces and grid cells fall (a lattice of touching spheres and
//!   squares lying in those planes), along the edges where four boxes meet and through the corners of eight;
//! - `t_min > 0`: peeling a ray through every surface it crosses, each query starting at the previous hit;
//! - origins on primitive surfaces: rays leaving a hit point in every direction, with and without
//!   [`Ray::leaving`];
//! - the build on 1, 2 and 3 threads: the same leaf order, statistics and traversal work, ray by ray;
//! - leaf-order remapping: the leaf order is a permutation, the scene reordered into it answers as before, and
//!   a permutation followed by its inverse gives back the original answers and work.
//!
//! The small adversarial scenes of every family and scale are in `accel_adversarial.rs`.

use raylab::accel::{self, AccelParams, Accelerator, BruteForce, Build, TraversalCounters};
use raylab::geometry::{Ray, Sphere, Triangle, Vec3};
use raylab::scene::Geometry;

/// A small reproducible generator (SplitMix64).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn f(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }

    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.f()
    }

    fn index(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }

    fn point(&mut self, lo: f32, hi: f32) -> Vec3 {
        Vec3::new(self.range(lo, hi), self.range(lo, hi), self.range(lo, hi))
    }

    fn dir(&mut self) -> Vec3 {
        loop {
            let d = self.point(-1.0, 1.0);
            if d.length_squared() > 1e-4 && d.length_squared() <= 1.0 {
                return d.normalize();
            }
        }
    }
}

fn geometry(spheres: Vec<Sphere>, triangles: Vec<Triangle>) -> Geometry {
    Geometry::from_primitives(spheres, triangles)
}

/// Random spheres and triangles of mixed sizes in a cube: past the structures' parallel-build thresholds.
fn large_scene(seed: u64, spheres: usize, triangles: usize) -> Geometry {
    let mut r = Rng(seed);
    let s = (0..spheres).map(|_| Sphere::new(r.point(-10.0, 10.0), r.range(0.01, 0.2))).collect();
    let t = (0..triangles)
        .map(|_| {
            let a = r.point(-10.0, 10.0);
            Triangle::new(a, a + r.point(-0.8, 0.8), a + r.point(-0.8, 0.8))
        })
        .collect();
    geometry(s, t)
}

/// Spheres of radius 0.5 on the integer lattice `n × n × m`, touching their neighbours, their boxes sharing
/// faces on the half-integer planes, and two triangles (a square over the whole lattice) lying in each
/// half-integer z plane.
fn lattice(n: usize, m: usize) -> Geometry {
    let mut s = Vec::new();
    for z in 0..m {
        for y in 0..n {
            for x in 0..n {
                s.push(Sphere::new(Vec3::new(x as f32, y as f32, z as f32), 0.5));
            }
        }
    }
    let mut t = Vec::new();
    let (a, b) = (-0.5, n as f32 - 0.5);
    for k in 0..=m {
        let z = k as f32 - 0.5;
        t.push(Triangle::new(Vec3::new(a, a, z), Vec3::new(b, a, z), Vec3::new(b, b, z)));
        t.push(Triangle::new(Vec3::new(a, a, z), Vec3::new(b, b, z), Vec3::new(a, b, z)));
    }
    geometry(s, t)
}

/// Every registered structure with its default parameters, validated.
fn build_all(g: &Geometry) -> Vec<(&'static str, Box<dyn Accelerator<Geometry>>)> {
    let p = AccelParams::default();
    accel::NAMES
        .iter()
        .map(|&name| {
            let a = accel::build(name, g, &p).unwrap_or_else(|e| panic!("{name}: build failed: {e}"));
            a.validate(g).unwrap_or_else(|e| panic!("{name}: invalid after build: {e}"));
            (name, a)
        })
        .collect()
}

type Structures<'a> = [(&'static str, &'a dyn Accelerator<Geometry>)];

/// Closest and any hit of every structure on `[t_min, t_max]` equal brute force's.
fn agree(structures: &Structures, bf: &BruteForce, g: &Geometry, ray: &Ray, t_min: f32, t_max: f32) {
    let mut c = TraversalCounters::default();
    let want = bf.closest_hit(g, ray, t_min, t_max, &mut c);
    let any = bf.any_hit(g, ray, t_min, t_max, &mut c);
    for (name, a) in structures {
        let got = a.closest_hit(g, ray, t_min, t_max, &mut c);
        assert_eq!(got, want, "{name}: closest hit on {ray:?}, [{t_min:e}, {t_max:e}]");
        assert_eq!(a.any_hit(g, ray, t_min, t_max, &mut c), any, "{name}: any hit on {ray:?}, [{t_min:e}, {t_max:e}]");
    }
}

/// Every structure answers as brute force does on the whole line, then peeled: each query from the last hit
/// (`t_min > 0`), until the ray leaves the scene; and bounded just short of and at each hit.
fn agree_peeling(structures: &Structures, bf: &BruteForce, g: &Geometry, ray: &Ray) {
    let mut c = TraversalCounters::default();
    let mut t = 0.0;
    for _ in 0..32 {
        let hit = bf.closest_hit(g, ray, t, f32::INFINITY, &mut c);
        agree(structures, bf, g, ray, t, f32::INFINITY);
        if let Some(h) = hit {
            agree(structures, bf, g, ray, t, h.t);
            agree(structures, bf, g, ray, t, h.t * (1.0 - 1e-6));
        }
        match hit {
            Some(h) if h.t > t => t = h.t,
            _ => break,
        }
    }
}

#[test]
fn rays_in_split_planes_and_along_cell_boundaries() {
    let n = 6;
    for g in [lattice(n, 3), geometry(lattice(n, 3).spheres, vec![])] {
        let bf = BruteForce::build(&g, &AccelParams::default()).unwrap();
        let built = build_all(&g);
        let structures: Vec<_> = built.iter().map(|(n, a)| (*n, a.as_ref())).collect();
        let plane = |i: usize| i as f32 - 0.5;
        let mut r = Rng(7);
        let far = n as f32 + 2.0;
        for i in 0..=n {
            for j in 0..=n {
                // Axis-parallel, both ways: along an edge where four boxes meet, and in a face plane through
                // sphere centres.
                for axis in 0..3 {
                    for sign in [1.0f32, -1.0] {
                        let mut d = Vec3::ZERO;
                        d[axis] = sign;
                        for (u, w) in [(plane(i), plane(j)), (plane(i), j as f32), (i as f32, plane(j))] {
                            let mut o = Vec3::ZERO;
                            o[axis] = if sign > 0.0 { -3.0 } else { far };
                            o[(axis + 1) % 3] = u;
                            o[(axis + 2) % 3] = w;
                            agree_peeling(&structures, &bf, &g, &Ray::new(o, d));
                        }
                    }
                }
                // In a face plane (one coordinate a half-integer, that direction component zero), any heading.
                let axis = r.index(3);
                let mut o = r.point(-1.0, n as f32);
                o[axis] = plane(i);
                let mut d = r.dir();
                d[axis] = if j % 2 == 0 { 0.0 } else { -0.0 };
                if d.length_squared() > 0.0 {
                    agree_peeling(&structures, &bf, &g, &Ray::new(o, d));
                }
                // Through a corner where eight boxes meet, diagonally, from outside and from the corner itself.
                let corner = Vec3::new(plane(i), plane(j), plane(r.index(4)));
                let d = Vec3::new(1.0, if i % 2 == 0 { 1.0 } else { -1.0 }, if j % 2 == 0 { 1.0 } else { -1.0 });
                agree_peeling(&structures, &bf, &g, &Ray::new(corner - d * 10.0, d));
                agree_peeling(&structures, &bf, &g, &Ray::new(corner, d));
            }
        }
    }
}

#[test]
fn peeling_and_origins_on_surfaces_in_a_large_scene() {
    let g = large_scene(11, 3_000, 1_500);
    let bf = BruteForce::build(&g, &AccelParams::default()).unwrap();
    let built = build_all(&g);
    let structures: Vec<_> = built.iter().map(|(n, a)| (*n, a.as_ref())).collect();
    let mut r = Rng(12);
    let mut c = TraversalCounters::default();
    let mut surfaces = 0;
    for _ in 0..60 {
        let o = r.point(-14.0, 14.0);
        let ray = Ray::new(o, (r.point(-9.0, 9.0) - o).normalize());
        agree_peeling(&structures, &bf, &g, &ray);
        // From the first hit, in random directions: the origin on the surface (the primitive itself may or may
        // not be hit at t ≈ 0, and every structure must say what brute force says), then the same ray marked as
        // leaving that primitive, with `t_min` at 0 and just above.
        let Some(h) = bf.closest_hit(&g, &ray, 0.0, f32::INFINITY, &mut c) else { continue };
        let p = ray.at(h.t);
        for _ in 0..4 {
            let d = r.dir();
            for ray in [Ray::new(p, d), Ray::leaving(p, d, h.prim)] {
                for t_min in [0.0, 1e-6, 1e-3] {
                    agree(&structures, &bf, &g, &ray, t_min, f32::INFINITY);
                }
            }
            surfaces += 1;
        }
    }
    assert!(surfaces > 40, "too few rays hit the scene ({surfaces} surface rays)");
}

/// A structure's observable result: leaf order, statistics (without the build time), and per ray the closest
/// hit, the any-hit answer and the traversal work of both.
fn fingerprint(a: &dyn Accelerator<Geometry>, g: &Geometry, rays: &[Ray]) -> String {
    let mut stats = a.stats();
    stats.build_seconds = 0.0;
    let mut out = format!("{:?}\n{stats:?}\n", a.leaf_order());
    for ray in rays {
        let mut c = TraversalCounters::default();
        let hit = a.closest_hit(g, ray, 0.0, f32::INFINITY, &mut c);
        let any = a.any_hit(g, ray, 0.0, f32::INFINITY, &mut c);
        out += &format!("{hit:?} {any} {c:?}\n");
    }
    out
}

#[test]
fn builds_are_the_same_on_any_number_of_threads() {
    let g = large_scene(21, 20_000, 5_000);
    let mut r = Rng(22);
    let rays: Vec<Ray> = (0..400)
        .map(|_| {
            let o = r.point(-14.0, 14.0);
            Ray::new(o, (r.point(-9.0, 9.0) - o).normalize())
        })
        .collect();
    let p = AccelParams::default();
    for &name in accel::NAMES {
        let on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                // As the renderer builds: the structure, then the primitives in its leaf order.
                let mut g = g.clone();
                let (a, _) = raylab::scene::build_accel(&mut g, name, &p).unwrap();
                fingerprint(a.as_ref(), &g, &rays)
            })
        };
        let one = on(1);
        for threads in [2, 3] {
            assert!(on(threads) == one, "{name}: the build on {threads} threads differs from the one on 1");
        }
    }
}

/// A permutation of the primitive indices that keeps spheres before triangles (as [`Geometry`] numbers them):
/// `new_id[old] = new`.
fn shuffle(g: &Geometry, r: &mut Rng) -> Vec<u32> {
    let ns = g.spheres.len();
    let mut new_id: Vec<u32> = (0..g.primitive_count() as u32).collect();
    for (lo, hi) in [(0, ns), (ns, new_id.len())] {
        for i in (lo + 1..hi).rev() {
            let j = lo + r.index(i - lo + 1);
            new_id.swap(i, j);
        }
    }
    new_id
}

/// `g` with primitive `old` moved to `new_id[old]`.
fn permuted(g: &Geometry, new_id: &[u32]) -> Geometry {
    let ns = g.spheres.len();
    let mut s = g.spheres.clone();
    let mut t = g.triangles.clone();
    for (old, &new) in new_id.iter().enumerate() {
        if old < ns {
            s[new as usize] = g.spheres[old];
        } else {
            t[new as usize - ns] = g.triangles[old - ns];
        }
    }
    geometry(s, t)
}

#[test]
fn leaf_order_and_remapping_round_trips() {
    let g = large_scene(31, 9_000, 3_000);
    let bf = BruteForce::build(&g, &AccelParams::default()).unwrap();
    let mut r = Rng(32);
    let rays: Vec<Ray> = (0..300)
        .map(|_| {
            let o = r.point(-14.0, 14.0);
            Ray::new(o, (r.point(-9.0, 9.0) - o).normalize())
        })
        .collect();
    let p = AccelParams::default();
    for &name in accel::NAMES {
        let original = accel::build(name, &g, &p).unwrap();
        let reference = fingerprint(original.as_ref(), &g, &rays);
        // The leaf order is a permutation; the scene reordered into it answers exactly as brute force.
        if let Some(order) = original.leaf_order() {
            let mut sorted = order.clone();
            sorted.sort_unstable();
            assert!(sorted.iter().copied().eq(0..g.primitive_count() as u32), "{name}: leaf order not a permutation");
            let mut h = g.clone();
            let mut a = accel::build(name, &h, &p).unwrap();
            let new_id = h.reorder(&order);
            a.remap_primitives(&new_id);
            a.validate(&h).unwrap_or_else(|e| panic!("{name}: invalid in leaf order: {e}"));
            let bf_h = BruteForce::build(&h, &p).unwrap();
            for ray in &rays {
                agree(&[(name, a.as_ref())], &bf_h, &h, ray, 0.0, f32::INFINITY);
            }
        }
        // Any permutation, then its inverse: valid at each step, and back to the original answers and work.
        let mut a = accel::build(name, &g, &p).unwrap();
        let new_id = shuffle(&g, &mut r);
        let h = permuted(&g, &new_id);
        a.remap_primitives(&new_id);
        a.validate(&h).unwrap_or_else(|e| panic!("{name}: invalid after a permutation: {e}"));
        let bf_h = BruteForce::build(&h, &p).unwrap();
        for ray in &rays {
            agree(&[(name, a.as_ref())], &bf_h, &h, ray, 0.0, f32::INFINITY);
        }
        let mut inverse = vec![0u32; new_id.len()];
        for (old, &new) in new_id.iter().enumerate() {
            inverse[new as usize] = old as u32;
        }
        a.remap_primitives(&inverse);
        a.validate(&g).unwrap_or_else(|e| panic!("{name}: invalid after the inverse permutation: {e}"));
        assert!(fingerprint(a.as_ref(), &g, &rays) == reference, "{name}: a permutation and its inverse changed it");
        for ray in rays.iter().take(50) {
            agree(&[(name, a.as_ref())], &bf, &g, ray, 0.0, f32::INFINITY);
        }
    }
}

/// A scene of triangles only, laid out in each BVH's leaf order: the BVHs hand whole nodes' leaves to the
/// triangle packs (`geometry::packs`). Peeling, origins on surfaces (with and without the primitive marked as
/// left) and negative `t_min`, on every SIMD path, with the default leaves, leaves of one, and leaves of up to 64
/// (wider than one mask).
#[test]
fn triangle_packs_agree_with_brute_force_on_every_simd_path() {
    let tris = large_scene(41, 0, 6_000).triangles;
    // A shared-edge grid too: rays through edges and vertices shared by packs.
    let mut t = tris;
    for y in 0..24 {
        for x in 0..24 {
            let p = |i: usize, j: usize| Vec3::new(i as f32 - 12.0, j as f32 - 12.0, 0.3);
            t.push(Triangle::new(p(x, y), p(x + 1, y), p(x + 1, y + 1)));
            t.push(Triangle::new(p(x, y), p(x + 1, y + 1), p(x, y + 1)));
        }
    }
    let base = geometry(Vec::new(), t);
    for params in [vec![], vec!["max_leaf=1".to_string()], vec!["max_leaf=64".into(), "intersection_cost=0.01".into()]]
    {
        for name in ["bvh", "lbvh"] {
            if name == "lbvh" && params.len() > 1 {
                continue;
            }
            let p = AccelParams::parse(&params).unwrap();
            let mut g = base.clone();
            let (a, _) = raylab::scene::build_accel(&mut g, name, &p).unwrap();
            a.validate(&g).unwrap();
            assert!(raylab::accel::PrimitiveSet::batches_leaves(&g), "the packs are not in use");
            let bf_g = BruteForce::build(&g, &AccelParams::default()).unwrap();
            for path in accel::simd::available() {
                accel::simd::force(path).unwrap();
                let structures: [(&str, &dyn Accelerator<Geometry>); 1] = [(name, a.as_ref())];
                let mut r = Rng(42);
                let mut c = TraversalCounters::default();
                for _ in 0..120 {
                    let o = r.point(-14.0, 14.0);
                    let ray = Ray::new(o, (r.point(-9.0, 9.0) - o).normalize());
                    agree_peeling(&structures, &bf_g, &g, &ray);
                    agree(&structures, &bf_g, &g, &ray, -30.0, f32::INFINITY);
                    let Some(h) = bf_g.closest_hit(&g, &ray, 0.0, f32::INFINITY, &mut c) else { continue };
                    let q = ray.at(h.t);
                    for _ in 0..3 {
                        let d = r.dir();
                        for ray in [Ray::new(q, d), Ray::leaving(q, d, h.prim)] {
                            for t_min in [0.0, 1e-6] {
                                agree(&structures, &bf_g, &g, &ray, t_min, f32::INFINITY);
                            }
                        }
                    }
                }
            }
        }
    }
    accel::simd::force(*accel::simd::available().last().expect("the baseline path")).unwrap();
}

/// Group queries (`closest_hits`, `any_hits`), which the BVHs trace as packets where the rays are coherent,
/// answer every query as brute force does, on every SIMD path: camera-like packets (one origin, a small grid of
/// directions, from a pixel's width to a quarter of the view wide), shadow-like packets (nearby hit points
/// towards one point, `t_max` just short of it, origins on surfaces with and without the primitive marked as
/// left), intervals differing within a packet (peeling from each ray's own hit, ending at or just before it),
/// packets of mixed direction signs, and a last partial packet. On spheres alone (leaves tested one by one),
/// triangles alone in leaf order (the packs) and both, for every structure.
#[test]
fn group_queries_agree_with_brute_force_on_every_simd_path() {
    use raylab::accel::RayQuery;
    let mixed = large_scene(51, 3_000, 3_000);
    let scenes = [
        ("spheres", geometry(mixed.spheres.clone(), Vec::new())),
        ("triangles", geometry(Vec::new(), large_scene(52, 0, 6_000).triangles)),
        ("mixed", mixed),
        ("lattice", lattice(12, 6)),
    ];
    for (label, base) in scenes {
        let mut g = base.clone();
        let (bvh, _) = raylab::scene::build_accel(&mut g, "bvh", &AccelParams::default()).unwrap();
        let bf = BruteForce::build(&g, &AccelParams::default()).unwrap();
        let mut structures = build_all(&g);
        structures.push(("bvh (leaf order)", bvh));
        // Packets however spread (the defaults trace the wider ones below ray by ray).
        let every = AccelParams::parse(&["packet_cos=-1", "packet_spread=1e30"]).unwrap();
        let (bvh_every, _) = raylab::scene::build_accel(&mut g.clone(), "bvh", &every).unwrap();
        structures.push(("bvh (every packet)", bvh_every));
        let mut r = Rng(53);
        let mut c = TraversalCounters::default();
        let mut packets: Vec<Vec<RayQuery>> = Vec::new();
        let q = |ray: Ray, t_min: f32, t_max: f32| RayQuery { ray, t_min, t_max };
        for p in 0..40 {
            let o = r.point(-16.0, 16.0);
            let fwd = (r.point(-6.0, 6.0) - o).normalize();
            let (s, t) = (fwd.any_orthonormal_vector(), fwd.cross(fwd.any_orthonormal_vector()));
            let width = [1e-3, 1e-2, 0.1, 0.5][p % 4];
            let n = if p % 7 == 6 { 11 } else { 16 };
            let camera: Vec<RayQuery> = (0..n)
                .map(|i| {
                    let (x, y) = ((i % 4) as f32 / 3.0 - 0.5, (i / 4) as f32 / 3.0 - 0.5);
                    q(Ray::new(o, (fwd + (s * x + t * y) * width).normalize()), 0.0, f32::INFINITY)
                })
                .collect();
            // Each ray's first hit, for the shadow and peeling packets.
            let hits: Vec<_> =
                camera.iter().map(|cq| bf.closest_hit(&g, &cq.ray, 0.0, f32::INFINITY, &mut c)).collect();
            let light = r.point(-20.0, 20.0);
            let mut shadow = Vec::new();
            let mut peel = Vec::new();
            for (cq, h) in camera.iter().zip(&hits) {
                let Some(h) = h else { continue };
                let at = cq.ray.at(h.t);
                let d = light - at;
                let ray = if p % 2 == 0 { Ray::leaving(at, d, h.prim) } else { Ray::new(at, d) };
                shadow.push(q(ray, if p % 3 == 0 { 1e-4 } else { 0.0 }, 1.0 - 1e-6));
                peel.push(q(cq.ray, h.t, f32::INFINITY));
                peel.push(q(cq.ray, 0.0, h.t));
                peel.push(q(cq.ray, 0.0, h.t * (1.0 - 1e-6)));
            }
            let mut mixed_signs = camera.clone();
            mixed_signs[n / 2] = q(Ray::new(o, -fwd), 0.0, f32::INFINITY);
            packets.extend([camera, shadow, peel, mixed_signs]);
        }
        for path in accel::simd::available() {
            accel::simd::force(path).unwrap();
            for queries in &packets {
                let want: Vec<_> =
                    queries.iter().map(|q| bf.closest_hit(&g, &q.ray, q.t_min, q.t_max, &mut c)).collect();
                let want_any: Vec<_> =
                    queries.iter().map(|q| bf.any_hit(&g, &q.ray, q.t_min, q.t_max, &mut c)).collect();
                for (name, a) in &structures {
                    let mut got = vec![None; queries.len()];
                    let mut any = vec![false; queries.len()];
                    a.closest_hits(&g, queries, &mut got, &mut c);
                    a.any_hits(&g, queries, &mut any, &mut c);
                    for i in 0..queries.len() {
                        let qi = &queries[i];
                        let what = || {
                            format!(
                                "{label}, {name}, {}: query {i} {:?} [{:e}, {:e}]",
                                path.name(),
                                qi.ray,
                                qi.t_min,
                                qi.t_max
                            )
                        };
                        assert_eq!(got[i], want[i], "closest hit: {}", what());
                        assert_eq!(any[i], want_any[i], "any hit: {}", what());
                    }
                }
            }
        }
    }
    accel::simd::force(*accel::simd::available().last().expect("the baseline path")).unwrap();
}

/// The BVHs trace a coherent group as packets: camera rays of neighbouring pixels cost fewer box tests together
/// than one by one, on spheres and on packed triangles, and so do shadow rays from their hit points towards one
/// point (any hit, several origins); a group of mixed direction signs costs what its rays cost alone (it is
/// traced ray by ray).
#[test]
fn coherent_groups_share_their_node_tests() {
    use raylab::accel::RayQuery;
    for g in [
        geometry(large_scene(61, 4_000, 0).spheres, Vec::new()),
        geometry(Vec::new(), large_scene(62, 0, 4_000).triangles),
    ] {
        let mut g = g;
        let (a, _) = raylab::scene::build_accel(&mut g, "bvh", &AccelParams::default()).unwrap();
        let o = Vec3::new(0.0, 0.0, -30.0);
        let camera: Vec<RayQuery> = (0..64)
            .map(|i| {
                let (x, y) = ((i % 8) as f32 * 0.01 + 0.003, (i / 8) as f32 * 0.01 + 0.002);
                RayQuery { ray: Ray::new(o, Vec3::new(x, y, 1.0).normalize()), t_min: 0.0, t_max: f32::INFINITY }
            })
            .collect();
        let mut flipped = camera.clone();
        for q in flipped.iter_mut().step_by(2) {
            q.ray = Ray::new(Vec3::new(0.0, 0.0, 30.0), -q.ray.dir);
        }
        for (queries, shared) in [(&camera, true), (&flipped, false)] {
            let (mut one, mut group) = (TraversalCounters::default(), TraversalCounters::default());
            let mut out = vec![None; queries.len()];
            for q in queries.iter() {
                a.closest_hit(&g, &q.ray, q.t_min, q.t_max, &mut one);
            }
            a.closest_hits(&g, queries, &mut out, &mut group);
            if shared {
                assert!(group.nodes_visited * 2 < one.nodes_visited, "{group:?} together, {one:?} one by one");
            } else {
                assert_eq!(group, one);
            }
        }
        // Shadow rays from the hits of a fine grid of camera rays aimed at a primitive, towards a point behind the
        // camera: several origins, close together.
        let mut c = TraversalCounters::default();
        let light = Vec3::new(3.0, 4.0, -40.0);
        // Aimed at the middle of the largest primitive, so that the whole fine grid hits it or what lies in
        // front of it, whatever order the build left the primitives in.
        let area = |t: &Triangle| (t.v[1] - t.v[0]).cross(t.v[2] - t.v[0]).length();
        let target = match g.spheres.iter().max_by(|a, b| a.radius.total_cmp(&b.radius)) {
            Some(s) => s.center,
            None => {
                let t = g.triangles.iter().max_by(|a, b| area(a).total_cmp(&area(b))).expect("triangles");
                t.v.iter().copied().sum::<Vec3>() / 3.0
            }
        };
        let aim = (target - o).normalize();
        let (s, t) = (aim.any_orthonormal_vector(), aim.cross(aim.any_orthonormal_vector()));
        let shadow: Vec<RayQuery> = (0..64)
            .map(|i| Ray::new(o, (aim + (s * (i % 8) as f32 + t * (i / 8) as f32) * 1e-4).normalize()))
            .filter_map(|ray| a.closest_hit(&g, &ray, 0.0, f32::INFINITY, &mut c).map(|h| (ray.at(h.t), h.prim)))
            .map(|(p, prim)| RayQuery { ray: Ray::leaving(p, light - p, prim), t_min: 0.0, t_max: 1.0 - 1e-6 })
            .collect();
        assert!(shadow.len() >= 16, "only {} camera rays hit", shadow.len());
        let (mut one, mut group) = (TraversalCounters::default(), TraversalCounters::default());
        let (mut alone, mut together) = (vec![false; shadow.len()], vec![false; shadow.len()]);
        for (q, o) in shadow.iter().zip(&mut alone) {
            *o = a.any_hit(&g, &q.ray, q.t_min, q.t_max, &mut one);
        }
        a.any_hits(&g, &shadow, &mut together, &mut group);
        assert_eq!(alone, together);
        assert!(group.nodes_visited < one.nodes_visited, "{group:?} together, {one:?} one by one");
    }
}
