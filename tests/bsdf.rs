//! The BSDFs against Mitsuba 3: its values (eval, pdf, sample) at fixed points, χ² tests of every sampler
//! against its density as Mitsuba's `chi2.py` runs them, the consistency of sample/eval/pdf, energy bounds,
//! and finite results for degenerate directions.

#[path = "bsdf/chi2.rs"]
mod chi2;
#[path = "bsdf/mitsuba_values.rs"]
mod mitsuba_values;
#[path = "bsdf/spec.rs"]
mod spec;

use chi2::{Chi2Config, bsdf_test, discrete_test, sidak};
use glam::Vec2;
use raylab::bsdf::{Bsdf, Lobes, MicrofacetType, conductor_ior, conductor_names};
use raylab::geometry::Vec3;
use raylab::render::Rng;
pub use spec::{Spec, Tables};
use std::sync::OnceLock;

/// `|a − b| <= rel · max(|a|, |b|) + abs`.
fn close(a: f32, b: f32, rel: f32, abs: f32) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) + abs
}

/// Relative difference with a floor on the scale, for reporting.
fn rel_err(a: f32, b: f32, floor: f32) -> f32 {
    (a - b).abs() / a.abs().max(b.abs()).max(floor)
}

fn unit(x: f32, y: f32, z: f32) -> Vec3 {
    Vec3::new(x, y, z).normalize()
}

// ---------------------------------------------------------------------------------------------------------
// Agreement with Mitsuba's values.

/// The tables of [`mitsuba_values::SPECS`], made once for all tests (rough plastic's take a while).
fn spec_tables() -> &'static [Tables] {
    static TABLES: OnceLock<Vec<Tables>> = OnceLock::new();
    TABLES.get_or_init(|| mitsuba_values::SPECS.iter().map(|(_, s)| s.tables()).collect())
}

#[test]
fn eval_and_pdf_agree_with_mitsuba() {
    let tables = spec_tables();
    let mut worst: Vec<(f32, f32)> = vec![(0.0, 0.0); tables.len()];
    let mut failures = Vec::new();
    for &(si, wi, wo, value, pdf) in &mitsuba_values::EVAL_CASES {
        let (name, spec) = &mitsuba_values::SPECS[si];
        let bsdf = spec.bsdf(&tables[si]);
        let (wi, wo) = (Vec3::from_array(wi), Vec3::from_array(wo));
        let (ours_v, ours_p) = (bsdf.eval(wi, wo), bsdf.pdf(wi, wo));
        let pair = bsdf.eval_pdf(wi, wo);
        assert_eq!(pair, (ours_v, ours_p), "{name}: eval_pdf differs from (eval, pdf)");
        let scale_v = value.iter().fold(0.0f32, |m, c| m.max(c.abs()));
        let ev = (0..3).map(|c| rel_err(ours_v[c], value[c], scale_v.max(1e-6))).fold(0.0, f32::max);
        let ep = rel_err(ours_p, pdf, 1e-6);
        worst[si] = (worst[si].0.max(ev), worst[si].1.max(ep));
        let ok_v = (0..3).all(|c| close(ours_v[c], value[c], 5e-5, 1e-6 * scale_v.max(1.0)));
        let ok_p = close(ours_p, pdf, 5e-5, 1e-6);
        if !(ok_v && ok_p) {
            failures.push(format!(
                "{name}: wi {wi:?} wo {wo:?}: eval {ours_v:?} vs Mitsuba {value:?}, pdf {ours_p} vs {pdf}"
            ));
        }
    }
    for (i, (name, _)) in mitsuba_values::SPECS.iter().enumerate() {
        println!("{name:55} max rel. error eval {:.2e}, pdf {:.2e}", worst[i].0, worst[i].1);
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases differ:\n{}",
        failures.len(),
        mitsuba_values::EVAL_CASES.len(),
        failures.join("\n")
    );
}

