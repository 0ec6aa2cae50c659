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
use raylab::accel::{self, AccelParams, Accelerator, BruteForce, Build, KdTree, TraversalCounters, UniformGrid};
use raylab::geometry::robust::{next_down, next_up};
use raylab::geometry::{Aabb, Mesh, Ray, Sphere, SupportedRange, Triangle, Vec3};
use raylab::scene::Geometry;
use std::sync::atomic::{AtomicU64, Ordering};

// ---------------------------------------------------------------------------------------------------------------
// Scenes
// ---------------------------------------------------------------------------------------------------------------

/// SplitMix64: the scene families are generated from a seed, so a case is its few parameters.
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
    fn vec(&mut self, r: f32) -> Vec3 {
        Vec3::new(self.range(-r, r), self.range(-r, r), self.range(-r, r))
    }
    fn index(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// The scene families.
#[derive(Clone, Copy, Debug)]
enum Family {
    Random,
    Clustered,
    SphereLattice,
    CubeLattice,
    BoxMeshes,
    NestedSpheres,
    HugeAndTiny,
    Planar,
    Degenerate,
}

const FAMILIES: [Family; 9] = [
    Family::Random,
    Family::Clustered,
    Family::SphereLattice,
    Family::CubeLattice,
    Family::BoxMeshes,
    Family::NestedSpheres,
    Family::HugeAndTiny,
    Family::Planar,
    Family::Degenerate,
];

fn v(x: f32, y: f32, z: f32) -> Vec3 {
    Vec3::new(x, y, z)
}

/// The twelve triangles of the closed box `lo..hi` (two per face, outward winding); `flip` splits each face
/// along the other diagonal, so that neighbouring boxes meet with differently split shared faces.
fn box_mesh(lo: Vec3, hi: Vec3, flip: bool, out: &mut Vec<Triangle>) {
    let c = |i: usize| {
        v(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        )
    };
    for [a, b, cc, d] in [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]] {
        let (a, b, cc, d) = (c(a), c(b), c(cc), c(d));
        if flip {
            out.push(Triangle::new(a, b, d));
            out.push(Triangle::new(b, cc, d));
        } else {
            out.push(Triangle::new(a, b, cc));
            out.push(Triangle::new(a, cc, d));
        }
    }
}

