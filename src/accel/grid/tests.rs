//! The grid's own tests: brute-force agreement on its special cases, build properties.

use super::*;
use crate::accel::{self, BruteForce};
use crate::geometry::{Sphere, Triangle};
use crate::scene::{Defines, Geometry, builtin};

/// SplitMix64: a small deterministic generator, so failures reproduce.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.f32()
    }
    fn vec(&mut self, lo: f32, hi: f32) -> Vec3 {
        Vec3::new(self.range(lo, hi), self.range(lo, hi), self.range(lo, hi))
    }
    fn dir(&mut self) -> Vec3 {
        loop {
            let v = self.vec(-1.0, 1.0);
            if v.length_squared() > 1e-4 && v.length_squared() <= 1.0 {
                return v.normalize();
            }
        }
    }
    fn index(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

fn spheres(v: Vec<Sphere>) -> Geometry {
    Geometry { spheres: v, ..Default::default() }
}

fn random_spheres(rng: &mut Rng, n: usize, r_lo: f32, r_hi: f32) -> Vec<Sphere> {
    (0..n).map(|_| Sphere::new(rng.vec(-1.0, 1.0), rng.range(r_lo, r_hi))).collect()
}

fn random_triangles(rng: &mut Rng, n: usize, size: f32) -> Vec<Triangle> {
    (0..n)
        .map(|_| {
            let c = rng.vec(-1.0, 1.0);
            Triangle::new(c + rng.vec(-size, size), c + rng.vec(-size, size), c + rng.vec(-size, size))
        })
        .collect()
}

/// Rays of every kind that stresses a grid: from outside towards the scene, from inside the box, from inside
/// primitives (sphere centres, triangle centroids), axis-parallel with one or two zero components, grazing
/// spheres, and with finite `t_max` and positive `t_min`.
fn rays(rng: &mut Rng, g: &Geometry, n: usize) -> Vec<(Ray, f32, f32)> {
    let b = if g.primitive_count() == 0 { Aabb::new(Vec3::splat(-1.0), Vec3::ONE) } else { g.bounds() };
    let (c, r) = (b.center(), (b.extent().length() * 0.5).max(1e-3));
    let inside = |rng: &mut Rng| b.min + (b.max - b.min) * Vec3::new(rng.f32(), rng.f32(), rng.f32());
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let (origin, mut dir) = match k % 7 {
            0 => {
                let o = c + rng.dir() * r * rng.range(1.2, 3.0);
                (o, (inside(rng) - o).normalize_or(Vec3::X))
            }
            6 => {
                // From far away (a hundred times the scene's size), as a distant camera.
                let o = c + rng.dir() * r * 100.0;
                (o, (inside(rng) - o).normalize_or(Vec3::X))
            }
            1 => (inside(rng), rng.dir()),
            2 if g.primitive_count() > 0 => {
                let i = rng.index(g.primitive_count()) as u32;
                (PrimitiveSet::centroid(g, i), rng.dir())
            }
            3 if !g.spheres.is_empty() => {
                // Grazing: a ray passing at exactly one radius from a sphere's centre.
                let s = g.spheres[rng.index(g.spheres.len())];
                let d = rng.dir();
                let side = d.any_orthonormal_vector();
                (s.center + side * s.radius - d * (r * 2.0), d)
            }
            _ => (c + rng.vec(-1.5, 1.5) * r, rng.dir()),
        };
        if k % 5 == 0 {
            // Axis-parallel: zero one or two components.
            let keep = rng.index(3);
            for a in 0..3 {
                if a != keep && (k % 10 == 0 || a == (keep + 1) % 3) {
                    dir[a] = 0.0;
                }
            }
            if dir[keep] == 0.0 {
                dir[keep] = 1.0;
            }
        }
        let (t_min, t_max) = match k % 7 {
            0 => (0.0, rng.range(0.0, 3.0) * r),
            1 => (rng.range(0.0, 1.0) * r, f32::INFINITY),
            _ => (0.0, f32::INFINITY),
        };
        out.push((Ray::new(origin, dir), t_min, t_max));
    }
    out
}

/// Builds grids over `g` with these settings, with and without `separate_large`, validates them and compares
/// every query with brute force; returns the grid without `separate_large`.
fn check_with(g: &Geometry, lambda: f64, max_cells: u64, seed: u64, n_rays: usize) -> UniformGrid {
    let separated = UniformGrid::build_with(g, lambda, max_cells, true);
    compare(g, &separated, seed, n_rays);
    let grid = UniformGrid::build_with(g, lambda, max_cells, false);
    compare(g, &grid, seed, n_rays);
    grid
}