#[test]
fn samples_agree_with_mitsuba() {
    let tables = spec_tables();
    let mut failures = Vec::new();
    let mut worst = (0.0f32, 0.0f32, 0.0f32);
    let mut deviating = 0;
    for &(si, wi, u1, u2, out) in &mitsuba_values::SAMPLE_CASES {
        let (name, spec) = &mitsuba_values::SPECS[si];
        let bsdf = spec.bsdf(&tables[si]);
        let wi = Vec3::from_array(wi);
        let ours = bsdf.sample(wi, u1, Vec2::from_array(u2));
        match (ours, out) {
            (None, None) => {}
            (Some(s), Some((wo, pdf, eta, weight))) => {
                let wo = Vec3::from_array(wo);
                let dwo = (s.wo - wo).abs().max_element();
                let ep = rel_err(s.pdf, pdf, 1e-6);
                // Where Mitsuba's weight is not eval/pdf (rough dielectric without visible normals; see
                // roughdielectric.rs) ours is eval/pdf, whose parts are checked against Mitsuba above.
                let weight = if matches!(spec, Spec::RoughDielectric { sample_visible: false, .. }) {
                    deviating += 1;
                    (bsdf.eval(wi, s.wo) / s.pdf).to_array()
                } else {
                    weight
                };
                let ew = (0..3).map(|c| rel_err(s.weight[c], weight[c], 1e-6)).fold(0.0, f32::max);
                worst = (worst.0.max(dwo), worst.1.max(ep), worst.2.max(ew));
                if dwo > 1e-5 || ep > 1e-4 || ew > 1e-4 || s.eta != eta {
                    failures.push(format!(
                        "{name}: wi {wi:?} u {u1} {u2:?}: ours {s:?}, Mitsuba wo {wo:?} pdf {pdf} eta {eta} weight {weight:?}"
                    ));
                }
            }
            (a, b) => failures.push(format!("{name}: wi {wi:?} u {u1} {u2:?}: ours {a:?}, Mitsuba {b:?}")),
        }
    }
    println!(
        "max |Δwo| {:.2e}, max rel. error pdf {:.2e}, weight {:.2e} ({deviating} weights compared with eval/pdf)",
        worst.0, worst.1, worst.2
    );
    assert!(
        failures.is_empty(),
        "{} of {} samples differ:\n{}",
        failures.len(),
        mitsuba_values::SAMPLE_CASES.len(),
        failures.join("\n")
    );
}

// ---------------------------------------------------------------------------------------------------------
// χ² tests of every sampler against its density (Mitsuba's procedure, 10⁶ samples each).

const WHITE: [f32; 3] = [1.0, 1.0, 1.0];
const GGX: MicrofacetType = MicrofacetType::Ggx;
const BECKMANN: MicrofacetType = MicrofacetType::Beckmann;

const fn rough_conductor(dist: MicrofacetType, alpha_u: f32, alpha_v: f32, sample_visible: bool) -> Spec {
    Spec::RoughConductor { dist, alpha_u, alpha_v, sample_visible, material: "none", spec: WHITE }
}

const fn rough_dielectric(
    dist: MicrofacetType,
    alpha_u: f32,
    alpha_v: f32,
    sample_visible: bool,
    eta: (f32, f32),
) -> Spec {
    Spec::RoughDielectric {
        dist,
        alpha_u,
        alpha_v,
        sample_visible,
        int_ior: eta.0,
        ext_ior: eta.1,
        spec_r: WHITE,
        spec_t: WHITE,
    }
}

const fn rough_plastic(
    dist: MicrofacetType,
    alpha: f32,
    sample_visible: bool,
    nonlinear: bool,
    diffuse: f32,
    spec: f32,
) -> Spec {
    Spec::RoughPlastic {
        dist,
        alpha,
        int_ior: 1.49,
        ext_ior: 1.000277,
        diffuse: [diffuse; 3],
        spec: [spec; 3],
        nonlinear,
        sample_visible,
    }
}

const BK7: (f32, f32) = (1.5046, 1.000277);

/// One χ² test: a BSDF, an incident direction (normalised when run) and the histogram's resolution.
struct Chi2Case {
    name: &'static str,
    spec: Spec,
    wi: [f32; 3],
    res: usize,
    ires: usize,
}

const fn case(name: &'static str, spec: Spec, wi: [f32; 3], res: usize, ires: usize) -> Chi2Case {
    Chi2Case { name, spec, wi, res, ires }
}