/// A family's scene in unit coordinates (about `[-1, 1]³`, some primitives reaching farther); `n` sets its size.
fn unit_scene(family: Family, n: usize, seed: u64) -> (Vec<Sphere>, Vec<Triangle>) {
    let mut r = Rng(seed);
    let (mut s, mut t) = (Vec::new(), Vec::new());
    match family {
        Family::Random => {
            for _ in 0..n {
                if r.f() < 0.5 {
                    s.push(Sphere::new(r.vec(1.0), r.range(0.02, 0.3)));
                } else {
                    let a = r.vec(1.0);
                    t.push(Triangle::new(a, a + r.vec(0.4), a + r.vec(0.4)));
                }
            }
        }
        Family::Clustered => {
            let centres = [v(-0.7, 0.1, 0.3), v(0.6, -0.5, 0.0), v(0.0, 0.8, -0.6)];
            for k in 0..n {
                let c = centres[k % 3] + r.vec(0.05);
                if k % 4 == 3 {
                    t.push(Triangle::new(c, c + r.vec(0.01), c + r.vec(0.01)));
                } else {
                    s.push(Sphere::new(c, r.range(1e-3, 1e-2)));
                }
            }
        }
        Family::SphereLattice => {
            let k = 1 + n % 4;
            let step = 2.0 / k as f32;
            for (i, j, l) in (0..k * k * k).map(|q| (q % k, q / k % k, q / (k * k))) {
                let mut c = v(i as f32, j as f32, l as f32) * step - Vec3::splat(1.0 - step / 2.0);
                let mut radius = step / 2.0;
                match r.index(4) {
                    0 => c.x = next_up(c.x),       // 1 ulp off the lattice
                    1 => radius = next_up(radius), // overlapping its neighbours by 1 ulp
                    _ => {}
                }
                s.push(Sphere::new(c, radius));
            }
        }
        Family::CubeLattice => {
            let k = 1 + n % 4;
            let step = 2.0 / k as f32;
            for (i, j) in (0..k * k).map(|q| (q % k, q / k)) {
                let lo = v(i as f32 * step - 1.0, -0.5, j as f32 * step - 1.0);
                let hi = v((i + 1) as f32 * step - 1.0, 0.5, (j + 1) as f32 * step - 1.0);
                box_mesh(lo, hi, (i + j) % 2 == 1, &mut t);
            }
            if n % 2 == 0 {
                s.push(Sphere::new(v(0.0, 0.5 + step / 4.0, 0.0), step / 4.0)); // resting on the top faces
            }
        }
        Family::BoxMeshes => {
            box_mesh(Vec3::splat(-1.0), Vec3::ONE, false, &mut t);
            box_mesh(Vec3::splat(-0.5), Vec3::splat(0.5), true, &mut t);
            box_mesh(v(1.0, -0.25, -0.25), v(1.5, 0.25, 0.25), false, &mut t); // touching the outer box's face
            // A box turned 45° about y: faces no axis-aligned plane contains.
            let (c, h) = (std::f32::consts::FRAC_1_SQRT_2, 0.3f32);
            let rot = |p: Vec3| v((p.x - p.z) * c, p.y, (p.x + p.z) * c) + v(0.0, 0.0, -0.2);
            let mut turned = Vec::new();
            box_mesh(Vec3::splat(-h), Vec3::splat(h), false, &mut turned);
            t.extend(turned.iter().map(|tr| Triangle::new(rot(tr.v[0]), rot(tr.v[1]), rot(tr.v[2]))));
            t.truncate(12 * (1 + n % 4));
        }
        Family::NestedSpheres => {
            let c = r.vec(0.5);
            let r0 = r.range(0.1, 0.5);
            for i in 0..(2 + n % 6) {
                s.push(Sphere::new(c, r0 * (1.0 + i as f32 * 1.0 / 1_048_576.0))); // radii 2^-20 apart
            }
            s.push(Sphere::new(v(next_up(c.x), c.y, c.z), r0)); // centre 1 ulp off
            s.push(Sphere::new(v(c.x, next_down(c.y), c.z), next_up(r0)));
            s.push(Sphere::new(c, r0)); // an exact duplicate
            s.push(Sphere::new(c, r0 * 0.5)); // inside
        }
        Family::HugeAndTiny => {
            s.push(Sphere::new(Vec3::ZERO, 1.0));
            for _ in 0..n {
                let dir = r.vec(1.0).normalize_or(Vec3::X);
                let tiny = r.range(1e-4, 1e-3);
                s.push(Sphere::new(dir * (1.0 + r.range(-2.0, 2.0) * tiny), tiny));
            }
            // A floor far larger than the rest, and a tiny triangle on the big sphere.
            t.push(Triangle::new(v(-60.0, -1.0, -60.0), v(60.0, -1.0, -60.0), v(60.0, -1.0, 60.0)));
            t.push(Triangle::new(v(-60.0, -1.0, -60.0), v(60.0, -1.0, 60.0), v(-60.0, -1.0, 60.0)));
            t.push(Triangle::new(v(0.0, 1.0, 0.0), v(1e-3, 1.0, 0.0), v(0.0, 1.0, 1e-3)));
        }
        Family::Planar => {
            // A grid of squares in y = 0.25, split into triangles sharing edges, with spheres centred in the
            // plane; or the same in a tilted plane.
            let tilted = seed % 2 == 1;
            let k = 1 + n % 5;
            let step = 2.0 / k as f32;
            let place = |x: f32, z: f32| if tilted { v(x, 0.5 * x + 0.25 * z, z) } else { v(x, 0.25, z) };
            for (i, j) in (0..k * k).map(|q| (q % k, q / k)) {
                let (x0, z0) = (i as f32 * step - 1.0, j as f32 * step - 1.0);
                let (a, b, c, d) =
                    (place(x0, z0), place(x0 + step, z0), place(x0 + step, z0 + step), place(x0, z0 + step));
                t.push(Triangle::new(a, b, c));
                t.push(Triangle::new(a, c, d));
                if r.f() < 0.3 {
                    s.push(Sphere::new(place(x0 + step / 2.0, z0 + step / 2.0), step / 4.0));
                }
            }
        }
        Family::Degenerate => {
            let p = r.vec(0.5);
            for _ in 0..(1 + n % 4) {
                s.push(Sphere::new(p, 0.2)); // coincident
            }
            s.push(Sphere::new(p + v(0.5, 0.0, 0.0), 0.0)); // zero radius
            let a = r.vec(0.8);
            t.push(Triangle::new(a, a, a)); // a point
            t.push(Triangle::new(a, a + v(0.3, 0.1, 0.0), a + v(0.6, 0.2, 0.0))); // collinear
            let (b, c, d) = (a + v(0.0, 0.4, 0.0), a + v(0.4, 0.0, 0.1), a + v(0.2, -0.3, 0.4));
            t.push(Triangle::new(a, b, c));
            t.push(Triangle::new(a, b, c)); // a duplicate
            t.push(Triangle::new(c, b, a)); // the same, reversed
            t.push(Triangle::new(a, c, d)); // sharing an edge
            t.push(Triangle::new(a, a + (c - a) * 0.5, d)); // with a vertex on that edge (a T-junction)
            s.push(Sphere::new(b + v(0.0, 0.1, 0.0), 0.1)); // touching the vertex b
        }
    }
    (s, t)
}

