//! The material layer's composite BSDFs (`twosided`, `mask`, `blendbsdf`, `normalmap`, `bumpmap`) against
//! their own densities (the χ² test of tests/bsdf.rs, Mitsuba's procedure), and their values against their
//! definitions in terms of the BSDFs they wrap.

#[path = "bsdf/chi2.rs"]
mod chi2;

use chi2::{Chi2Config, sidak, sphere_test};
use glam::Vec2;
use raylab::bsdf::Lobes;
use raylab::geometry::Vec3;
use raylab::render::integrator::shading::Frame;
use raylab::render::material::PreparedBsdf;
use raylab::scene::{BsdfDesc, FloatParam, Interaction, MicrofacetKind, PhongHint, Texture};
use raylab::texture::{BitmapParams, BitmapTexture, WrapMode};

fn diffuse(r: f32) -> BsdfDesc {
    BsdfDesc::Diffuse { reflectance: Vec3::splat(r).into() }
}

fn rough_conductor(alpha: f32) -> BsdfDesc {
    BsdfDesc::RoughConductor {
        distribution: MicrofacetKind::Ggx,
        alpha_u: alpha.into(),
        alpha_v: alpha.into(),
        eta: None,
        k: None,
        specular_reflectance: Vec3::ONE.into(),
        sample_visible: true,
        phong: PhongHint::default(),
    }
}

fn rough_plastic() -> BsdfDesc {
    BsdfDesc::Plastic {
        rough: Some((MicrofacetKind::Beckmann, 0.3)),
        diffuse_reflectance: Vec3::splat(0.4).into(),
        specular_reflectance: Vec3::ONE.into(),
        int_ior: 1.5,
        ext_ior: 1.0,
        nonlinear: false,
        sample_visible: true,
        phong: PhongHint::default(),
    }
}

/// The textures the cases use: texture 0 a normal map tilting the normal to (0.4, −0.2, 0.7), texture 1 the
/// identity normal map.
fn textures() -> Vec<Texture> {
    vec![Texture::Rgb(Vec3::new(0.7, 0.4, 0.85)), Texture::Rgb(Vec3::new(0.5, 0.5, 1.0))]
}

fn normal_map(texture: u32, bsdf: BsdfDesc) -> BsdfDesc {
    BsdfDesc::NormalMap {
        normalmap: texture,
        flip_invalid_normals: true,
        use_shadowing_function: true,
        bsdf: Box::new(bsdf),
    }
}

/// The composites tested, with incident directions (including back sides).
fn cases() -> Vec<(&'static str, BsdfDesc, Vec<Vec3>)> {
    let up = |x: f32, z: f32| Vec3::new(x, 0.1, z).normalize();
    vec![
        (
            "twosided diffuse",
            BsdfDesc::TwoSided { front: Box::new(diffuse(0.5)), back: Box::new(diffuse(0.5)) },
            vec![up(0.3, 0.8), up(0.5, -0.6)],
        ),
        (
            "twosided, two sides",
            BsdfDesc::TwoSided { front: Box::new(rough_conductor(0.3)), back: Box::new(diffuse(0.7)) },
            vec![up(0.6, 0.5), up(0.2, -0.9)],
        ),
        (
            "mask over rough plastic",
            BsdfDesc::Mask { opacity: FloatParam::Constant(0.3), bsdf: Box::new(rough_plastic()) },
            vec![up(0.4, 0.7)],
        ),
        (
            "blend of diffuse and rough conductor",
            BsdfDesc::Blend {
                weight: FloatParam::Constant(0.35),
                first: Box::new(diffuse(0.8)),
                second: Box::new(rough_conductor(0.2)),
            },
            vec![up(0.2, 0.9), up(0.8, 0.3)],
        ),
        (
            "normal map over diffuse",
            normal_map(0, diffuse(0.8)),
            // The second sees the tilted normal from below, which flips it.
            vec![up(0.3, 0.8), up(0.95, 0.05)],
        ),
        ("normal map over rough conductor", normal_map(0, rough_conductor(0.3)), vec![up(-0.4, 0.7), up(0.6, 0.5)]),
    ]
}