/// Every χ² test on the sphere: Mitsuba's own BSDF test cases, plus grazing and inside incidence, both
/// distributions, both sampling strategies, anisotropy and the rough plastics of the test scenes.
const CHI2_CASES: &[Chi2Case] = &[
    case("roughconductor ggx 0.05", rough_conductor(GGX, 0.05, 0.05, true), [1.0, 1.0, 1.0], 140, 16),
    case("roughconductor beckmann 0.05 all", rough_conductor(BECKMANN, 0.05, 0.05, false), [1.0, 1.0, 1.0], 140, 16),
    case("roughconductor beckmann aniso all", rough_conductor(BECKMANN, 0.2, 0.05, false), [1.0, 1.0, 1.0], 101, 16),
    case("roughconductor beckmann aniso visible", rough_conductor(BECKMANN, 0.2, 0.05, true), [1.0, 1.0, 1.0], 101, 16),
    case("roughconductor ggx aniso all", rough_conductor(GGX, 0.2, 0.05, false), [1.0, 1.0, 1.0], 101, 8),
    case("roughconductor ggx aniso visible", rough_conductor(GGX, 0.2, 0.05, true), [1.0, 1.0, 1.0], 101, 8),
    case("roughconductor ggx 0.5 grazing", rough_conductor(GGX, 0.5, 0.5, true), [0.8, 0.3, 0.02], 101, 16),
    case(
        "roughconductor beckmann 0.6/0.2 grazing",
        rough_conductor(BECKMANN, 0.6, 0.2, true),
        [-0.3, 0.9, 0.05],
        101,
        16,
    ),
    case(
        "roughdielectric beckmann 0.5 grazing",
        rough_dielectric(BECKMANN, 0.5, 0.5, true, BK7),
        [0.8, 0.3, 0.05],
        101,
        8,
    ),
    case("roughdielectric beckmann 0.5 all", rough_dielectric(BECKMANN, 0.5, 0.5, false, BK7), [0.5, 0.0, 0.5], 201, 4),
    case(
        "roughdielectric beckmann 0.5 visible",
        rough_dielectric(BECKMANN, 0.5, 0.5, true, BK7),
        [0.5, 0.0, 0.5],
        101,
        4,
    ),
    case("roughdielectric ggx 0.5 all", rough_dielectric(GGX, 0.5, 0.5, false, BK7), [0.5, 0.0, 0.5], 201, 4),
    case(
        "roughdielectric ggx 0.5 visible grazing",
        rough_dielectric(GGX, 0.5, 0.5, true, BK7),
        [0.5, 0.5, 0.001],
        101,
        8,
    ),
    case(
        "roughdielectric beckmann 0.5 inside",
        rough_dielectric(BECKMANN, 0.5, 0.5, true, BK7),
        [0.2, -0.6, -0.5],
        201,
        4,
    ),
    case(
        "roughdielectric beckmann 0.5 inside tir",
        rough_dielectric(BECKMANN, 0.5, 0.5, true, BK7),
        [0.8, 0.3, -0.05],
        101,
        8,
    ),
    case(
        "roughdielectric beckmann 0.5 from denser",
        rough_dielectric(BECKMANN, 0.5, 0.5, true, (1.0, 1.5)),
        [0.2, -0.6, 0.5],
        101,
        4,
    ),
    case("roughdielectric ggx aniso", rough_dielectric(GGX, 0.5, 0.2, true, BK7), [-0.5, -0.5, 0.1], 201, 4),
    case(
        "roughdielectric beckmann aniso all inside",
        rough_dielectric(BECKMANN, 0.5, 0.2, false, BK7),
        [0.3, -0.2, -0.7],
        201,
        4,
    ),
    case("roughdielectric ggx 0.1", rough_dielectric(GGX, 0.1, 0.1, true, BK7), [0.5, 0.3, 0.8], 101, 16),
    case("roughdielectric ggx 0.2 all inside", rough_dielectric(GGX, 0.2, 0.2, false, BK7), [0.1, 0.4, -0.8], 101, 8),
    case(
        "plastic",
        Spec::Plastic { int_ior: 1.49, ext_ior: 1.000277, diffuse: [0.5; 3], spec: WHITE, nonlinear: false },
        [0.0, 0.0, 1.0],
        101,
        4,
    ),
    case(
        "plastic nonlinear grazing",
        Spec::Plastic { int_ior: 1.7, ext_ior: 1.0, diffuse: [0.8, 0.3, 0.1], spec: [0.6, 0.7, 0.9], nonlinear: true },
        [0.9, -0.3, 0.05],
        101,
        8,
    ),
    case("roughplastic ggx 0.05", rough_plastic(GGX, 0.05, true, false, 0.1, 0.7), [0.0, 0.0, 1.0], 201, 16),
    case("roughplastic beckmann 0.25", rough_plastic(BECKMANN, 0.25, true, false, 0.1, 0.7), [0.0, 0.0, 1.0], 101, 4),
    case("roughplastic ggx 0.01 oblique", rough_plastic(GGX, 0.01, true, false, 0.8, 1.0), [0.6, 0.2, 0.5], 101, 32),
    case("roughplastic ggx 0.1 nonlinear", rough_plastic(GGX, 0.1, true, true, 0.5, 1.0), [0.3, 0.2, 0.9], 101, 16),
    case("roughplastic ggx 0.4 grazing", rough_plastic(GGX, 0.4, true, false, 0.5, 1.0), [-0.8, 0.4, 0.05], 101, 8),
    case("roughplastic ggx 1.0", rough_plastic(GGX, 1.0, true, true, 0.3, 0.9), [0.5, 0.5, 0.5], 101, 4),
    case("roughplastic beckmann 0.05", rough_plastic(BECKMANN, 0.05, true, false, 0.5, 1.0), [0.4, 0.0, 0.7], 101, 16),
    case(
        "roughplastic beckmann 0.1 all",
        rough_plastic(BECKMANN, 0.1, false, true, 0.5, 1.0),
        [0.2, -0.5, 0.6],
        101,
        16,
    ),
    case("diffuse", Spec::Diffuse { reflectance: [0.2, 0.4, 0.6] }, [0.3, 0.2, 0.5], 101, 4),
];