fn geometry(spheres: Vec<Sphere>, triangles: Vec<Triangle>) -> Geometry {
    Geometry {
        sphere_materials: vec![0; spheres.len()],
        spheres,
        triangle_sources: (0..triangles.len() as u32).map(|i| (0, i)).collect(),
        triangles,
        meshes: vec![Mesh::default()],
        mesh_materials: vec![0],
    }
}

/// The unit scene scaled by `2^scale` and shifted by `offset · 2^scale`.
fn scaled(family: Family, n: usize, seed: u64, scale: i32, offset: Vec3) -> Geometry {
    let (s, t) = unit_scene(family, n, seed);
    let k = 2f32.powi(scale);
    let place = |p: Vec3| p * k + offset * k;
    geometry(
        s.into_iter().map(|sp| Sphere::new(place(sp.center), sp.radius * k)).collect(),
        t.into_iter().map(|tr| Triangle::new(place(tr.v[0]), place(tr.v[1]), place(tr.v[2]))).collect(),
    )
}

fn in_range(g: &Geometry) -> bool {
    SupportedRange::check(&g.spheres, &g.triangles, &[]).is_ok()
}

// ---------------------------------------------------------------------------------------------------------------
// Rays
// ---------------------------------------------------------------------------------------------------------------

/// A ray as drawn: its kind, the primitive and feature it is built around, three free parameters, which
/// direction components to zero (and with which sign), and the power of two its direction is scaled by.
#[derive(Clone, Copy, Debug)]
struct RaySpec {
    kind: u8,
    prim: u16,
    feature: u8,
    a: f32,
    b: f32,
    c: f32,
    zero: u8,
    dir_exp: i8,
}

const RAY_KINDS: u8 = 11;

fn ray_spec() -> impl Strategy<Value = RaySpec> {
    (0..RAY_KINDS, any::<u16>(), any::<u8>(), -1f32..1.0, -1f32..1.0, -1f32..1.0, any::<u8>(), -20i8..=20).prop_map(
        |(kind, prim, feature, a, b, c, zero, dir_exp)| RaySpec { kind, prim, feature, a, b, c, zero, dir_exp },
    )
}