#[test]
fn composite_sampling_follows_its_density() {
    let cfg = Chi2Config::default();
    let total: usize = cases().iter().map(|c| c.2.len()).sum();
    let level = sidak(0.01, total);
    let mut failures = Vec::new();
    let textures = textures();
    for (name, desc, wis) in cases() {
        let prepared = PreparedBsdf::new(&desc, &textures);
        let bsdf = prepared.at(Vec2::ZERO, &textures);
        for wi in wis {
            let outcome = sphere_test(
                &cfg,
                |u1, u2| {
                    let s = bsdf.sample(wi, u1, u2)?;
                    (!s.lobe.intersects(Lobes::DELTA) && s.weight != Vec3::ZERO).then_some(s.wo)
                },
                |wo| f64::from(bsdf.eval_pdf(wi, wo).1),
            );
            if !outcome.accepted(level) {
                failures.push(format!("{name}, wi {wi}: {outcome}"));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn composite_values_follow_their_definitions() {
    let (a, b) = (diffuse(0.8), rough_conductor(0.2));
    let w = 0.35;
    let pa = PreparedBsdf::new(&a, &[]);
    let pb = PreparedBsdf::new(&b, &[]);
    let blend = PreparedBsdf::new(
        &BsdfDesc::Blend { weight: FloatParam::Constant(w), first: Box::new(a.clone()), second: Box::new(b.clone()) },
        &[],
    );
    let mask = PreparedBsdf::new(&BsdfDesc::Mask { opacity: FloatParam::Constant(w), bsdf: Box::new(b.clone()) }, &[]);
    let two = PreparedBsdf::new(&BsdfDesc::TwoSided { front: Box::new(b.clone()), back: Box::new(a.clone()) }, &[]);
    let at = |p: &PreparedBsdf, wi: Vec3, wo: Vec3| p.at(Vec2::ZERO, &[]).eval_pdf(wi, wo);
    let flip = |v: Vec3| Vec3::new(v.x, v.y, -v.z);
    for (wi, wo) in [
        (Vec3::new(0.3, 0.2, 0.9).normalize(), Vec3::new(-0.4, 0.1, 0.8).normalize()),
        (Vec3::new(0.7, -0.2, 0.3).normalize(), Vec3::new(-0.2, 0.5, 0.6).normalize()),
    ] {
        let ((va, qa), (vb, qb)) = (at(&pa, wi, wo), at(&pb, wi, wo));
        let (v, q) = at(&blend, wi, wo);
        assert!(
            (v - (va * (1.0 - w) + vb * w)).abs().max_element() < 1e-6 && (q - (qa * (1.0 - w) + qb * w)).abs() < 1e-5
        );
        let (v, q) = at(&mask, wi, wo);
        assert!((v - vb * w).abs().max_element() < 1e-6 && (q - qb * w).abs() < 1e-5);
        // The back side is the second BSDF, mirrored; the front the first.
        assert_eq!(at(&two, wi, wo), (vb, qb));
        assert_eq!(at(&two, flip(wi), flip(wo)), (va, qa));
    }
    // A mask's transparent part passes straight through with the probability of its transparency.
    let m = mask.at(Vec2::ZERO, &[]);
    let wi = Vec3::new(0.1, 0.2, 0.9).normalize();
    let s = m.sample(wi, 0.9, Vec2::new(0.3, 0.4)).unwrap();
    assert_eq!((s.wo, s.lobe, s.weight), (-wi, Lobes::NULL, Vec3::ONE));
    assert!((s.pdf - (1.0 - w)).abs() < 1e-6);
}

/// A blend's sample of a delta lobe mixes the lobe's discrete probability with the other lobe's density, as
/// Mitsuba's blendbsdf does: weight `(w F + (1 − w) f) / (w P + (1 − w) p)` and that denominator as its pdf.
#[test]
fn a_blended_delta_lobe_is_mixed_as_mitsuba_mixes_it() {
    let w = 0.35;
    let mirror = BsdfDesc::Conductor { eta: None, k: None, specular_reflectance: Vec3::ONE.into() };
    let d = diffuse(0.8);
    let blend = PreparedBsdf::new(
        &BsdfDesc::Blend { weight: FloatParam::Constant(w), first: Box::new(d.clone()), second: Box::new(mirror) },
        &[],
    );
    let b = blend.at(Vec2::ZERO, &[]);
    let wi = Vec3::new(0.3, 0.2, 0.9).normalize();
    // u1 ≤ w chooses the second BSDF, the mirror (F = 1, probability 1).
    let s = b.sample(wi, 0.2, Vec2::new(0.3, 0.4)).unwrap();
    assert!(s.lobe.intersects(Lobes::DELTA));
    let wo = Vec3::new(-wi.x, -wi.y, wi.z);
    assert!((s.wo - wo).length() < 1e-6, "{}", s.wo);
    let (f, p) = PreparedBsdf::new(&d, &[]).at(Vec2::ZERO, &[]).eval_pdf(wi, wo);
    assert!(p > 0.0);
    let pdf = w + (1.0 - w) * p;
    assert!((s.pdf - pdf).abs() < 1e-5, "{} against {pdf}", s.pdf);
    let weight = (Vec3::splat(w) + f * (1.0 - w)) / pdf;
    assert!((s.weight - weight).abs().max_element() < 1e-5, "{} against {weight}", s.weight);
}

#[test]
fn normal_maps_follow_their_definition() {
    let textures = textures();
    let at =
        |d: &BsdfDesc, wi: Vec3, wo: Vec3| PreparedBsdf::new(d, &textures).at(Vec2::ZERO, &textures).eval_pdf(wi, wo);
    let (wi, wo) = (Vec3::new(0.3, 0.2, 0.9).normalize(), Vec3::new(-0.4, 0.1, 0.8).normalize());
    // The identity map (normal (0, 0, 1)) is the nested BSDF exactly, sampling included.
    for nested in [diffuse(0.8), rough_conductor(0.2), rough_plastic()] {
        let mapped = normal_map(1, nested.clone());
        assert_eq!(at(&mapped, wi, wo), at(&nested, wi, wo));
        let (p, q) = (PreparedBsdf::new(&mapped, &textures), PreparedBsdf::new(&nested, &textures));
        let (a, b) = (p.at(Vec2::ZERO, &textures), q.at(Vec2::ZERO, &textures));
        let (sa, sb) =
            (a.sample(wi, 0.3, Vec2::new(0.6, 0.2)).unwrap(), b.sample(wi, 0.3, Vec2::new(0.6, 0.2)).unwrap());
        assert_eq!((sa.wo, sa.pdf, sa.weight), (sb.wo, sb.pdf, sb.weight));
    }
    // Diffuse in the tilted frame: ρ/π · cos against the tilted normal, times the shadowing term of Estevez et
    // al. for that normal (Mitsuba's eval_shadow_terminator).
    let n = Vec3::new(0.4, -0.2, 0.7).normalize();
    let (v, _) = at(&normal_map(0, diffuse(0.8)), wi, wo);
    let tan2 = |v: Vec3| (1.0 - v.z * v.z) / (v.z * v.z);
    let shadow = 2.0 / (1.0 + (1.0 + (0.125 * tan2(n)).min(1.0) * tan2(wo)).sqrt());
    let want = 0.8 / std::f32::consts::PI * n.dot(wo) * shadow;
    assert!((v.x - want).abs() < 1e-5 && (v.y - want).abs() < 1e-5, "{v} against {want}");
    // A direction below the tilted surface but above the shading one (or the reverse) is not scattered into.
    let grazing = Vec3::new(-0.95, 0.3, 0.05).normalize();
    assert!(n.dot(grazing) < 0.0 && grazing.z > 0.0);
    assert_eq!(at(&normal_map(0, diffuse(0.8)), wi, grazing), (Vec3::ZERO, 0.0));
}

/// A surface in the xy plane parameterised by x and y (dp/du = x, dp/dv = y), seen at `uv`.
fn flat_surface(uv: Vec2) -> Interaction {
    Interaction {
        p: Vec3::ZERO,
        ng: Vec3::Z,
        ns: Vec3::Z,
        uv,
        dpdu: Vec3::X,
        dpdv: Vec3::Y,
        mesh_point: raylab::texture::MeshPoint::NONE,
        material: 0,
        light: u32::MAX,
        primitive: 0,
        leaving: raylab::scene::Leaving::Any,
        position_error: 0.0,
    }
}

/// Texture 0: a raw 4×2 grey ramp along u (texel values 0, 80, 160, 240 of 255, clamped at the edges), whose
/// gradient at uv (0.5, 0.5) is `(4 · 80/255, 0)`; texture 1: a constant height.
fn height_textures(dir: &std::path::Path) -> Vec<Texture> {
    let path = dir.join("ramp.png");
    image::save_buffer(&path, &[0u8, 80, 160, 240, 0, 80, 160, 240], 4, 2, image::ColorType::L8).unwrap();
    let mut params = BitmapParams::new(&path);
    (params.raw, params.wrap_mode) = (true, WrapMode::Clamp);
    vec![Texture::Bitmap(BitmapTexture::load(&params).unwrap()), Texture::Uniform(0.3)]
}

fn bump_map(texture: u32, scale: f32, bsdf: BsdfDesc) -> BsdfDesc {
    BsdfDesc::BumpMap { texture, scale, flip_invalid_normals: true, use_shadowing_function: true, bsdf: Box::new(bsdf) }
}

#[test]
fn bump_maps_follow_their_definition() {
    let dir = tempfile::tempdir().unwrap();
    let textures = height_textures(dir.path());
    let si = flat_surface(Vec2::new(0.5, 0.5));
    let frame = Frame::of(&si);
    let at = |d: &BsdfDesc, wi: Vec3, wo: Vec3| {
        PreparedBsdf::new(d, &textures).at_surface(&si, &frame, &textures).eval_pdf(wi, wo)
    };
    let (wi, wo) = (Vec3::new(0.3, 0.2, 0.9).normalize(), Vec3::new(-0.4, 0.1, 0.8).normalize());
    // A constant height leaves the frame as it is: the nested BSDF exactly, sampling included.
    for nested in [diffuse(0.8), rough_conductor(0.2), rough_plastic()] {
        let bumped = bump_map(1, 2.0, nested.clone());
        assert_eq!(at(&bumped, wi, wo), at(&nested, wi, wo));
        let (p, q) = (PreparedBsdf::new(&bumped, &textures), PreparedBsdf::new(&nested, &textures));
        let (a, b) = (p.at_surface(&si, &frame, &textures), q.at_surface(&si, &frame, &textures));
        let (sa, sb) =
            (a.sample(wi, 0.3, Vec2::new(0.6, 0.2)).unwrap(), b.sample(wi, 0.3, Vec2::new(0.6, 0.2)).unwrap());
        assert_eq!((sa.wo, sa.pdf, sa.weight), (sb.wo, sb.pdf, sb.weight));
    }
    // The ramp at scale 0.5: the height rises along u by g = 0.5 · 4 · 80/255 per unit, so the bumped normal is
    // (−g, 0, 1) normalised, and diffuse is ρ/π · cos against it times the shadowing term.
    let g = 0.5 * 4.0 * 80.0 / 255.0;
    let n = Vec3::new(-g, 0.0, 1.0).normalize();
    let (v, _) = at(&bump_map(0, 0.5, diffuse(0.8)), wi, wo);
    let tan2 = |v: Vec3| (1.0 - v.z * v.z) / (v.z * v.z);
    let shadow = 2.0 / (1.0 + (1.0 + (0.125 * tan2(n)).min(1.0) * tan2(wo)).sqrt());
    let want = 0.8 / std::f32::consts::PI * n.dot(wo) * shadow;
    assert!((v.x - want).abs() < 1e-5 && (v.y - want).abs() < 1e-5, "{v} against {want}");
    // A negative scale tilts the other way; the same texture without the surface (no partials) keeps the frame.
    let (v, _) = at(&bump_map(0, -0.5, diffuse(0.8)), wi, wo);
    let m = Vec3::new(g, 0.0, 1.0).normalize();
    let want = 0.8 / std::f32::consts::PI * m.dot(wo);
    assert!(v.x > 0.9 * want && v.x < want, "{v} against {want} before shadowing");
    let unparameterised = Interaction { dpdu: Vec3::ZERO, dpdv: Vec3::ZERO, ..si };
    let bumped = PreparedBsdf::new(&bump_map(0, 0.5, diffuse(0.8)), &textures);
    let flat = PreparedBsdf::new(&diffuse(0.8), &textures);
    assert_eq!(
        bumped.at_surface(&unparameterised, &frame, &textures).eval_pdf(wi, wo),
        flat.at_surface(&unparameterised, &frame, &textures).eval_pdf(wi, wo)
    );
}

#[test]
fn bump_map_sampling_follows_its_density() {
    let dir = tempfile::tempdir().unwrap();
    let textures = height_textures(dir.path());
    let si = flat_surface(Vec2::new(0.5, 0.5));
    let frame = Frame::of(&si);
    let cfg = Chi2Config::default();
    let up = |x: f32, z: f32| Vec3::new(x, 0.1, z).normalize();
    // The bumped normal leans towards −x: the second incident direction sees it from below, which flips it.
    let cases = [
        ("bump map over diffuse", bump_map(0, 0.5, diffuse(0.8)), vec![up(0.3, 0.8), up(0.95, 0.3)]),
        ("bump map over rough conductor", bump_map(0, 0.5, rough_conductor(0.3)), vec![up(-0.4, 0.7), up(0.6, 0.5)]),
    ];
    let level = sidak(0.01, 4);
    let mut failures = Vec::new();
    for (name, desc, wis) in &cases {
        let prepared = PreparedBsdf::new(desc, &textures);
        let bsdf = prepared.at_surface(&si, &frame, &textures);
        for &wi in wis {
            let outcome = sphere_test(
                &cfg,
                |u1, u2| {
                    let s = bsdf.sample(wi, u1, u2)?;
                    (s.weight != Vec3::ZERO).then_some(s.wo)
                },
                |wo| f64::from(bsdf.eval_pdf(wi, wo).1),
            );
            if !outcome.accepted(level) {
                failures.push(format!("{name}, wi {wi}: {outcome}"));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