/// Validates `grid` and compares its answers with brute force's, ray by ray.
fn compare(g: &Geometry, grid: &UniformGrid, seed: u64, n_rays: usize) {
    Accelerator::<Geometry>::validate(grid, g).unwrap();
    let bf = BruteForce::build(g, &AccelParams::default()).unwrap();
    let mut rng = Rng(seed);
    let (mut cg, mut cb) = (TraversalCounters::default(), TraversalCounters::default());
    for (k, (ray, t_min, t_max)) in rays(&mut rng, g, n_rays).into_iter().enumerate() {
        let want = bf.closest_hit(g, &ray, t_min, t_max, &mut cb);
        let got = grid.closest_hit(g, &ray, t_min, t_max, &mut cg);
        match (want, got) {
            (None, None) => {}
            (Some(w), Some(h)) => {
                let close = (h.t - w.t).abs() <= 1e-5 * w.t.abs().max(f32::MIN_POSITIVE);
                assert!(close, "ray {k} {ray:?} ({t_min}, {t_max}): grid hit {h:?}, brute force {w:?}");
                if h.prim != w.prim {
                    // A tie: the other primitive really is hit there.
                    let again = g.intersect(h.prim, &ray, t_min, t_max).map(|x| x.0);
                    assert_eq!(again, Some(h.t), "ray {k}: grid reports a hit its primitive does not have");
                }
            }
            _ => panic!("ray {k} {ray:?} ({t_min}, {t_max}): grid {got:?}, brute force {want:?}"),
        }
        let want_any = bf.any_hit(g, &ray, t_min, t_max, &mut cb);
        let got_any = grid.any_hit(g, &ray, t_min, t_max, &mut cg);
        assert_eq!(got_any, want_any, "any-hit of ray {k} {ray:?} ({t_min}, {t_max})");
    }
}

fn check(g: &Geometry, seed: u64) -> UniformGrid {
    check_with(g, DEFAULT_LAMBDA, DEFAULT_MAX_CELLS, seed, 4000)
}

#[test]
fn grid_uniform_spheres_match_brute_force() {
    let mut rng = Rng(1);
    let g = spheres(random_spheres(&mut rng, 400, 0.01, 0.15));
    let grid = check(&g, 2);
    let s = Accelerator::<Geometry>::stats(&grid);
    assert!(s.nodes > 1000 && s.leaves > 0 && s.primitive_refs >= 400, "{s:?}");
}

#[test]
fn grid_clustered_and_mixed_sizes_match_brute_force() {
    let mut rng = Rng(3);
    let mut v = Vec::new();
    for c in [Vec3::new(-5.0, 0.0, 0.0), Vec3::new(4.0, 3.0, -2.0), Vec3::ZERO] {
        for _ in 0..150 {
            v.push(Sphere::new(c + rng.vec(-0.05, 0.05), rng.range(1e-3, 0.02)));
        }
    }
    v.push(Sphere::new(Vec3::new(0.0, 10.0, 0.0), 8.0)); // huge among tiny
    v.push(Sphere::new(Vec3::new(1.0, 1.0, 1.0), 1e-5));
    check(&spheres(v), 4);
}

#[test]
fn grid_triangles_match_brute_force() {
    let mut rng = Rng(5);
    let g = Geometry { triangles: random_triangles(&mut rng, 400, 0.2), ..Default::default() };
    check(&g, 6);
    // Long thin and large triangles, which the clipped refinement lists row by row.
    let g = Geometry { triangles: random_triangles(&mut rng, 60, 1.5), ..Default::default() };
    check(&g, 7);
}

#[test]
fn grid_spheres_and_triangles_match_brute_force() {
    let mut rng = Rng(8);
    let mut g = spheres(random_spheres(&mut rng, 300, 0.005, 0.1));
    g.triangles = random_triangles(&mut rng, 200, 0.3);
    // A large floor, as in the sphereflake (a "teapot in a stadium").
    let (s, z) = (20.0, -1.0);
    g.triangles.push(Triangle::new(Vec3::new(-s, -s, z), Vec3::new(s, -s, z), Vec3::new(s, s, z)));
    g.triangles.push(Triangle::new(Vec3::new(-s, -s, z), Vec3::new(s, s, z), Vec3::new(-s, s, z)));
    for (lambda, seed) in [(0.01, 9), (1.0, 10), (8.0, 11), (100.0, 12)] {
        check_with(&g, lambda, DEFAULT_MAX_CELLS, seed, 3000);
    }
    // With `separate_large` the floor leaves the cells, and the grid shrinks to the rest.
    let grid = UniformGrid::build_with(&g, 8.0, DEFAULT_MAX_CELLS, true);
    let floor = g.primitive_count() as u32 - 2;
    assert_eq!(grid.side, vec![floor, floor + 1]);
    assert!(grid.bounds.max.x < 2.0 && grid.bounds.min.z > -1.5, "{:?}", grid.bounds);
}