/// A unit vector from three parameters in `[-1, 1]` (the x axis when they are all near zero).
fn unit(a: f32, b: f32, c: f32) -> Vec3 {
    v(a, b + 0.31 * a, c - 0.17 * b).normalize_or(Vec3::X)
}

/// A point on primitive `i`: a vertex (or a sphere's extreme point), a point on an edge (or the silhouette seen
/// along `view`), the centroid (or centre), a point inside, or a corner of the primitive's box.
fn feature_point(g: &Geometry, i: usize, feature: u8, a: f32, b: f32, view: Vec3) -> Vec3 {
    let ns = g.spheres.len();
    if i < ns {
        let s = g.spheres[i];
        let k = usize::from(feature / 5) % 3;
        match feature % 5 {
            0 => {
                let mut e = Vec3::ZERO;
                e[k] = if a < 0.0 { -1.0 } else { 1.0 };
                s.center + e * s.radius
            }
            1 => {
                let side = view.any_orthonormal_vector();
                let side = (side * a.cos() + view.cross(side) * a.sin()).normalize_or(side);
                s.center + side * (s.radius * (1.0 + b * 1e-6))
            }
            2 => s.center,
            3 => s.center + unit(a, b, a * b) * (s.radius * b.abs()),
            _ => {
                let bb = s.bounds();
                v(if a < 0.0 { bb.min.x } else { bb.max.x }, if b < 0.0 { bb.min.y } else { bb.max.y }, bb.center().z)
            }
        }
    } else {
        let t = g.triangles[i - ns];
        let k = usize::from(feature / 5) % 3;
        match feature % 5 {
            0 => t.v[k],
            1 => t.v[k] + (t.v[(k + 1) % 3] - t.v[k]) * a.abs(),
            2 => (t.v[0] + t.v[1] + t.v[2]) * (1.0 / 3.0),
            3 => {
                let (u, w) = (a.abs(), b.abs());
                let (u, w) = if u + w > 1.0 { (1.0 - u, 1.0 - w) } else { (u, w) };
                t.v[0] + (t.v[1] - t.v[0]) * u + (t.v[2] - t.v[0]) * w
            }
            _ => {
                let bb = t.bounds();
                v(if a < 0.0 { bb.min.x } else { bb.max.x }, bb.center().y, if b < 0.0 { bb.min.z } else { bb.max.z })
            }
        }
    }
}

/// Tiny and subnormal magnitudes for direction components.
const TINY: [f32; 6] = [1e-30, 1e-38, 1e-40, 9.8e-45, 1.4e-45, 2.9e-39];

