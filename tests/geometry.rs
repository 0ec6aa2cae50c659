//! Ray–sphere and ray–triangle tests against analytic answers.

use raylab::geometry::{Ray, Sphere, Triangle, Vec3, offset_ray_origin};

fn v(x: f32, y: f32, z: f32) -> Vec3 {
    Vec3::new(x, y, z)
}

#[test]
fn sphere_hit_from_outside() {
    let s = Sphere::new(v(0.0, 0.0, -5.0), 1.0);
    let t = s.intersect(&Ray::new(Vec3::ZERO, v(0.0, 0.0, -1.0)), 0.0, f32::INFINITY).unwrap();
    assert!((t - 4.0).abs() < 1e-5, "{t}");
}

#[test]
fn sphere_hit_from_inside_gives_the_far_side() {
    let s = Sphere::new(Vec3::ZERO, 2.0);
    let t = s.intersect(&Ray::new(v(0.5, 0.0, 0.0), Vec3::X), 0.0, f32::INFINITY).unwrap();
    assert!((t - 1.5).abs() < 1e-5, "{t}");
}

#[test]
fn sphere_tangent_ray_touches_once() {
    let s = Sphere::new(Vec3::ZERO, 1.0);
    let t = s.intersect(&Ray::new(v(0.0, 1.0, -5.0), Vec3::Z), 0.0, f32::INFINITY).unwrap();
    assert!((t - 5.0).abs() < 1e-3, "{t}");
}

#[test]
fn sphere_miss_and_behind() {
    let s = Sphere::new(v(0.0, 0.0, -5.0), 1.0);
    assert_eq!(s.intersect(&Ray::new(Vec3::ZERO, v(0.0, 1.0, -1.0)), 0.0, f32::INFINITY), None);
    // The sphere lies behind the ray origin.
    assert_eq!(s.intersect(&Ray::new(Vec3::ZERO, Vec3::Z), 0.0, f32::INFINITY), None);
    // Hit beyond t_max is no hit.
    assert_eq!(s.intersect(&Ray::new(Vec3::ZERO, Vec3::NEG_Z), 0.0, 3.0), None);
}

/// The textbook form: discriminant `b'² − a c`, roots `(−b' ± √Δ) / a`.
fn textbook(s: &Sphere, ray: &Ray) -> Option<f32> {
    let f = ray.origin - s.center;
    let a = ray.dir.dot(ray.dir);
    let b = f.dot(ray.dir);
    let c = f.dot(f) - s.radius * s.radius;
    let disc = b * b - a * c;
    if disc < 0.0 {
        return None;
    }
    let t = (-b - disc.sqrt()) / a;
    (t > 0.0).then_some(t)
}

#[test]
fn tiny_sphere_far_away_is_hit_by_the_robust_form_and_missed_by_the_textbook_one() {
    // A unit sphere thousands of units away, aimed at half its radius off centre: the true discriminant is
    // 0.75, but |f|² ≈ 10⁸ leaves single precision with no digits for it in the textbook form.
    let (mut robust_hits, mut textbook_misses, mut cases) = (0, 0, 0);
    for k in 0..400 {
        let dist = 2_000.0 + 250.0 * k as f32;
        // Directions all around, so the rounding errors of b'² and a·c fall either way.
        let a = k as f32 * 2.399_963; // golden angle
        let dir_to_center = v(a.cos() * 0.6, a.sin() * 0.6, -0.8).normalize();
        let center = dir_to_center * dist;
        let s = Sphere::new(center, 1.0);
        let side = dir_to_center.any_orthonormal_vector();
        let ray = Ray::new(Vec3::ZERO, (center + side * 0.5).normalize());
        cases += 1;
        if let Some(t) = s.intersect(&ray, 0.0, f32::INFINITY) {
            // The near hit lies about √0.75 before the centre's distance.
            assert!((t - (dist - 0.75f32.sqrt())).abs() < 0.05, "dist {dist}: t {t}");
            robust_hits += 1;
        }
        if textbook(&s, &ray).is_none() {
            textbook_misses += 1;
        }
    }
    assert_eq!(robust_hits, cases, "the robust form must hit every time");
    assert!(textbook_misses > cases / 10, "the textbook form missed only {textbook_misses} of {cases}");
}

#[test]
fn triangle_inside_hits_outside_misses() {
    let tri = Triangle::new(v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(0.0, 1.0, 0.0));
    let h = tri.intersect(&Ray::new(v(0.2, 0.3, 1.0), Vec3::NEG_Z), 0.0, f32::INFINITY).unwrap();
    assert!((h.t - 1.0).abs() < 1e-6 && (h.u - 0.2).abs() < 1e-6 && (h.v - 0.3).abs() < 1e-6, "{h:?}");
    // Also from behind (no culling).
    assert!(tri.intersect(&Ray::new(v(0.2, 0.3, -1.0), Vec3::Z), 0.0, f32::INFINITY).is_some());
    for p in [v(0.6, 0.6, 1.0), v(-0.1, 0.5, 1.0), v(0.5, -0.01, 1.0), v(2.0, 2.0, 1.0)] {
        assert!(tri.intersect(&Ray::new(p, Vec3::NEG_Z), 0.0, f32::INFINITY).is_none(), "{p}");
    }
    // Parallel to the plane.
    assert!(tri.intersect(&Ray::new(v(-1.0, 0.2, 0.0), Vec3::X), 0.0, f32::INFINITY).is_none());
}