#[test]
fn grid_sphereflake_matches_brute_force() {
    let scene = builtin::build("sphereflake", &Defines::parse(&["level=3"]).unwrap()).unwrap();
    let mut g = spheres(scene.spheres.iter().map(|s| s.sphere).collect());
    for m in &scene.meshes {
        g.triangles.extend((0..m.mesh.indices.len()).map(|f| m.mesh.triangle(f)));
    }
    check(&g, 13);
}

#[test]
fn grid_degenerate_scenes_match_brute_force() {
    let mut rng = Rng(14);
    // None.
    let grid = check(&Geometry::default(), 15);
    let s = Accelerator::<Geometry>::stats(&grid);
    assert_eq!((s.leaves, s.primitive_refs), (0, 0));
    // One sphere, one triangle, one point-like sphere.
    check(&spheres(vec![Sphere::new(Vec3::new(0.3, -0.2, 0.1), 0.5)]), 16);
    check(&Geometry { triangles: random_triangles(&mut rng, 1, 0.5), ..Default::default() }, 17);
    check(&spheres(vec![Sphere::new(Vec3::new(2.0, 2.0, 2.0), 0.0)]), 18);
    // All coincident.
    check(&spheres(vec![Sphere::new(Vec3::new(1.0, 2.0, 3.0), 0.25); 60]), 19);
    let t = Triangle::new(Vec3::ZERO, Vec3::X, Vec3::Y);
    check(&Geometry { triangles: vec![t; 40], ..Default::default() }, 20);
    // All in one plane (z = 0.5): a flat grid with one cell on z.
    let flat: Vec<Triangle> = (0..300)
        .map(|_| {
            let c = rng.vec(-1.0, 1.0) * Vec3::new(1.0, 1.0, 0.0) + Vec3::new(0.0, 0.0, 0.5);
            let p = |rng: &mut Rng| c + rng.vec(-0.1, 0.1) * Vec3::new(1.0, 1.0, 0.0);
            Triangle::new(p(&mut rng), p(&mut rng), p(&mut rng))
        })
        .collect();
    let grid = check(&Geometry { triangles: flat, ..Default::default() }, 21);
    assert_eq!(grid.res[2], 1, "flat axis gets one cell: {:?}", grid.res);
    // All on a line (two flat axes), and points.
    let line: Vec<Sphere> = (0..200).map(|i| Sphere::new(Vec3::new(i as f32 * 0.01, 0.0, 0.0), 0.0)).collect();
    check(&spheres(line), 22);
}

/// Compares one ray with brute force (closest and any hit).
fn same_as_brute_force(g: &Geometry, grid: &UniformGrid, ray: &Ray, t_min: f32, t_max: f32) {
    let mut c = TraversalCounters::default();
    let bf = BruteForce::build(g, &AccelParams::default()).unwrap();
    let want = bf.closest_hit(g, ray, t_min, t_max, &mut c).map(|h| h.t);
    let got = grid.closest_hit(g, ray, t_min, t_max, &mut c).map(|h| h.t);
    let close = match (want, got) {
        (Some(w), Some(h)) => (h - w).abs() <= 1e-5 * w.abs(),
        (w, h) => w == h,
    };
    assert!(close, "{ray:?}: grid {got:?}, brute force {want:?}");
    assert_eq!(grid.any_hit(g, ray, t_min, t_max, &mut c), bf.any_hit(g, ray, t_min, t_max, &mut c), "{ray:?}");
}

