//! A sphere's texture coordinates and tangent follow its local frame, as in Mitsuba 3's `sphere` shape:
//! `u = φ / 2π` about the local z axis, `v = θ / π` from the local +z pole, the tangent along the local
//! azimuth. A rotation in `to_world` turns that frame; a scale or translation leaves it the world's.

use raylab::accel::{AccelParams, TraversalCounters};
use raylab::geometry::{Ray, Vec3};
use raylab::scene::xml::{LoadOptions, LoadedScene, load_scene_str};
use raylab::scene::{Interaction, RenderScene};
use std::path::Path;

fn load(body: &str, lenient: bool) -> Result<LoadedScene, String> {
    let text = format!("<scene version=\"3.0.0\">\n{body}\n</scene>\n");
    let options = LoadOptions { lenient, ..LoadOptions::default() };
    load_scene_str(&text, Path::new("/nonexistent-dir/test.xml"), &options).map_err(|e| e.to_string())
}

fn build(body: &str) -> RenderScene {
    RenderScene::build(load(body, false).unwrap().scene, "bvh", &AccelParams::default()).unwrap()
}

/// The surface where a ray from just outside the sphere centred at `c`, aimed at its centre, meets it at
/// `c + r·dir`.
fn at(s: &RenderScene, c: Vec3, dir: Vec3) -> Interaction {
    let sphere = s.geometry.spheres.iter().find(|p| (p.center - c).length() < 1e-4).expect("a sphere centred at c");
    let ray = Ray::new(c + dir * (1.1 * sphere.radius), -dir);
    let mut counters = TraversalCounters::default();
    let hit = s.accel.closest_hit(&s.geometry, &ray, 0.0, f32::INFINITY, &mut counters).expect("the sphere is hit");
    s.geometry.interaction(&ray, &hit)
}

/// Asserts the texture coordinates at `c + r·dir` (only `v` at a pole), and that the tangent points along
/// `tangent` (when given).
fn check(s: &RenderScene, c: Vec3, dir: Vec3, uv: (f32, f32), tangent: Option<Vec3>) {
    let si = at(s, c, dir);
    let (du, dv) = ((si.uv.x - uv.0).abs(), (si.uv.y - uv.1).abs());
    // u wraps at the seam, and means nothing at the poles.
    let pole = uv.1 == 0.0 || uv.1 == 1.0;
    assert!((pole || du.min(1.0 - du) < 1e-4) && dv < 1e-4, "uv at {dir:?}: {:?}, expected {uv:?}", si.uv);
    if let Some(t) = tangent {
        let d = si.dpdu.normalize();
        assert!(d.dot(t) > 0.9999, "tangent at {dir:?}: {:?}, expected {t:?}", si.dpdu);
    }
}

const X: Vec3 = Vec3::X;
const Y: Vec3 = Vec3::Y;
const Z: Vec3 = Vec3::Z;

#[test]
fn unrotated_sphere_keeps_the_world_frame() {
    // Translation and a uniform scale leave the frame the world's (and no frames are stored).
    let s = build(
        r#"<shape type="sphere"><float name="radius" value="0.5"/>
             <transform name="to_world"><scale value="3"/><translate x="1" y="2" z="3"/></transform></shape>"#,
    );
    assert!(s.geometry.sphere_frames.is_empty());
    let c = Vec3::new(1.0, 2.0, 3.0);
    assert!((s.geometry.spheres[0].center - c).length() < 1e-5 && (s.geometry.spheres[0].radius - 1.5).abs() < 1e-5);
    check(&s, c, Z, (0.0, 0.0), None);
    check(&s, c, -Z, (0.0, 1.0), None);
    check(&s, c, X, (0.0, 0.5), Some(Y));
    check(&s, c, Y, (0.25, 0.5), Some(-X));
    check(&s, c, -X, (0.5, 0.5), Some(-Y));
    check(&s, c, -Y, (0.75, 0.5), Some(X));
}

#[test]
fn rotation_about_x_turns_the_poles_and_the_seam() {
    // R_x(90°) takes local +z to world −y and local +y to world +z, and keeps x.
    let s = build(
        r#"<shape type="sphere"><transform name="to_world"><rotate x="1" angle="90"/><scale value="2"/>
             <translate x="-1" z="4"/></transform></shape>"#,
    );
    assert_eq!(s.geometry.sphere_frames.len(), 1);
    let c = Vec3::new(-1.0, 0.0, 4.0);
    assert!((s.geometry.spheres[0].radius - 2.0).abs() < 1e-5);
    // The local +z pole (v = 0) is at world −y, the local −z pole at world +y.
    check(&s, c, -Y, (0.0, 0.0), None);
    check(&s, c, Y, (0.0, 1.0), None);
    // On the local equator: local +x is world +x (tangent local +y = world +z), local +y is world +z
    // (tangent local −x), local −y is world −z.
    check(&s, c, X, (0.0, 0.5), Some(Z));
    check(&s, c, Z, (0.25, 0.5), Some(-X));
    check(&s, c, -X, (0.5, 0.5), Some(-Z));
    check(&s, c, -Z, (0.75, 0.5), Some(X));
    // The tangent stays in the tangent plane, of the unrotated sphere's length.
    let si = at(&s, c, Vec3::new(0.3, -0.5, 0.8).normalize());
    assert!(si.dpdu.dot(si.ng).abs() < 1e-5);
}

#[test]
fn frames_follow_their_spheres_through_the_leaf_reordering() {
    // Many spheres, every other one rotated 90° about z (local +x to world +y) and the rest unrotated: the
    // structure's leaf order permutes the spheres, and each must keep its own frame.
    let mut body = String::new();
    for i in 0..64 {
        let (x, y) = ((i % 8) as f32 * 3.0, (i / 8) as f32 * 3.0);
        let rotate = if i % 2 == 1 { r#"<rotate z="1" angle="90"/>"# } else { "" };
        body += &format!(
            r#"<shape type="sphere"><transform name="to_world">{rotate}<translate x="{x}" y="{y}"/></transform></shape>"#
        );
    }
    let s = build(&body);
    for i in 0..64 {
        let c = Vec3::new((i % 8) as f32 * 3.0, (i / 8) as f32 * 3.0, 0.0);
        // Rotated: world +y is local +x (u = 0), world −x is local +y (u = 0.25).
        let (u_y, u_mx) = if i % 2 == 1 { (0.0, 0.25) } else { (0.25, 0.5) };
        check(&s, c, Y, (u_y, 0.5), None);
        check(&s, c, -X, (u_mx, 0.5), None);
        check(&s, c, Z, (0.0, 0.0), None);
    }
}

#[test]
fn non_uniform_scale_is_refused_or_treated_as_mitsuba_does() {
    let body = r#"<shape type="sphere"><transform name="to_world"><scale x="2" y="1" z="1"/></transform></shape>"#;
    let strict = load(body, false);
    assert!(strict.is_err_and(|e| e.contains("scale uniformly")));
    // Lenient: a warning, and Mitsuba's sphere: the radius of the local x axis, centred at the origin.
    let l = load(body, true).unwrap();
    assert_eq!(l.warnings.len(), 1);
    let sphere = l.scene.spheres[0].sphere;
    assert!((sphere.radius - 2.0).abs() < 1e-6 && sphere.center.length() < 1e-6, "{sphere:?}");
}