#[test]
fn rays_through_a_shared_edge_never_miss_both_triangles() {
    // A square split along its diagonal; rays aimed exactly at points of the diagonal, from all around.
    let (a, b, c, d) = (v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(1.0, 1.0, 0.0), v(0.0, 1.0, 0.0));
    let t1 = Triangle::new(a, b, c);
    let t2 = Triangle::new(a, c, d);
    let mut state = 12345u64;
    let mut rnd = || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    for _ in 0..100_000 {
        let s = rnd();
        let target = v(s, s, 0.0);
        let origin = v(rnd() * 10.0 - 5.0, rnd() * 10.0 - 5.0, 0.5 + rnd() * 10.0);
        let ray = Ray::new(origin, target - origin);
        let hit1 = t1.intersect(&ray, 0.0, f32::INFINITY).is_some();
        let hit2 = t2.intersect(&ray, 0.0, f32::INFINITY).is_some();
        assert!(hit1 || hit2, "ray from {origin} to {target} slipped through the edge");
    }
}

#[test]
fn offset_origin_leaves_the_surface() {
    // A point on a sphere far from the origin: the offset ray must not re-hit the sphere it leaves.
    for scale in [1e-3f32, 1.0, 1e3, 1e5] {
        let s = Sphere::new(v(scale, scale * 0.5, -scale), scale * 0.01);
        let n = v(1.0, 1.0, 1.0).normalize();
        let p = s.center + n * s.radius;
        let o = offset_ray_origin(p, n);
        let away = Ray::new(o, (n + v(0.3, -0.2, 0.1)).normalize());
        assert_eq!(s.intersect(&away, 0.0, f32::INFINITY), None, "scale {scale}");
    }
}

/// The rule behind `SurfacePoint::leaving_ray`: a ray that starts on a sphere hit from outside, or on a
/// triangle, and moves to the side of the geometric normal never hits that primitive again — so skipping its
/// test changes nothing. Checked on the surfaces the renderer makes (hits of camera rays, spawn offsets).
#[test]
fn a_ray_leaving_a_primitive_outward_never_hits_it_again() {
    use raylab::accel::{Hit, PrimitiveSet};
    use raylab::scene::Geometry;
    let mut state = 7u64;
    let mut rnd = || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
    };
    let g = Geometry::from_primitives(
        vec![Sphere::new(v(0.3, -0.2, 0.1), 0.7), Sphere::new(v(40.0, 10.0, -5.0), 0.01)],
        vec![Triangle::new(v(-3.0, -1.0, -3.0), v(3.0, -1.2, -3.0), v(0.0, -0.9, 4.0))],
    );
    let mut checked = 0;
    for _ in 0..20_000 {
        let prim = (rnd().abs() * 2.999) as u32;
        let target = PrimitiveSet::bounds(&g, prim).center() + v(rnd(), rnd(), rnd()) * 0.5;
        let origin = target + v(rnd(), rnd(), rnd()).normalize() * 20.0;
        let ray = Ray::new(origin, target - origin);
        let Some((t, u, w)) = g.intersect(prim, &ray, 0.0, f32::INFINITY) else { continue };
        let sp = g.surface(&ray, &Hit { t, prim, u, v: w });
        let dir = v(rnd(), rnd(), rnd());
        let leaving = sp.leaving_ray(sp.spawn_origin(true), dir);
        if leaving.leaves_prim == prim {
            checked += 1;
            let plain = Ray::new(leaving.origin, leaving.dir);
            assert_eq!(g.intersect(prim, &plain, 0.0, f32::INFINITY), None, "prim {prim}, {plain:?}");
            assert_eq!(g.intersect(prim, &leaving, 0.0, f32::INFINITY), None);
        } else {
            assert_eq!(leaving.leaves_prim, Ray::NO_PRIM);
            assert!(dir.dot(sp.normal) <= 0.0 || !sp.front_face);
        }
    }
    assert!(checked > 3_000, "only {checked} rays left a primitive");
}

mod across_the_supported_range {
    //! Properties of the primitive tests at every scale of `geometry::SupportedRange`.

    use proptest::prelude::*;
    use raylab::geometry::{Ray, Sphere, SupportedRange, Triangle, Vec3};

