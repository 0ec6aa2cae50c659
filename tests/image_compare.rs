//! Mitsuba's render regression test (`raylab::image::compare`): an image against itself passes, a small bias
//! fails, and on a synthetic pair the counts equal those of Mitsuba's own procedure.

mod common;

use raylab::geometry::Vec3;
use raylab::image::compare::{self, CompareError};
use raylab::image::read_linear_image;
use raylab::render::Image;

/// Knuth's multiplicative hash of `n` as a float in [0, 1): exact in double precision, rounded once to single,
/// so that NumPy reproduces it bit for bit.
fn u(n: u64) -> f32 {
    (((n * 2_654_435_761) % (1 << 32)) as f64 / 4_294_967_296.0) as f32
}

/// `x^k` by repeated multiplication in single precision (as the Python script does it).
fn ipow(x: f32, k: u32) -> f32 {
    (0..k).fold(1.0, |r, _| r * x)
}

const W: u32 = 64;
const H: u32 = 48;

fn synthetic(f: impl Fn(u64) -> f32) -> Image {
    let pixels = (0..u64::from(W * H)).map(|i| Vec3::new(f(3 * i), f(3 * i + 1), f(3 * i + 2))).collect();
    Image { width: W, height: H, pixels }
}

/// The synthetic reference, its per-sample variance, and an image whose offsets are `scale · u^power`
/// standard deviations of the mean.
fn synthetic_pair(power: u32, scale: f32, spp: u32) -> (Image, Image, Image) {
    let reference = synthetic(|n| 0.05 + 0.9 * u(n));
    let variance = synthetic(|n| 0.5 * u(n + 1_000_003));
    let image = synthetic(|n| {
        let r = 0.05 + 0.9 * u(n);
        let v = 0.5 * u(n + 1_000_003);
        r + (v / spp as f32).sqrt() * (scale * ipow(u(n + 2_000_003), power))
    });
    (image, reference, variance)
}

/// The expected counts were computed with Mitsuba 3.9.1 itself (`scalar_rgb`), following
/// `src/render/tests/test_renders.py`: the same three images built in NumPy float32 (the hash `u`, `ipow` by
/// repeated multiplication), converted to XYZ with `mi.Bitmap(a, PixelFormat.RGB).convert(PixelFormat.XYZ,
/// Struct.Type.Float32, False)`, then its `z_test` (NumPy z, `dr.erf` on a `drjit.scalar.ArrayXf`) with
/// spp = 2e6 // 3072 = 651, α = 1 − 0.99^(1/3072) and `np.count_nonzero(p_value > alpha)`. Output:
/// `power 28 scale 9.0: passing channels 9188 of 9216, pass False, min p 0.0` and
/// `power 32 scale 9.0: passing channels 9202 of 9216, pass True, min p 0.0`
/// (9193 passing channels are needed: 9188 fails and 9202 passes narrowly, so the counting is exercised).
#[test]
fn synthetic_pair_matches_mitsubas_procedure() {
    let spp = compare::mitsuba_spp(u64::from(W * H));
    assert_eq!(spp, 651);
    for (power, passing, passed, failing_pixels) in [(28, 9188, false, 28), (32, 9202, true, 14)] {
        let (image, reference, variance) = synthetic_pair(power, 9.0, spp);
        let z = compare::z_test(&image, &reference, &variance, spp).unwrap();
        assert_eq!(z.channels_passing, passing, "power {power}");
        assert_eq!(z.passed, passed, "power {power}");
        assert_eq!(z.min_p, 0.0, "power {power}");
        assert_eq!(z.pixel_fails.iter().filter(|&&f| f).count(), failing_pixels, "power {power}");
        assert!((z.alpha - 3.271_588_350_672_871_6e-6).abs() < 1e-18);
    }
}

