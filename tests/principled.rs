//! The `principled` and `principledthin` BSDFs (`raylab::bsdf::Principled`, `PrincipledThin`): χ² tests of its sampling against its density (Mitsuba's
//! procedure, tests/bsdf/chi2.rs) over its lobes, from outside and inside, the weight of every sample equal to
//! its value over its density, finite results for degenerate directions, and the thin sheet the same from both
//! sides. Their values are checked against Mitsuba's by the z-tests of `tests/mitsuba_refs.rs` (Mitsuba's
//! three textured principled scenes).

#[path = "bsdf/chi2.rs"]
mod chi2;

use chi2::{Chi2Config, bsdf_test, sidak};
use glam::Vec2;
use raylab::bsdf::{Bsdf, Principled, PrincipledThin};
use raylab::geometry::Vec3;

/// Mitsuba's defaults: base colour 0.5, roughness 0.5, `specular` 0.5, every other weight 0.
fn default_principled() -> Principled {
    Principled {
        base_color: Vec3::splat(0.5),
        roughness: 0.5,
        anisotropic: 0.0,
        spec_trans: 0.0,
        has_spec_trans: false,
        sheen: 0.0,
        sheen_tint: 0.0,
        flatness: 0.0,
        spec_tint: 0.0,
        metallic: 0.0,
        clearcoat: 0.0,
        clearcoat_gloss: 0.0,
        eta: 2.0 / (1.0 - (0.08f32 * 0.5).sqrt()) - 1.0,
        specular_rate: 1.0,
        clearcoat_rate: 1.0,
        diffuse_rate: 1.0,
    }
}

/// The cases: a name, the BSDF and incident directions (some inside, `z < 0`). Mitsuba chooses the lobe with
/// probabilities that include the dielectric Fresnel term of the microfacet drawn for the specular lobes, even
/// when it then draws another lobe; so its sampling density is its `pdf` only where that choice does not depend
/// on the term: without transmission (where the specular weight is the rate alone), or with transmission alone.
/// The cases keep to those (raylab samples as Mitsuba does, so that renders match), and to roughnesses whose
/// lobes the test's histogram resolves.
fn cases() -> Vec<(&'static str, Principled, Vec<Vec3>)> {
    let d = default_principled();
    let v = |x: f32, y: f32, z: f32| Vec3::new(x, y, z).normalize();
    vec![
        ("default", d, vec![v(0.3, 0.2, 0.9), v(0.8, 0.1, 0.3)]),
        (
            "metallic, anisotropic, clear coat, sheen",
            Principled {
                base_color: Vec3::new(0.2, 0.8, 0.1),
                roughness: 0.6,
                anisotropic: 0.5,
                metallic: 0.7,
                clearcoat: 0.9,
                clearcoat_gloss: 0.0,
                sheen: 0.9,
                eta: 2.0 / (1.0 - (0.08f32 * 0.7).sqrt()) - 1.0,
                ..d
            },
            vec![v(0.4, -0.3, 0.8), v(-0.7, 0.2, 0.35)],
        ),
        (
            "transmissive",
            Principled {
                base_color: Vec3::new(0.3, 0.6, 0.8),
                roughness: 0.6,
                spec_trans: 1.0,
                has_spec_trans: true,
                eta: 1.5,
                ..d
            },
            vec![v(0.3, 0.2, 0.9), v(0.5, 0.1, -0.6), v(0.8, 0.3, -0.25)],
        ),
        (
            "tinted and flattened, other sampling rates",
            Principled {
                base_color: Vec3::new(0.9, 0.4, 0.2),
                roughness: 0.7,
                spec_tint: 0.6,
                sheen: 0.5,
                sheen_tint: 0.5,
                flatness: 0.6,
                clearcoat: 0.4,
                clearcoat_gloss: 0.2,
                specular_rate: 2.0,
                clearcoat_rate: 0.5,
                diffuse_rate: 0.7,
                ..d
            },
            vec![v(0.1, 0.6, 0.5)],
        ),
    ]
}