/// The ray a spec describes in scene `g` (bounds `bb`), with `planes` the kd-tree's and grid's planes; `None`
/// when it degenerates (a zero direction) or leaves the supported range.
fn make_ray(g: &Geometry, bb: &Aabb, planes: &[(usize, f32)], s: &RaySpec) -> Option<Ray> {
    let n = g.primitive_count();
    let diag = bb.extent().length().max(f32::MIN_POSITIVE);
    let centre = bb.center();
    let i = usize::from(s.prim) % n.max(1);
    let u = unit(s.a, s.b, s.c);
    let (o, mut d) = match s.kind {
        // Random.
        0 => (centre + v(s.a, s.b, s.c) * diag, unit(s.b, s.c, s.a)),
        // Aimed at a feature from nearby.
        1 => {
            let p = feature_point(g, i, s.feature, s.a, s.b, u);
            let o = p + u * (diag * (0.05 + 2.0 * s.c.abs()));
            (o, p - o)
        }
        // Axis-aligned, at coordinates of a primitive's bounds or vertices.
        2 => {
            let axis = usize::from(s.feature) % 3;
            let p = feature_point(g, i, s.feature / 3, s.a, s.b, u);
            let mut o = p;
            o[axis] = if s.c < 0.0 { bb.min[axis] - diag } else { bb.max[axis] + diag };
            let mut d = Vec3::ZERO;
            d[axis] = if s.c < 0.0 { 1.0 } else { -1.0 };
            (o, d)
        }
        // Lying in a split or cell plane.
        3 => {
            let (axis, pos) = *planes.get(usize::from(s.prim) % planes.len().max(1))?;
            let mut o = centre + v(s.a, s.b, s.c) * diag;
            o[axis] = pos;
            let mut d = unit(s.c, s.a, s.b);
            d[axis] = 0.0;
            (o, d)
        }
        // Starting on a surface, either way.
        4 => (feature_point(g, i, 3 + 5 * (s.feature / 5), s.a, 1.0, u), unit(s.c, s.b, s.a)),
        // Starting inside a sphere (at its centre or off it).
        5 => {
            let sp = *g.spheres.get(i % g.spheres.len().max(1))?;
            let o = if s.feature % 2 == 0 { sp.center } else { sp.center + u * (sp.radius * 0.999 * s.a.abs()) };
            (o, unit(s.b, s.c, s.a))
        }
        // Tiny and subnormal direction components.
        6 => {
            let p = feature_point(g, i, s.feature, s.a, s.b, u);
            let o = p + u * diag;
            let mut d = p - o;
            let k = usize::from(s.feature) % 3;
            let tiny = TINY[usize::from(s.zero) % TINY.len()];
            d[k] = if s.zero & 0x40 != 0 { -tiny } else { tiny } * d.abs().max_element();
            if s.zero & 0x80 != 0 {
                d[(k + 1) % 3] = -d[k];
            }
            (o, d)
        }
        // From far away (a thousand to ten million times the scene's size), aimed at a feature.
        7 => {
            let p = feature_point(g, i, s.feature, s.a, s.b, u);
            let far = 10f32.powf(3.0 + 4.0 * s.c.abs()).min(2f32.powi(61) / diag.max(1.0));
            let o = p - u * (diag * far);
            (o, p - o)
        }
        // Grazing: a sphere's silhouette, or a triangle's edge at a small angle to its plane.
        8 => {
            let p = feature_point(g, i, 1, s.a, s.b, u);
            if i < g.spheres.len() {
                (p - u * diag, u)
            } else {
                let t = g.triangles[i - g.spheres.len()];
                let along = (t.v[1] - t.v[0]).normalize_or(Vec3::X);
                let d = along + t.normal() * (s.c * 1e-3);
                (p - d * diag, d)
            }
        }
        // Along an edge's line (in the plane of the triangles sharing it), or through a sphere's centre along a
        // lattice axis.
        9 => {
            if i < g.spheres.len() {
                let sp = g.spheres[i];
                let mut d = Vec3::ZERO;
                d[usize::from(s.feature) % 3] = 1.0;
                (sp.center - d * diag, d)
            } else {
                let t = g.triangles[i - g.spheres.len()];
                let k = usize::from(s.feature) % 3;
                let e = t.v[(k + 1) % 3] - t.v[k];
                (t.v[k] - e * (1.0 + 3.0 * s.a.abs()), e)
            }
        }
        // Across the whole scene through a feature, for long peeling sequences.
        _ => {
            let p = feature_point(g, i, s.feature, s.a, s.b, u);
            let o = p + u * (diag * 1.5);
            (o, p - o)
        }
    };
    // Zero some components (kinds 2 and 3 set their own), with either sign.
    if s.kind != 2 && s.kind != 3 && s.kind != 6 && s.zero >> 6 == 0 {
        for k in 0..3 {
            if s.zero & (1 << k) != 0 && d.cmpne(Vec3::ZERO).bitmask().count_ones() > 1 {
                d[k] = if s.zero & (8 << k) != 0 { -0.0 } else { 0.0 };
            }
        }
    }
    if s.kind == 2 || s.kind == 3 {
        for k in 0..3 {
            if d[k] == 0.0 && s.zero & (8 << k) != 0 {
                d[k] = -0.0;
            }
        }
    }
    // Scale the direction by a power of two (exact): its largest component to `2^dir_exp`.
    let m = d.abs().max_element();
    if !(m >= SupportedRange::MIN_EXTENT && m.is_finite() && o.is_finite()) {
        return None;
    }
    let e = i32::from(s.dir_exp) - m.log2().floor() as i32;
    d = d * 2f32.powi(e / 2) * 2f32.powi(e - e / 2);
    if o.abs().max_element() > 4.0 * SupportedRange::MAX_COORD {
        return None;
    }
    Some(Ray::new(o, d))
}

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
        ("bvh", "intersection_cost") => &["100"],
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
    if remapped {
        if let Some(order) = a.leaf_order().filter(|o| o.len() == g.primitive_count()) {
            let new_id = g.reorder(&order);
            a.remap_primitives(&new_id);
        }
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
    rays: Vec<RaySpec>,
}