    fn unit(a: f32, b: f32, c: f32) -> Vec3 {
        Vec3::new(a, b + 0.37 * a, c - 0.21 * b).normalize_or(Vec3::X)
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 2000, failure_persistence: None, ..ProptestConfig::default() })]

        /// A ray aimed at a sphere's centre from outside, up to 2²⁰ radii away, hits it, and its box (rounded
        /// outward) contains the points of the sphere.
        #[test]
        fn aimed_at_a_sphere_centre(
            scale in -60i32..=56, c in (-4f32..4.0, -4f32..4.0, -4f32..4.0), r_exp in -8i32..=0,
            dist in 1.001f32..1_048_576.0, d in (-1f32..1.0, -1f32..1.0, -1f32..1.0), len_exp in -40i32..=40,
        ) {
            let k = 2f32.powi(scale);
            let r = 2f32.powi(r_exp) * k;
            prop_assume!(r >= SupportedRange::MIN_EXTENT);
            let s = Sphere::new(Vec3::new(c.0, c.1, c.2) * k, r);
            let origin = s.center + unit(d.0, d.1, d.2) * (r * dist);
            let dir = (s.center - origin) * 2f32.powi(len_exp - (s.center - origin).abs().max_element().log2() as i32);
            let t = s.intersect(&Ray::new(origin, dir), 0.0, f32::INFINITY);
            prop_assert!(t.is_some(), "missed: {s:?} from {origin:?} along {dir:?}");
            // The box holds the sphere: every point of it, in double precision.
            let b = s.bounds();
            let n = unit(d.1, d.2, d.0);
            for axis in 0..3 {
                for sign in [-1.0f64, 1.0] {
                    // The sphere's extreme point on this axis.
                    let p = f64::from(s.center[axis]) + f64::from(r) * sign;
                    prop_assert!(f64::from(b.min[axis]) <= p && p <= f64::from(b.max[axis]));
                }
                let q = f64::from(s.center[axis]) + f64::from(r) * f64::from(n[axis]);
                prop_assert!(f64::from(b.min[axis]) <= q && q <= f64::from(b.max[axis]));
            }
        }

        /// A ray aimed at a triangle's centroid, up to 2¹⁶ inradii away and at least 2⁻⁴ rad from its plane, hits
        /// it, at a distance within a few units in the last place of the centroid's.
        #[test]
        fn aimed_at_a_triangle_centroid(
            scale in -60i32..=56, p0 in (-4f32..4.0, -4f32..4.0, -4f32..4.0), e in (-1f32..1.0, -1f32..1.0, -1f32..1.0),
            m in (-1f32..1.0, -1f32..1.0, -1f32..1.0), sizes in (4f32..8.0, 4f32..8.0), turn in 0.5f32..2.6,
            dist in 1f32..65536.0, elevation in (1.0f32 / 16.0)..std::f32::consts::FRAC_PI_2, azimuth in 0f32..std::f32::consts::TAU,
        ) {
            let k = 2f32.powi(scale);
            // Two edges at an angle of 0.5 to 2.6 rad in the plane of normal `m`: no slivers.
            let m = unit(m.0, m.1, m.2);
            let e1 = (unit(e.0, e.1, e.2) - m * unit(e.0, e.1, e.2).dot(m)).normalize_or(m.any_orthonormal_vector());
            let e2 = e1 * turn.cos() + m.cross(e1) * turn.sin();
            let a = Vec3::new(p0.0, p0.1, p0.2);
            let unit_tri = Triangle::new(a, a + e1 * sizes.0, a + e2 * sizes.1);
            let tri = Triangle::new(unit_tri.v[0] * k, unit_tri.v[1] * k, unit_tri.v[2] * k);
            // Measured at unit scale, where the squares cannot overflow.
            let n = (unit_tri.v[1] - unit_tri.v[0]).cross(unit_tri.v[2] - unit_tri.v[0]);
            let side = |i: usize| (unit_tri.v[(i + 1) % 3] - unit_tri.v[i]).length();
            let inradius = n.length() / (side(0) + side(1) + side(2)) * k;
            let centroid = (tri.v[0] + tri.v[1] + tri.v[2]) * (1.0 / 3.0);
            // A direction `elevation` rad above the plane.
            let nn = n.normalize();
            let t0 = nn.any_orthonormal_vector();
            let along = t0 * azimuth.cos() + nn.cross(t0) * azimuth.sin();
            let u = nn * elevation.sin() + along * elevation.cos();
            let dist = dist.min(2f32.powi(58 - scale.max(0)));
            let origin = centroid + u * (inradius * dist);
            prop_assume!(origin.abs().max_element() <= 4.0 * SupportedRange::MAX_COORD);
            let ray = Ray::new(origin, centroid - origin);
            let hit = tri.intersect(&ray, 0.0, f32::INFINITY);
            prop_assert!(hit.is_some(), "missed: {tri:?} from {origin:?}");
            let t = hit.unwrap().t;
            prop_assert!((t - 1.0).abs() < 1e-4, "t {t}");
        }
    }
}