#[test]
fn grid_rays_along_cell_boundaries_match_brute_force() {
    // Unit spheres touching on a lattice, so that with one cell per sphere every sphere's bounds end on cell
    // planes; and squares lying in those planes. Rays run in the planes, along the edges and through the
    // corners where cells meet.
    let n = 6;
    let mut g = Geometry::default();
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                g.spheres.push(Sphere::new(Vec3::new(x as f32, y as f32, z as f32), 0.5));
            }
        }
    }
    let grid = check_with(&g, 1.0, DEFAULT_MAX_CELLS, 33, 2000);
    assert_eq!(grid.res, [n as u32; 3]);
    let mut with_squares = g.clone();
    for k in 0..=n {
        let z = k as f32 - 0.5;
        let (a, b) = (-0.5, n as f32 - 0.5);
        with_squares.triangles.push(Triangle::new(Vec3::new(a, a, z), Vec3::new(b, a, z), Vec3::new(b, b, z)));
        with_squares.triangles.push(Triangle::new(Vec3::new(a, a, z), Vec3::new(b, b, z), Vec3::new(a, b, z)));
    }
    let mut rng = Rng(34);
    for scene in [&g, &with_squares] {
        let grid = UniformGrid::build_with(scene, 1.0, DEFAULT_MAX_CELLS, false);
        Accelerator::<Geometry>::validate(&grid, scene).unwrap();
        let plane = |i: usize| i as f32 - 0.5;
        for i in 0..=n {
            for j in 0..=n {
                // Along an edge where four cells meet, both ways, and on the faces between them.
                for dir in [Vec3::X, -Vec3::X] {
                    let o = Vec3::new(if dir.x > 0.0 { -3.0 } else { n as f32 + 2.0 }, plane(i), plane(j));
                    same_as_brute_force(scene, &grid, &Ray::new(o, dir), 0.0, f32::INFINITY);
                    let o = Vec3::new(o.x, plane(i), j as f32);
                    same_as_brute_force(scene, &grid, &Ray::new(o, dir), 0.0, f32::INFINITY);
                }
                // In a face plane (x fixed), in a random direction.
                let o = Vec3::new(plane(i), rng.range(-1.0, n as f32), rng.range(-1.0, n as f32));
                let d = Vec3::new(0.0, rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
                if d != Vec3::ZERO {
                    same_as_brute_force(scene, &grid, &Ray::new(o, d), 0.0, f32::INFINITY);
                }
                // Through a corner where eight cells meet, diagonally.
                let corner = Vec3::new(plane(i), plane(j), plane(rng.index(n + 1)));
                let d = Vec3::new(1.0, if i % 2 == 0 { 1.0 } else { -1.0 }, if j % 2 == 0 { 1.0 } else { -1.0 });
                same_as_brute_force(scene, &grid, &Ray::new(corner - d * 10.0, d), 0.0, f32::INFINITY);
                same_as_brute_force(scene, &grid, &Ray::new(corner, d), 0.0, f32::INFINITY);
            }
        }
    }
}

#[test]
fn grid_caps_cells_and_references() {
    let mut rng = Rng(23);
    let g = spheres(random_spheres(&mut rng, 500, 0.01, 0.1));
    for max_cells in [1, 2, 7, 1000] {
        let grid = check_with(&g, 64.0, max_cells, 24, 1000);
        assert!(grid.cell_count() as u64 <= max_cells, "{:?}", grid.res);
    }
    // Huge coincident spheres would each be listed in every cell: the budget lowers the resolution.
    let mut v = vec![Sphere::new(Vec3::ZERO, 10.0); 2000];
    v.extend(random_spheres(&mut rng, 2000, 0.001, 0.01));
    let g = spheres(v);
    let grid = check_with(&g, 1024.0, DEFAULT_MAX_CELLS, 25, 500);
    assert!(grid.refs.len() as u64 <= REFS_PER_PRIM * 4000, "{} refs", grid.refs.len());
}

#[test]
fn grid_unplaceable_primitives_are_tested_by_every_ray() {
    let mut rng = Rng(26);
    let mut g = spheres(random_spheres(&mut rng, 100, 0.01, 0.1));
    // A sphere of NaN centre and one of infinite radius: no cell can hold them.
    g.spheres.push(Sphere::new(Vec3::new(f32::NAN, 0.0, 0.0), 1.0));
    g.spheres.push(Sphere::new(Vec3::ZERO, f32::INFINITY));
    let grid = check(&g, 27);
    assert_eq!(grid.side, vec![100, 101]);
    // Coordinates near the largest float: everything goes to the side list, answers stay exact.
    let g = spheres(vec![Sphere::new(Vec3::splat(-3e38), 1e37), Sphere::new(Vec3::splat(3e38), 1e37)]);
    check(&g, 28);
}