fn case() -> impl Strategy<Value = Case> {
    (0..FAMILIES.len(), 1usize..40, any::<u64>(), -60i32..=56, 0i32..4, prop::collection::vec(ray_spec(), 1..16))
        .prop_map(|(family, n, seed, scale, offset, rays)| Case { family, n, seed, scale, offset, rays })
}

/// The scene of a case, or `None` outside the supported range.
fn case_scene(c: &Case) -> Option<Geometry> {
    // Offsets of 0, a few sizes, and a thousand and a million sizes (where coordinates dwarf the features).
    let off = [0.0, 3.25, 1000.5, 1_048_576.0][c.offset as usize % 4];
    let g = scaled(FAMILIES[c.family], c.n, c.seed, c.scale, v(off, -off * 0.5, off * 0.25));
    (g.primitive_count() > 0 && in_range(&g)).then_some(g)
}

/// Checks a case on the given configurations (and, for the defaults, in leaf order).
fn check_case(c: &Case, configs: &[(&'static str, Vec<String>)]) -> Result<(), String> {
    let Some(g) = case_scene(c) else { return Ok(()) };
    let bb = g.bounds();
    let ps = planes(&g);
    let rays: Vec<(Ray, RaySpec)> = c.rays.iter().filter_map(|s| make_ray(&g, &bb, &ps, s).map(|r| (r, *s))).collect();
    for (name, params) in configs {
        let variants: &[bool] = if params.is_empty() { &[false, true] } else { &[false] };
        for &remapped in variants {
            let sub = subject(&g, name, params, remapped)?;
            for (ray, spec) in &rays {
                let span = bb.extent().length() / ray.dir.length();
                compare(&sub, &[(*ray, *spec)], span)?;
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
) {
    let cases = std::env::var("RAYLAB_ACCEL_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(default_cases);
    let seed: u64 = std::env::var("RAYLAB_ACCEL_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(13);
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    let tag = &name.as_bytes()[..name.len().min(24)];
    key[8..8 + tag.len()].copy_from_slice(tag);
    let config = Config { cases, failure_persistence: None, ..Config::default() };
    let mut runner = TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &key));
    let before = QUERIES.load(Ordering::Relaxed);
    let result = runner.run(&strategy, |c| check_case(&c, &configs(&c)).map_err(TestCaseError::fail));
    eprintln!("{name}: {cases} cases, {} queries compared", QUERIES.load(Ordering::Relaxed) - before);
    if let Err(e) = result {
        panic!("{name}: {e}");
    }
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
    run("adversarial_scenes_and_rays_agree_with_brute_force", 48, case(), |c| rotating_configs(c.seed));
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
        for (scale, offset) in [(0, 0), (-40, 1), (37, 2)] {
            let c = Case { family, n: 9 + family, seed: family as u64 * 101 + 5, scale, offset, rays: rays.clone() };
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
            .prop_map(|(family, n, seed, scale, offset, rays)| Case { family, n, seed, scale, offset, rays });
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
