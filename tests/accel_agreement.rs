//! The one test suite every acceleration structure in the registry must pass: for random and degenerate
//! scenes and rays, its closest hit and any-hit answers equal brute force's, ray by ray and exactly (the same
//! primitive at the same distance). A new structure gets these tests by being registered; the adversarial
//! families, queries and parameter settings are in `accel_adversarial.rs`.

use proptest::prelude::*;
use raylab::accel::{self, AccelParams, Accelerator, BruteForce, Build, PrimitiveSet, TraversalCounters};
use raylab::geometry::{LinearCurves, Ray, SdfGrid, Sphere, Triangle, Vec3};
use raylab::scene::Geometry;

fn geometry(spheres: Vec<Sphere>, triangles: Vec<Triangle>) -> Geometry {
    Geometry::from_primitives(spheres, triangles)
}

/// Checks every registered structure against brute force on `rays`; returns the first disagreement.
fn check_all(g: &Geometry, rays: &[Ray]) -> Result<(), String> {
    let params = AccelParams::default();
    let reference = BruteForce::build(g, &params).map_err(|e| e.to_string())?;
    let mut c = TraversalCounters::default();
    for name in accel::NAMES {
        let a = accel::build(name, g, &params).map_err(|e| format!("{name}: build failed: {e}"))?;
        a.validate(g).map_err(|e| format!("{name}: invalid after build: {e}"))?;
        for (k, ray) in rays.iter().enumerate() {
            let want = reference.closest_hit(g, ray, 0.0, f32::INFINITY, &mut c);
            let got = a.closest_hit(g, ray, 0.0, f32::INFINITY, &mut c);
            // Exactly: the same primitive at the same distance (ties go to the lowest index in every structure).
            if want != got {
                return Err(format!("{name}: ray {k} {ray:?}: got {got:?}, brute force {want:?}"));
            }
            // Any-hit, unbounded and bounded just before / after the nearest hit.
            let limits = match want {
                Some(w) => vec![f32::INFINITY, w.t * 0.999, w.t * 1.001],
                None => vec![f32::INFINITY, 1.0],
            };
            for t_max in limits {
                let w = reference.any_hit(g, ray, 0.0, t_max, &mut c);
                let h = a.any_hit(g, ray, 0.0, t_max, &mut c);
                if w != h {
                    return Err(format!("{name}: ray {k} {ray:?}: any_hit(t_max {t_max}) {h}, brute force {w}"));
                }
            }
        }
    }
    Ok(())
}

fn v(x: f32, y: f32, z: f32) -> Vec3 {
    Vec3::new(x, y, z)
}

/// Scene layouts: uniform, clustered, huge and tiny mixed, all coincident, all in one plane.
#[derive(Clone, Copy, Debug)]
enum Layout {
    Uniform,
    Clustered,
    MixedSizes,
    Coincident,
    Planar,
}

fn layout() -> impl Strategy<Value = Layout> {
    prop_oneof![
        Just(Layout::Uniform),
        Just(Layout::Clustered),
        Just(Layout::MixedSizes),
        Just(Layout::Coincident),
        Just(Layout::Planar)
    ]
}

fn place(l: Layout, p: (f32, f32, f32), cluster: usize) -> Vec3 {
    match l {
        Layout::Uniform | Layout::MixedSizes => v(p.0, p.1, p.2) * 10.0,
        Layout::Clustered => {
            v(p.0, p.1, p.2) * 0.3 + v([-6.0, 0.0, 5.0][cluster % 3], [4.0, -3.0, 0.0][cluster % 3], 0.0)
        }
        Layout::Coincident => v(1.0, 2.0, 3.0),
        Layout::Planar => v(p.0 * 10.0, 0.5, p.2 * 10.0),
    }
}

fn unit() -> impl Strategy<Value = f32> {
    -1.0f32..1.0
}

fn point() -> impl Strategy<Value = (f32, f32, f32)> {
    (unit(), unit(), unit())
}

fn spheres(max: usize) -> impl Strategy<Value = Vec<Sphere>> {
    (layout(), prop::collection::vec((point(), 0.0f32..1.0, 0usize..3), 0..max)).prop_map(|(l, items)| {
        items
            .into_iter()
            .map(|(p, r, c)| {
                let radius = match l {
                    Layout::MixedSizes if r > 0.9 => 3.0 + r * 5.0,
                    Layout::MixedSizes => 1e-3 + r * 1e-2,
                    _ => 0.05 + r * 0.6,
                };
                Sphere::new(place(l, p, c), radius)
            })
            .collect()
    })
}