#[test]
fn grid_queries_never_panic_on_odd_rays() {
    let mut rng = Rng(29);
    let g = spheres(random_spheres(&mut rng, 200, 0.01, 0.1));
    let grid = UniformGrid::build_with(&g, DEFAULT_LAMBDA, DEFAULT_MAX_CELLS, false);
    let mut c = TraversalCounters::default();
    let odd = [
        (Vec3::ZERO, Vec3::ZERO),
        (Vec3::splat(f32::NAN), Vec3::X),
        (Vec3::ZERO, Vec3::new(f32::NAN, 1.0, 0.0)),
        (Vec3::splat(f32::INFINITY), -Vec3::ONE),
        (Vec3::new(-1e30, 0.0, 0.0), Vec3::X),
        (Vec3::new(0.0, 0.0, 1e-30), Vec3::new(1e-30, 1.0, -1e-38)),
    ];
    for (o, d) in odd {
        let r = Ray::new(o, d);
        for (t0, t1) in [(0.0, f32::INFINITY), (f32::NAN, 1.0), (1.0, 0.0), (-f32::INFINITY, f32::INFINITY)] {
            let _ = grid.closest_hit(&g, &r, t0, t1, &mut c);
            let _ = grid.any_hit(&g, &r, t0, t1, &mut c);
        }
    }
}

#[test]
fn grid_build_is_deterministic_across_thread_counts() {
    let mut rng = Rng(30);
    let mut g = spheres(random_spheres(&mut rng, 3000, 0.005, 0.08));
    g.triangles = random_triangles(&mut rng, 500, 0.5);
    let build = |threads| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| UniformGrid::build_with(&g, DEFAULT_LAMBDA, DEFAULT_MAX_CELLS, false))
    };
    let (a, b) = (build(1), build(4));
    assert_eq!((a.res, &a.offsets, &a.refs), (b.res, &b.offsets, &b.refs));
}

#[test]
fn grid_remap_follows_a_permutation() {
    let mut rng = Rng(31);
    let g = spheres(random_spheres(&mut rng, 300, 0.01, 0.1));
    let mut grid = UniformGrid::build_with(&g, DEFAULT_LAMBDA, DEFAULT_MAX_CELLS, false);
    // Reverse the primitive order, as a caller following `leaf_order` would.
    let n = g.spheres.len() as u32;
    let new_id: Vec<u32> = (0..n).map(|i| n - 1 - i).collect();
    let reversed = spheres(g.spheres.iter().rev().copied().collect());
    Accelerator::<Geometry>::remap_primitives(&mut grid, &new_id);
    Accelerator::<Geometry>::validate(&grid, &reversed).unwrap();
}

#[test]
fn grid_registry_and_parameters() {
    let mut rng = Rng(32);
    let g = spheres(random_spheres(&mut rng, 50, 0.01, 0.1));
    assert!(accel::NAMES.contains(&"grid"));
    let p = AccelParams::parse(&["lambda=2", "max_cells=5000"]).unwrap();
    let a = accel::build("grid", &g, &p).unwrap();
    assert_eq!(a.name(), "grid");
    assert!(a.stats().nodes <= 5000);
    a.validate(&g).unwrap();
    let p = AccelParams::parse(&["separate_large=1"]).unwrap();
    accel::build("grid", &g, &p).unwrap().validate(&g).unwrap();
    for bad in ["lambda=0", "lambda=nan", "lambda=x", "max_cells=0", "cells=3", "separate_large=2"] {
        assert!(accel::build("grid", &g, &AccelParams::parse(&[bad]).unwrap()).is_err(), "{bad} accepted");
    }
}

#[test]
fn grid_counts_cells_and_tests() {
    let g = spheres(vec![Sphere::new(Vec3::new(0.0, 0.0, 0.0), 0.1), Sphere::new(Vec3::new(5.0, 0.0, 0.0), 0.1)]);
    let grid = UniformGrid::build_with(&g, 1000.0, DEFAULT_MAX_CELLS, false);
    let mut c = TraversalCounters::default();
    let hit = grid.closest_hit(&g, &Ray::new(Vec3::new(-1.0, 0.0, 0.0), Vec3::X), 0.0, f32::INFINITY, &mut c);
    assert_eq!(hit.map(|h| h.prim), Some(0));
    // It stopped in the first sphere's cells, long before the second one.
    assert!(c.nodes_visited >= 1 && c.nodes_visited < u64::from(grid.res[0]) / 2, "{c:?} {:?}", grid.res);
    assert_eq!(c.intersection_tests, 1);
}