/// The delta lobe choices tested with a discrete χ² (see [`chi2_delta_lobe_choice`]).
const DISCRETE_CASES: &[(Spec, [f32; 3])] = &[
    (Spec::Dielectric { int_ior: 1.5046, ext_ior: 1.000277, spec_r: WHITE, spec_t: WHITE }, [0.6, 0.1, 0.4]),
    (Spec::Dielectric { int_ior: 1.5046, ext_ior: 1.000277, spec_r: WHITE, spec_t: WHITE }, [0.2, 0.3, -0.9]),
    (Spec::Dielectric { int_ior: 1.33, ext_ior: 1.0, spec_r: WHITE, spec_t: WHITE }, [0.9, 0.0, 0.03]),
    (Spec::ThinDielectric { int_ior: 1.5046, ext_ior: 1.000277, spec_r: WHITE, spec_t: WHITE }, [0.5, -0.5, 0.2]),
    (Spec::ThinDielectric { int_ior: 1.5046, ext_ior: 1.000277, spec_r: WHITE, spec_t: WHITE }, [0.1, 0.1, -0.9]),
];

/// The per-test significance: 1% over all χ² tests of this file, with Šidák's correction.
fn significance() -> f64 {
    sidak(0.01, CHI2_CASES.len() + DISCRETE_CASES.len())
}

/// Runs the χ² cases whose names start with `family`.
fn run_chi2(family: &str) {
    let mut failures = Vec::new();
    let mut ran = 0;
    for (i, c) in CHI2_CASES.iter().enumerate().filter(|(_, c)| c.name.starts_with(family)) {
        let tables = c.spec.tables();
        let bsdf = c.spec.bsdf(&tables);
        let wi = Vec3::from_array(c.wi).normalize();
        let cfg = Chi2Config { res: c.res, ires: c.ires, seed: i as u64, ..Chi2Config::default() };
        let outcome = bsdf_test(&cfg, &bsdf, wi);
        println!("{:45} {outcome}", c.name);
        if !outcome.accepted(significance()) {
            failures.push(format!("{}: {outcome}", c.name));
        }
        ran += 1;
    }
    assert!(ran > 0, "no χ² case named {family}");
    assert!(failures.is_empty(), "rejected at level {:.2e}:\n{}", significance(), failures.join("\n"));
}