fn triangles(max: usize) -> impl Strategy<Value = Vec<Triangle>> {
    (layout(), prop::collection::vec((point(), point(), point(), 0usize..3), 0..max)).prop_map(|(l, items)| {
        items
            .into_iter()
            .map(|(a, b, c, k)| {
                let base = place(l, a, k);
                let size = if matches!(l, Layout::MixedSizes) && a.0 > 0.5 { 8.0 } else { 0.8 };
                let mut e1 = v(b.0, b.1, b.2) * size;
                let mut e2 = v(c.0, c.1, c.2) * size;
                if matches!(l, Layout::Planar) {
                    e1.y = 0.0;
                    e2.y = 0.0;
                }
                Triangle::new(base, base + e1, base + e2)
            })
            .collect()
    })
}

/// Rays: general, from near the scene's centre (inside objects), axis-parallel with zero direction components,
/// and grazing (aimed at primitives' silhouettes) — the kinds are mixed in every case.
/// A ray as drawn: kind, origin, direction.
type RaySpec = (u8, (f32, f32, f32), (f32, f32, f32));

fn rays(max: usize) -> impl Strategy<Value = Vec<RaySpec>> {
    prop::collection::vec((0u8..4, point(), point()), 1..max)
}

fn make_rays(g: &Geometry, spec: &[RaySpec]) -> Vec<Ray> {
    let n = g.primitive_count() as u32;
    spec.iter()
        .enumerate()
        .map(|(k, &(kind, o, d))| {
            let mut dir = v(d.0, d.1, d.2);
            if dir.length_squared() < 1e-6 {
                dir = Vec3::X;
            }
            match kind {
                0 => Ray::new(v(o.0, o.1, o.2) * 20.0, dir),
                1 => Ray::new(v(o.0, o.1, o.2) * 2.0, dir),
                2 => {
                    // Axis-parallel: two zero components.
                    let axis = k % 3;
                    let mut d = Vec3::ZERO;
                    d[axis] = if d.x + o.0 >= 0.0 { 1.0 } else { -1.0 };
                    Ray::new(v(o.0, o.1, o.2) * 12.0, d)
                }
                _ => {
                    // Grazing: aimed at a point on the boundary of a primitive's bounds.
                    if n == 0 {
                        return Ray::new(v(o.0, o.1, o.2) * 20.0, dir);
                    }
                    let b = PrimitiveSet::bounds(g, k as u32 % n);
                    let target = v(b.max.x, b.center().y, b.center().z);
                    let origin = target + v(-d.0.abs() - 0.1, d.1 * 3.0, -20.0);
                    Ray::new(origin, target - origin)
                }
            }
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn spheres_agree_with_brute_force(s in spheres(160), r in rays(48)) {
        let g = geometry(s, vec![]);
        let rays = make_rays(&g, &r);
        prop_assert_eq!(check_all(&g, &rays), Ok(()));
    }

    #[test]
    fn triangles_agree_with_brute_force(t in triangles(120), r in rays(48)) {
        let g = geometry(vec![], t);
        let rays = make_rays(&g, &r);
        prop_assert_eq!(check_all(&g, &rays), Ok(()));
    }

    #[test]
    fn mixed_scenes_agree_with_brute_force(s in spheres(80), t in triangles(80), r in rays(48)) {
        let g = geometry(s, t);
        let rays = make_rays(&g, &r);
        prop_assert_eq!(check_all(&g, &rays), Ok(()));
    }
}

/// A deterministic pseudo-random stream for the larger fixed cases.
fn lcg(state: &mut u64) -> f32 {
    *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    ((*state >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
}

#[test]
fn empty_scene() {
    let g = geometry(vec![], vec![]);
    let rays = [Ray::new(Vec3::ZERO, Vec3::X), Ray::new(Vec3::ONE, Vec3::NEG_Y)];
    assert_eq!(check_all(&g, &rays), Ok(()));
}

#[test]
fn one_primitive() {
    for g in [
        geometry(vec![Sphere::new(Vec3::ZERO, 1.0)], vec![]),
        geometry(vec![], vec![Triangle::new(Vec3::ZERO, Vec3::X, Vec3::Y)]),
    ] {
        let rays: Vec<Ray> = (0..200)
            .map(|k| {
                let a = k as f32 * 0.1;
                Ray::new(v(a.cos() * 3.0, a.sin() * 3.0, 2.0), v(-a.cos(), -a.sin(), -0.6 + (k % 7) as f32 * 0.05))
            })
            .collect();
        assert_eq!(check_all(&g, &rays), Ok(()));
    }
}

#[test]
fn thousands_of_spheres_and_triangles() {
    let mut s = 7u64;
    let spheres: Vec<Sphere> = (0..4000)
        .map(|_| Sphere::new(v(lcg(&mut s), lcg(&mut s), lcg(&mut s)) * 20.0, 0.05 + 0.3 * lcg(&mut s).abs()))
        .collect();
    let triangles: Vec<Triangle> = (0..2000)
        .map(|_| {
            let p = v(lcg(&mut s), lcg(&mut s), lcg(&mut s)) * 20.0;
            Triangle::new(p, p + v(lcg(&mut s), lcg(&mut s), lcg(&mut s)), p + v(lcg(&mut s), lcg(&mut s), lcg(&mut s)))
        })
        .collect();
    let g = geometry(spheres, triangles);
    let rays: Vec<Ray> = (0..3000)
        .map(|_| Ray::new(v(lcg(&mut s), lcg(&mut s), lcg(&mut s)) * 25.0, v(lcg(&mut s), lcg(&mut s), lcg(&mut s))))
        .collect();
    assert_eq!(check_all(&g, &rays), Ok(()));
}

/// Voxels of signed distance grids (a sampled sphere turned and stretched, a torus with corners exactly on the
/// surface) and segments of curves (tapering, with joints, and a segment inside its neighbour's sphere) among
/// spheres and triangles: each structure finds the same primitive at the same distance as brute force, rays
/// from far away, from inside the grids' surfaces and the tubes, along the voxels' faces and the curves' axes.
#[test]
fn sdf_grids_and_curves_agree_with_brute_force() {
    use glam::Affine3A;
    let n = 9usize;
    let field = |f: &dyn Fn(Vec3) -> f32| -> std::sync::Arc<[f32]> {
        let mut values = Vec::new();
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    values.push(f(v(i as f32, j as f32, k as f32) / (n - 1) as f32 - Vec3::splat(0.5)));
                }
            }
        }
        values.into()
    };
    let ball = field(&|p| p.length() - 0.3);
    // Radius 0.25 about the axis, 0.125 across: grid points at distance 0.375 from the axis in the z = 0
    // plane lie exactly on the surface, so voxels touch it at their corners.
    let torus = field(&|p| ((p.x * p.x + p.y * p.y).sqrt() - 0.25).hypot(p.z) - 0.125);
    let mut s = 11u64;
    let spheres: Vec<Sphere> =
        (0..40).map(|_| Sphere::new(v(lcg(&mut s), lcg(&mut s), lcg(&mut s)) * 3.0, 0.2)).collect();
    let triangles: Vec<Triangle> = (0..40)
        .map(|_| {
            let p = v(lcg(&mut s), lcg(&mut s), lcg(&mut s)) * 3.0;
            Triangle::new(p, p + v(lcg(&mut s), lcg(&mut s), lcg(&mut s)), p + v(lcg(&mut s), lcg(&mut s), lcg(&mut s)))
        })
        .collect();
    let mut g = geometry(spheres, triangles);
    let turned = Affine3A::from_rotation_y(0.4) * Affine3A::from_scale(glam::Vec3::new(2.0, 1.0, 1.5));
    g.push_sdf_grid(SdfGrid::new([n, n, n], ball, turned, true).unwrap(), 0);
    let moved =
        Affine3A::from_translation(glam::Vec3::new(0.5, -1.0, 0.0)) * Affine3A::from_scale(glam::Vec3::splat(1.5));
    g.push_sdf_grid(SdfGrid::new([n, n, n], torus, moved, false).unwrap(), 0);
    let points = vec![
        [-2.0, 1.0, -1.0, 0.3],
        [-1.0, 1.5, 0.0, 0.2],
        [0.0, 1.0, 1.0, 0.1],
        [0.05, 1.0, 1.0, 0.25],
        [1.0, 2.0, 1.0, 0.05],
        [2.0, -2.0, 0.0, 0.2],
        [2.0, -1.0, 0.0, 0.2],
    ];
    g.push_curves(LinearCurves::new(points, &[0, 5]).unwrap(), 0);
    assert!(g.shapes.len() > 100, "{} voxels and segments", g.shapes.len());
    let mut rays: Vec<Ray> = (0..1500)
        .map(|_| Ray::new(v(lcg(&mut s), lcg(&mut s), lcg(&mut s)) * 6.0, v(lcg(&mut s), lcg(&mut s), lcg(&mut s))))
        .collect();
    // From inside the ball, and along the torus grid's voxel faces (x = 0.5 + 1.5 i/8 in the world) through
    // its middle.
    rays.extend(
        (0..300).map(|_| {
            Ray::new(v(lcg(&mut s), lcg(&mut s), lcg(&mut s)) * 0.2, v(lcg(&mut s), lcg(&mut s), lcg(&mut s)))
        }),
    );
    // Aimed at the voxels and segments.
    let first = (g.spheres.len() + g.triangles.len()) as u32;
    rays.extend((0..600).map(|k| {
        let b = PrimitiveSet::bounds(&g, first + (k * 7919) % g.shapes.len() as u32);
        let o = v(lcg(&mut s), lcg(&mut s), lcg(&mut s)) * 8.0;
        Ray::new(o, b.center() + b.extent() * v(lcg(&mut s), lcg(&mut s), lcg(&mut s)) * 0.5 - o)
    }));
    // Along the curves' axes, and from their control points.
    rays.extend([
        Ray::new(v(-3.0, 0.5, -2.0), v(1.0, 0.5, 1.0)),
        Ray::new(v(2.0, -3.0, 0.0), Vec3::Y),
        Ray::new(v(0.0, 1.0, 1.0), Vec3::X),
        Ray::new(v(-1.0, 1.5, 0.0), v(0.3, -1.0, 0.2)),
    ]);
    rays.extend((0..=8).flat_map(|i| {
        let x = 0.5 + 1.5 * (i as f32 / 8.0);
        [
            Ray::new(v(x, -3.0, 0.75), Vec3::Y),
            Ray::new(v(x, -0.25, -3.0), Vec3::Z),
            Ray::new(v(x, -4.0, 0.7), v(0.0, 1.0, 0.02)),
        ]
    }));
    // The rays meet every kind: count the closest hits on voxels and on segments.
    let brute = BruteForce::build(&g, &AccelParams::default()).unwrap();
    let mut c = TraversalCounters::default();
    let first_shape = (g.spheres.len() + g.triangles.len()) as u32;
    let (mut voxels, mut segments) = (0, 0);
    for r in &rays {
        if let Some(h) = brute.closest_hit(&g, r, 0.0, f32::INFINITY, &mut c).filter(|h| h.prim >= first_shape) {
            match g.shapes[(h.prim - first_shape) as usize].kind {
                raylab::geometry::ShapeKind::Voxel { .. } => voxels += 1,
                raylab::geometry::ShapeKind::Segment { .. } => segments += 1,
            }
        }
    }
    assert!(voxels > 50 && segments > 20, "{voxels} voxel hits, {segments} segment hits");
    assert_eq!(check_all(&g, &rays), Ok(()));
}

/// The fixed cases above under every SIMD path this processor has. (Tests running meanwhile take whichever path
/// is set; every path must answer exactly.)
#[test]
fn every_simd_path_agrees_with_brute_force() {
    for path in accel::simd::available() {
        accel::simd::force(path).unwrap();
        one_primitive();
        thousands_of_spheres_and_triangles();
        sdf_grids_and_curves_agree_with_brute_force();
    }
}

#[test]
fn every_structure_reports_statistics() {
    let g = geometry((0..500).map(|i| Sphere::new(v(i as f32, 0.0, 0.0), 0.4)).collect(), vec![]);
    for name in accel::NAMES {
        let a = accel::build(name, &g, &AccelParams::default()).unwrap();
        let s = a.stats();
        assert!(s.nodes >= 1 && s.leaves >= 1, "{name}: {s:?}");
        assert!(s.primitive_refs >= 500, "{name}: {s:?}");
        let mut c = TraversalCounters::default();
        assert!(a.closest_hit(&g, &Ray::new(v(-5.0, 0.0, 0.0), Vec3::X), 0.0, f32::INFINITY, &mut c).is_some());
        assert!(c.intersection_tests > 0, "{name}: no tests counted");
    }
}

#[test]
fn unknown_parameters_are_errors_naming_the_valid_ones() {
    let g = geometry(vec![Sphere::new(Vec3::ZERO, 1.0)], vec![]);
    for name in accel::NAMES {
        let params = AccelParams::parse(&["no_such_key=1"]).unwrap();
        let err = accel::build(name, &g, &params).err().expect("unknown key accepted").to_string();
        assert!(err.contains("no_such_key") && err.contains("valid"), "{name}: {err}");
    }
    let err = accel::build("no_such_structure", &g, &AccelParams::default()).err().unwrap().to_string();
    assert!(err.contains("bvh"), "{err}");
}