#[test]
fn xyz_conversion_and_p_values() {
    // Mitsuba's conversion of white.
    let xyz = compare::rgb_to_xyz(Vec3::ONE);
    assert!((xyz[0] - 0.950456).abs() < 1e-6 && (xyz[1] - 1.0).abs() < 1e-6 && (xyz[2] - 1.088754).abs() < 1e-6);
    assert_eq!(compare::p_value(0.0), 1.0);
    assert!((compare::p_value(1.959_964) - 0.05).abs() < 1e-6);
    assert_eq!(compare::p_value(40.0), 0.0);
    assert!(compare::p_value(f32::NAN).is_nan());
    // The critical z sits between the last passing and the first failing value.
    let alpha = compare::sidak_alpha(65_536) as f32;
    let zc = compare::critical_z(alpha);
    assert!(compare::p_value(zc) <= alpha && compare::p_value(zc * 0.999) > alpha, "zc {zc}");
    assert!((5.0..5.5).contains(&zc), "zc {zc}");
}

#[test]
fn identical_passes_and_bias_fails_on_synthetic_data() {
    let (_, reference, variance) = synthetic_pair(1, 0.0, 651);
    let same = compare::z_test(&reference, &reference, &variance, 651).unwrap();
    assert!(same.passed);
    assert_eq!(same.channels_passing, 3 * u64::from(W * H));
    assert_eq!(same.worst_z, 0.0);
    let biased =
        Image { pixels: reference.pixels.iter().map(|p| *p + Vec3::splat(0.05)).collect(), ..reference.clone() };
    let z = compare::z_test(&biased, &reference, &variance, 651).unwrap();
    assert!(!z.passed, "a bias of 0.05 must fail: {} channels pass", z.channels_passing);
    let d = compare::difference(&biased, &reference).unwrap();
    assert!(d.rel_mse > 0.0 && (d.max_abs - 0.05).abs() < 1e-6 && (d.mean_abs - 0.05).abs() < 1e-6);
}

#[test]
fn nan_pixels_fail_and_sizes_are_checked() {
    let (_, reference, variance) = synthetic_pair(1, 0.0, 651);
    let mut image = reference.clone();
    image.pixels[5] = Vec3::new(f32::NAN, 0.0, 0.0);
    let z = compare::z_test(&image, &reference, &variance, 651).unwrap();
    assert!(z.pixel_fails[5] && z.min_p.is_nan() && z.worst_z.is_infinite());
    assert_eq!(z.worst_pixel, (5, 0));
    assert_eq!(z.channels_passing, 3 * u64::from(W * H) - 3, "a NaN in RGB makes every XYZ channel NaN");
    let small = Image::new(W, H - 1);
    assert!(matches!(
        compare::z_test(&small, &reference, &variance, 651),
        Err(CompareError::SizeMismatch { what: "image", .. })
    ));
    assert!(matches!(
        compare::z_test(&reference, &reference, &small, 651),
        Err(CompareError::SizeMismatch { what: "variance", .. })
    ));
    assert!(matches!(compare::z_test(&reference, &reference, &variance, 0), Err(CompareError::ZeroSpp)));
    assert!(matches!(compare::difference(&small, &reference), Err(CompareError::SizeMismatch { .. })));
    let error = z.error_rgb8();
    assert_eq!(error.len(), 3 * (W * H) as usize);
    assert_eq!(&error[15..18], &[255, 0, 0], "failing pixels are red");
}

/// Mitsuba's own reference against itself passes, and plus a small bias fails.
#[test]
fn mitsuba_reference_against_itself_and_biased() {
    let dir = "scenes/mitsuba-data/tests/scenes/bsdf_spheres/refs";
    let (Some(rp), Some(vp)) = (
        common::data_file(&format!("{dir}/test_arealight_ref_rgb.exr")),
        common::data_file(&format!("{dir}/test_arealight_ref_rgb_var.exr")),
    ) else {
        return;
    };
    let reference = read_linear_image(&rp).unwrap();
    let variance = read_linear_image(&vp).unwrap();
    let spp = compare::mitsuba_spp(reference.pixels.len() as u64);
    let z = compare::z_test(&reference, &reference, &variance, spp).unwrap();
    assert!(z.passed && z.worst_z == 0.0);
    let biased =
        Image { pixels: reference.pixels.iter().map(|p| *p * 1.05 + Vec3::splat(0.01)).collect(), ..reference.clone() };
    let z = compare::z_test(&biased, &reference, &variance, spp).unwrap();
    assert!(!z.passed, "5 % + 0.01 must fail: {:.1} of {} pixels pass", z.pixels_passing(), z.pixels());
}