#[test]
fn chi2_roughconductor() {
    run_chi2("roughconductor");
}

#[test]
fn chi2_roughdielectric() {
    run_chi2("roughdielectric");
}

#[test]
fn chi2_plastic() {
    run_chi2("plastic");
}

#[test]
fn chi2_roughplastic() {
    run_chi2("roughplastic");
}

#[test]
fn chi2_diffuse() {
    run_chi2("diffuse");
}

/// Delta BSDFs choose between two directions with the probabilities they report: a two-cell χ² on the
/// choice against the Fresnel (or slab) reflectance, and every sample's `pdf` equal to that probability.
#[test]
fn chi2_delta_lobe_choice() {
    let n = 1_000_000;
    let mut failures = Vec::new();
    for (i, (spec, wi)) in DISCRETE_CASES.iter().enumerate() {
        let tables = spec.tables();
        let bsdf = spec.bsdf(&tables);
        let wi = Vec3::from_array(*wi).normalize();
        let mut rng = Rng::for_sample(i as u64, 0, 7);
        let mut counts = [0u64; 2];
        let mut p_reflect = None;
        for _ in 0..n {
            let s = bsdf.sample(wi, rng.next_f32(), Vec2::new(rng.next_f32(), rng.next_f32())).expect("a sample");
            let reflected = s.lobe == Lobes::DELTA_REFLECTION;
            counts[usize::from(!reflected)] += 1;
            let p = if reflected { s.pdf } else { 1.0 - s.pdf };
            assert!((p - *p_reflect.get_or_insert(p)).abs() < 1e-6, "{spec:?}: the choice probability changes");
        }
        let p = f64::from(p_reflect.unwrap_or(0.0));
        let outcome = discrete_test(&counts, &[p, 1.0 - p], n);
        println!("{spec:?} wi {wi:?}: P(reflect) {p:.5}, {outcome}");
        if !outcome.accepted(significance()) {
            failures.push(format!("{spec:?}: {outcome}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

// ---------------------------------------------------------------------------------------------------------
// Consistency of sample, eval and pdf; energy; finite results.

/// Incident directions for the per-sample checks: normal, oblique, grazing, and (for two-sided BSDFs)
/// the same from inside.
fn incident_directions(two_sided: bool) -> Vec<Vec3> {
    let mut v = vec![unit(0.0, 0.0, 1.0), unit(0.3, 0.2, 0.9), unit(-0.7, 0.4, 0.3), unit(0.6, -0.78, 0.03)];
    if two_sided {
        let inside: Vec<Vec3> = v.iter().map(|w| Vec3::new(w.y, w.x, -w.z)).collect();
        v.extend(inside);
    }
    v
}

/// At every sampled direction of a smooth lobe, `sample`'s pdf is `pdf(wo)` and its weight `eval/pdf`;
/// `eval_pdf` is exactly `(eval, pdf)`; delta samples have no density. Every output is finite.
#[test]
fn sample_eval_pdf_consistency() {
    let tables = spec_tables();
    let n = 4000;
    let (mut worst_pdf, mut worst_weight, mut checked) = (0.0f32, 0.0f32, 0usize);
    let mut failures = Vec::new();
    for (si, (name, spec)) in mitsuba_values::SPECS.iter().enumerate() {
        let bsdf = spec.bsdf(&tables[si]);
        for (k, wi) in incident_directions(spec.two_sided()).into_iter().enumerate() {
            let mut rng = Rng::for_sample(si as u64, k as u32, 11);
            for _ in 0..n {
                let (u1, u2) = (rng.next_f32(), Vec2::new(rng.next_f32(), rng.next_f32()));
                let Some(s) = bsdf.sample(wi, u1, u2) else { continue };
                let sane = s.wo.is_finite()
                    && (s.wo.length() - 1.0).abs() < 1e-4
                    && s.pdf.is_finite()
                    && s.pdf > 0.0
                    && s.weight.is_finite()
                    && s.weight.min_element() >= 0.0
                    && s.eta.is_finite()
                    && s.eta > 0.0
                    && s.lobe.0.count_ones() == 1
                    && bsdf.lobes().intersects(s.lobe);
                if !sane {
                    failures.push(format!("{name}: wi {wi:?}: malformed sample {s:?}"));
                    continue;
                }
                let (value, pdf) = (bsdf.eval(wi, s.wo), bsdf.pdf(wi, s.wo));
                if bsdf.eval_pdf(wi, s.wo) != (value, pdf) {
                    failures.push(format!("{name}: wi {wi:?} wo {:?}: eval_pdf differs from (eval, pdf)", s.wo));
                }
                if s.lobe.intersects(Lobes::DELTA) {
                    if bsdf.lobes().is_delta_only() && (value != Vec3::ZERO || pdf != 0.0) {
                        failures.push(format!("{name}: a delta-only BSDF has a density at {:?}", s.wo));
                    }
                    continue;
                }
                checked += 1;
                let ep = rel_err(s.pdf, pdf, 0.0);
                let expect = value / s.pdf;
                let ew =
                    (0..3).map(|c| rel_err(s.weight[c], expect[c], 1e-3 * s.weight.max_element())).fold(0.0, f32::max);
                worst_pdf = worst_pdf.max(ep);
                worst_weight = worst_weight.max(ew);
                // The half vector recomputed from `wo` loses a few digits near grazing and critical angles.
                if ep > 2e-3 || ew > 2e-3 {
                    failures.push(format!(
                        "{name}: wi {wi:?} wo {:?}: sample pdf {} vs pdf {pdf}, weight {:?} vs eval/pdf {expect:?}",
                        s.wo, s.pdf, s.weight
                    ));
                }
            }
        }
    }
    println!("{checked} smooth samples: max rel. error of pdf {worst_pdf:.2e}, of weight {worst_weight:.2e}");
    assert!(failures.is_empty(), "{} failures:\n{}", failures.len(), failures[..failures.len().min(40)].join("\n"));
}

/// Mean and standard error per channel of the energy-conserving weights: transmission's radiance scaling
/// `1/η²` is undone (multiplied by the sample's `eta²`), lost samples count zero.
fn albedo(bsdf: &Bsdf, wi: Vec3, n: usize, seed: u64) -> (Vec3, Vec3) {
    let mut rng = Rng::for_sample(seed, 0, 5);
    let (mut sum, mut sum2) = (glam::DVec3::ZERO, glam::DVec3::ZERO);
    for _ in 0..n {
        let (u1, u2) = (rng.next_f32(), Vec2::new(rng.next_f32(), rng.next_f32()));
        if let Some(s) = bsdf.sample(wi, u1, u2) {
            let w = (s.weight * (s.eta * s.eta)).as_dvec3();
            sum += w;
            sum2 += w * w;
        }
    }
    let mean = sum / n as f64;
    let var = (sum2 / n as f64 - mean * mean).max(glam::DVec3::ZERO);
    (mean.as_vec3a(), (var / n as f64).map(f64::sqrt).as_vec3a())
}

/// No BSDF reflects and transmits more than it receives: the directional albedo is at most 1 (to within
/// five standard errors and 1e-3), for every BSDF of the Mitsuba comparison and every test direction.
#[test]
fn albedo_at_most_one() {
    let tables = spec_tables();
    let mut failures = Vec::new();
    let mut worst = 0.0f32;
    for (si, (name, spec)) in mitsuba_values::SPECS.iter().enumerate() {
        let bsdf = spec.bsdf(&tables[si]);
        for (k, wi) in incident_directions(spec.two_sided()).into_iter().enumerate() {
            let (mean, se) = albedo(&bsdf, wi, 20_000, (si * 16 + k) as u64);
            worst = worst.max(mean.max_element());
            if (mean - 5.0 * se).max_element() > 1.0 + 1e-3 {
                failures.push(format!("{name}: wi {wi:?}: albedo {mean:?} ± {se:?}"));
            }
        }
    }
    println!("largest albedo {worst:.4}");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// A white perfect conductor (`material = "none"`) of low roughness reflects (almost) everything: the
/// only loss is Smith's shadowing, which vanishes with the roughness.
#[test]
fn white_rough_conductor_albedo_near_one() {
    let cases = [(GGX, 0.01, 2e-3), (BECKMANN, 0.01, 2e-3), (GGX, 0.05, 1e-2), (BECKMANN, 0.05, 1e-2)];
    for (dist, alpha, tol) in cases {
        for sample_visible in [true, false] {
            let spec = rough_conductor(dist, alpha, alpha, sample_visible);
            let tables = spec.tables();
            let bsdf = spec.bsdf(&tables);
            for wi in [unit(0.0, 0.0, 1.0), unit(0.5, 0.2, 0.8), unit(-0.5, 0.6, 0.6)] {
                let (mean, se) = albedo(&bsdf, wi, 100_000, 3);
                println!("{dist:?} α {alpha} visible {sample_visible} wi {wi:?}: albedo {:.5} ± {:.5}", mean.x, se.x);
                assert!((mean.x - 1.0).abs() <= tol + 5.0 * se.x, "{dist:?} α {alpha}: albedo {mean:?} ± {se:?}");
            }
        }
    }
}

/// Degenerate and extreme BSDFs beside those of the Mitsuba comparison.
fn extreme_specs() -> Vec<Spec> {
    let mut v = Vec::new();
    for dist in [GGX, BECKMANN] {
        for sample_visible in [true, false] {
            for (au, av) in [(0.0, 0.0), (1e-6, 1e-6), (5.0, 5.0), (1e-4, 3.0)] {
                v.push(rough_conductor(dist, au, av, sample_visible));
                v.push(rough_dielectric(dist, au, av, sample_visible, BK7));
                v.push(rough_dielectric(dist, au, av, sample_visible, (1.0, 2.4)));
            }
        }
    }
    v.push(rough_plastic(GGX, 1e-5, true, true, 1.0, 1.0));
    v.push(rough_plastic(BECKMANN, 4.0, false, false, 0.0, 0.0));
    v.push(Spec::Dielectric { int_ior: 1.0, ext_ior: 1.0, spec_r: WHITE, spec_t: WHITE });
    v.push(Spec::ThinDielectric { int_ior: 1.0, ext_ior: 1.0, spec_r: WHITE, spec_t: WHITE });
    v.push(Spec::Plastic { int_ior: 1.0001, ext_ior: 1.0, diffuse: [1.0; 3], spec: [0.0; 3], nonlinear: true });
    v
}

/// Unit directions that stress the formulas: the poles, the horizon, just off it, and seeded random ones.
fn stress_directions() -> Vec<Vec3> {
    let mut v = Vec::new();
    for z in [1.0f32, 0.999_999, 0.7, 0.1, 1e-3, 1e-7, 0.0] {
        for s in [1.0f32, -1.0] {
            let r = (1.0 - z * z).max(0.0).sqrt();
            for phi in [0.0f32, 0.7, 2.0, 3.5] {
                v.push(Vec3::new(r * phi.cos(), r * phi.sin(), s * z));
            }
        }
    }
    let mut rng = Rng::for_sample(99, 0, 1);
    while v.len() < 120 {
        let p = Vec3::new(rng.next_f32() * 2.0 - 1.0, rng.next_f32() * 2.0 - 1.0, rng.next_f32() * 2.0 - 1.0);
        if p.length_squared() > 1e-4 && p.length_squared() <= 1.0 {
            v.push(p.normalize());
        }
    }
    v
}

/// No function returns a non-number, an infinity or a negative value for unit directions, whatever the
/// parameters (zero and huge roughness, index-matched interfaces, black textures).
#[test]
fn finite_results_for_every_direction() {
    let dirs = stress_directions();
    let us = [0.0f32, 1e-7, 0.5, 0.999, 1.0 - f32::EPSILON / 2.0];
    let mut failures = Vec::new();
    let extreme: Vec<(Spec, Tables)> = extreme_specs().into_iter().map(|s| (s, s.tables())).collect();
    let compared = mitsuba_values::SPECS.iter().zip(spec_tables()).map(|((_, s), t)| (*s, t));
    for (spec, tables) in compared.chain(extreme.iter().map(|(s, t)| (*s, t))) {
        let bsdf = spec.bsdf(tables);
        for &wi in &dirs {
            for &wo in dirs.iter().chain([-wi, wi, Vec3::new(-wi.x, -wi.y, wi.z)].iter()) {
                let (value, pdf) = bsdf.eval_pdf(wi, wo);
                if !(value.is_finite() && value.min_element() >= 0.0 && pdf.is_finite() && pdf >= 0.0) {
                    failures.push(format!("{spec:?}: eval_pdf({wi:?}, {wo:?}) = {value:?}, {pdf}"));
                }
            }
            let t = bsdf.eval_null_transmission(wi);
            if !(t.is_finite() && t.min_element() >= 0.0) {
                failures.push(format!("{spec:?}: null transmission {t:?} for {wi:?}"));
            }
            for &u1 in &us {
                for &a in &us {
                    for &b in &us {
                        let Some(s) = bsdf.sample(wi, u1, Vec2::new(a, b)) else { continue };
                        let ok = s.wo.is_finite()
                            && (s.wo.length() - 1.0).abs() < 1e-3
                            && s.pdf.is_finite()
                            && s.pdf > 0.0
                            && s.weight.is_finite()
                            && s.weight.min_element() >= 0.0
                            && s.eta.is_finite();
                        if !ok {
                            failures.push(format!("{spec:?}: sample({wi:?}, {u1}, ({a}, {b})) = {s:?}"));
                        }
                    }
                }
            }
        }
    }
    assert!(failures.is_empty(), "{} failures:\n{}", failures.len(), failures[..failures.len().min(30)].join("\n"));
}

// ---------------------------------------------------------------------------------------------------------
// Tables and helpers.

#[test]
fn conductor_table_has_every_mitsuba_name() {
    let names: Vec<&str> = conductor_names().collect();
    assert_eq!(names.len(), 71);
    for n in ["Ag", "Al", "Au", "Cr", "Cu", "Cu_palik", "Hg", "Ir", "TiN", "W", "a-C", "d-C", "V_palik"] {
        assert!(names.contains(&n), "{n} missing");
    }
    for n in &names {
        let (eta, k) = conductor_ior(n).unwrap();
        assert!(eta.is_finite() && k.is_finite() && eta.min_element() >= 0.0 && k.min_element() >= 0.0, "{n}");
    }
    assert_eq!(conductor_ior("none"), Some((Vec3::ZERO, Vec3::ONE)));
    assert_eq!(conductor_ior("gold"), None);
    assert_eq!(conductor_ior("au"), None, "Mitsuba's names are case-sensitive file names");
    // Gold reflects red more than blue at normal incidence.
    let (eta, k) = conductor_ior("Au").unwrap();
    let f = raylab::bsdf::fresnel::fresnel_conductor(1.0, eta, k);
    assert!(f.x > 0.9 && f.z < 0.5, "{f:?}");
}

#[test]
fn erf_and_erfinv_are_accurate() {
    use raylab::bsdf::microfacet::{erf, erfinv};
    // Reference values of erf (Abramowitz and Stegun, table 7.1, and exact series).
    let known: [(f32, f64); 8] = [
        (0.0, 0.0),
        (0.01, 0.011_283_415_555_849),
        (0.1, 0.112_462_916_018_285),
        (0.5, 0.520_499_877_813_047),
        (1.0, 0.842_700_792_949_715),
        (1.5, 0.966_105_146_475_311),
        (2.0, 0.995_322_265_018_953),
        (3.0, 0.999_977_909_503_001),
    ];
    for (x, e) in known {
        let (ours, ours_neg) = (f64::from(erf(x)), f64::from(erf(-x)));
        assert!((ours - e).abs() <= 3e-7 * e.max(1e-3), "erf({x}) = {ours} vs {e}");
        assert!((ours_neg + e).abs() <= 3e-7 * e.max(1e-3), "erf(-{x}) = {ours_neg}");
    }
    for i in -999..=999 {
        let y = i as f32 / 1000.0;
        let x = erfinv(y);
        assert!((erf(x) - y).abs() <= 1e-6 + 2e-6 * y.abs(), "erf(erfinv({y})) = {}", erf(x));
    }
    assert_eq!(erfinv(1.0), f32::INFINITY);
    assert_eq!(erfinv(-1.0), f32::NEG_INFINITY);
}