/// A mixed material, with transmission beside the diffuse lobe (as Mitsuba's second textured test scene),
/// for the tests that do not compare the sampling with the density.
fn mixed() -> Principled {
    Principled {
        base_color: Vec3::new(0.3, 0.6, 0.8),
        roughness: 0.15,
        anisotropic: 0.7,
        spec_trans: 0.7,
        has_spec_trans: true,
        clearcoat: 0.6,
        sheen: 0.9,
        eta: 1.4,
        ..default_principled()
    }
}

/// Runs the χ² test on every case and incident direction (seeds from `seed`), at 1 % over all of them.
fn chi2_all(cases: Vec<(&'static str, Bsdf<'static>, Vec<Vec3>)>, seed: u64) {
    let total: usize = cases.iter().map(|c| c.2.len()).sum();
    let level = sidak(0.01, total);
    let mut failures = Vec::new();
    for (k, (name, bsdf, wis)) in cases.into_iter().enumerate() {
        for (j, wi) in wis.into_iter().enumerate() {
            let cfg = Chi2Config { ires: 16, seed: seed + (10 * k + j) as u64, ..Chi2Config::default() };
            let outcome = bsdf_test(&cfg, &bsdf, wi);
            println!("{name}, wi {wi}: {outcome}");
            if !outcome.accepted(level) {
                failures.push(format!("{name}, wi {wi}: {outcome}"));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn sampling_follows_the_density() {
    chi2_all(cases().into_iter().map(|(n, p, w)| (n, Bsdf::Principled(p), w)).collect(), 0);
}

#[test]
fn weights_are_value_over_density_and_results_finite() {
    let mut state = 0x853c_49e6_748f_ea9bu64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    let mut sampled = 0;
    let mixed = ("mixed", mixed(), vec![Vec3::new(0.3, 0.2, 0.9).normalize(), Vec3::new(0.6, 0.1, -0.5).normalize()]);
    for (name, p, wis) in cases().into_iter().chain([mixed]) {
        let bsdf = Bsdf::Principled(p);
        let extra = [Vec3::Z, -Vec3::Z, Vec3::X, Vec3::new(1.0, 0.0, 1e-7).normalize()];
        for wi in wis.into_iter().chain(extra) {
            for _ in 0..2000 {
                let Some(s) = bsdf.sample(wi, next(), Vec2::new(next(), next())) else { continue };
                let (value, pdf) = bsdf.eval_pdf(wi, s.wo);
                assert!(s.weight.is_finite() && s.pdf.is_finite() && s.wo.is_finite(), "{name}: {s:?}");
                assert!((s.pdf - pdf).abs() <= 1e-4 * pdf, "{name}, wi {wi}: {} against {pdf}", s.pdf);
                let want = value / pdf;
                assert!((s.weight - want).abs().max_element() <= 1e-4 * (1.0 + want.max_element()), "{name}: {s:?}");
                sampled += 1;
            }
            for wo in [Vec3::Z, -Vec3::Z, Vec3::X, wi, -wi, Vec3::new(wi.x, wi.y, -wi.z)] {
                let (v, q) = bsdf.eval_pdf(wi, wo);
                assert!(v.is_finite() && q.is_finite() && v.min_element() >= 0.0 && q >= 0.0, "{name}: {wi} {wo}");
            }
        }
    }
    assert!(sampled > 20_000, "only {sampled} samples");
}

/// Mitsuba's defaults for `principledthin`.
fn default_thin() -> PrincipledThin {
    PrincipledThin {
        base_color: Vec3::splat(0.5),
        roughness: 0.5,
        anisotropic: 0.0,
        spec_trans: 0.0,
        has_spec_trans: false,
        diff_trans: 0.0,
        has_diff_trans: false,
        eta: 1.5,
        spec_tint: 0.0,
        sheen: 0.0,
        sheen_tint: 0.0,
        flatness: 0.0,
        rates: [1.0; 4],
    }
}

/// Thin cases (its lobe choice does not depend on the directions, so every mix is tested), from both sides.
fn thin_cases() -> Vec<(&'static str, PrincipledThin, Vec<Vec3>)> {
    let d = default_thin();
    let v = |x: f32, y: f32, z: f32| Vec3::new(x, y, z).normalize();
    vec![
        ("thin default", d, vec![v(0.3, 0.2, 0.9), v(0.4, -0.1, -0.7)]),
        (
            "thin, all lobes (the test scene's mix)",
            PrincipledThin {
                base_color: Vec3::new(0.7, 0.1, 0.1),
                roughness: 0.6,
                anisotropic: 0.4,
                spec_trans: 0.5,
                has_spec_trans: true,
                diff_trans: 0.45,
                has_diff_trans: true,
                eta: 1.33,
                sheen: 0.6,
                spec_tint: 0.5,
                ..d
            },
            vec![v(0.3, 0.2, 0.9), v(-0.6, 0.3, 0.4), v(0.2, 0.5, -0.8)],
        ),
        (
            "thin, specular only, other rates",
            PrincipledThin { spec_trans: 1.0, has_spec_trans: true, roughness: 0.7, rates: [2.0, 0.5, 1.0, 1.0], ..d },
            vec![v(0.5, 0.1, 0.6)],
        ),
    ]
}

#[test]
fn thin_sampling_follows_the_density() {
    chi2_all(thin_cases().into_iter().map(|(n, p, w)| (n, Bsdf::PrincipledThin(p), w)).collect(), 100);
}

#[test]
fn thin_is_the_same_from_both_sides() {
    for (name, p, wis) in thin_cases() {
        let bsdf = Bsdf::PrincipledThin(p);
        for wi in wis {
            for wo in [Vec3::new(0.2, 0.3, 0.9).normalize(), Vec3::new(-0.5, 0.1, -0.6).normalize()] {
                let (a, b) = (bsdf.eval_pdf(wi, wo), bsdf.eval_pdf(-wi, -wo));
                assert!((a.0 - b.0).abs().max_element() <= 1e-6 && (a.1 - b.1).abs() <= 1e-5, "{name}: {a:?} {b:?}");
            }
        }
    }
}

/// The sheen lobes add `sheen (1 − metallic) F_d |cos θo|` (untinted; F_d Schlick's weight at the half vector's
/// angle to `wo`), tinted towards the base colour's hue by `sheen_tint`; the thin sheet's alike, times
/// `(1 − spec_trans)(1 − diff_trans)`.
#[test]
fn sheen_follows_its_definition() {
    let (wi, wo) = (Vec3::new(0.3, 0.2, 0.9).normalize(), Vec3::new(-0.6, 0.1, 0.5).normalize());
    let h = (wi + wo).normalize();
    let fd = (1.0 - h.dot(wo)).powi(5);
    let base = Vec3::new(0.9, 0.4, 0.2);
    let p = Principled { base_color: base, metallic: 0.3, ..default_principled() };
    let extra = Bsdf::Principled(Principled { sheen: 0.8, ..p }).eval(wi, wo) - Bsdf::Principled(p).eval(wi, wo);
    let want = 0.8 * 0.7 * fd * wo.z;
    assert!((extra - Vec3::splat(want)).abs().max_element() < 1e-6, "{extra} against {want}");
    let lum = base.x * 0.212671 + base.y * 0.715160 + base.z * 0.072169;
    let tinted = Bsdf::Principled(Principled { sheen: 0.8, sheen_tint: 0.5, ..p }).eval(wi, wo)
        - Bsdf::Principled(p).eval(wi, wo);
    let want_tinted = (Vec3::ONE + (base / lum - Vec3::ONE) * 0.5) * want;
    assert!((tinted - want_tinted).abs().max_element() < 1e-6, "{tinted} against {want_tinted}");
    let t = PrincipledThin {
        base_color: base,
        spec_trans: 0.2,
        has_spec_trans: true,
        diff_trans: 0.3,
        has_diff_trans: true,
        ..default_thin()
    };
    let extra =
        Bsdf::PrincipledThin(PrincipledThin { sheen: 0.8, ..t }).eval(wi, wo) - Bsdf::PrincipledThin(t).eval(wi, wo);
    let want = 0.8 * 0.8 * 0.7 * fd * wo.z;
    assert!((extra - Vec3::splat(want)).abs().max_element() < 1e-6, "{extra} against {want}");
}
