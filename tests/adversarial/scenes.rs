//! The scene families of the adversarial suite, generated from a seed in unit coordinates and placed at a
//! power-of-two scale.

use raylab::geometry::robust::{next_down, next_up};
use raylab::geometry::{Sphere, SupportedRange, Triangle, Vec3};
use raylab::scene::Geometry;

/// SplitMix64: the scene families are generated from a seed, so a case is its few parameters.
pub struct Rng(pub u64);

impl Rng {
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    pub fn f(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.f()
    }
    pub fn vec(&mut self, r: f32) -> Vec3 {
        Vec3::new(self.range(-r, r), self.range(-r, r), self.range(-r, r))
    }
    pub fn index(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// The scene families.
#[derive(Clone, Copy, Debug)]
pub enum Family {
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

pub const FAMILIES: [Family; 9] = [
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

pub fn v(x: f32, y: f32, z: f32) -> Vec3 {
    Vec3::new(x, y, z)
}

/// The twelve triangles of the closed box `lo..hi` (two per face, outward winding); `flip` splits each face
/// along the other diagonal, so that neighbouring boxes meet with differently split shared faces.
pub fn box_mesh(lo: Vec3, hi: Vec3, flip: bool, out: &mut Vec<Triangle>) {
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
pub fn unit_scene(family: Family, n: usize, seed: u64) -> (Vec<Sphere>, Vec<Triangle>) {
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
            if n.is_multiple_of(2) {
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

pub fn geometry(spheres: Vec<Sphere>, triangles: Vec<Triangle>) -> Geometry {
    Geometry::from_primitives(spheres, triangles)
}

/// The unit scene scaled by `2^scale` and shifted by `offset · 2^scale`.
pub fn scaled(family: Family, n: usize, seed: u64, scale: i32, offset: Vec3) -> Geometry {
    let (s, t) = unit_scene(family, n, seed);
    let k = 2f32.powi(scale);
    let place = |p: Vec3| p * k + offset * k;
    geometry(
        s.into_iter().map(|sp| Sphere::new(place(sp.center), sp.radius * k)).collect(),
        t.into_iter().map(|tr| Triangle::new(place(tr.v[0]), place(tr.v[1]), place(tr.v[2]))).collect(),
    )
}

pub fn in_range(g: &Geometry) -> bool {
    SupportedRange::check(&g.spheres, &g.triangles, &[]).is_ok()
}
