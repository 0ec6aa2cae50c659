//! Spectra in an RGB renderer, as Mitsuba 3's RGB variants convert them: wavelength–value lists integrated
//! against the CIE 1931 colour-matching functions (times the D65 illuminant for reflectances, not for
//! emitters) and converted to linear sRGB; a uniform spectrum on an emitter is the RGB of a flat spectrum,
//! `v · xyz_to_srgb(1, 1, 1)` (slightly purple in sRGB, whose white point is D65).
//!
//! The tables are the CIE 1931 2° standard observer and the D65 illuminant at 5 nm from 360 to 830 nm, as
//! Mitsuba 3.9 tabulates them (D65 scaled by Mitsuba's normalisation), read from its `cie1931_xyz` and
//! `cie_d65` functions.

use crate::geometry::Vec3;
use crate::render::film_tile::xyz_to_srgb;

const CIE_MIN: f32 = 360.0;
const CIE_MAX: f32 = 830.0;
const CIE_SAMPLES: usize = 95;
/// Mitsuba's `MI_CIE_Y_NORMALIZATION`: 1 / ∫ ȳ(λ) dλ.
const CIE_Y_NORMALIZATION: f32 = (1.0 / 106.750_259_399_414_06) as f32;

const CIE_X: [f32; CIE_SAMPLES] = [
    0.0001299,
    0.0002321,
    0.0004149,
    0.0007416,
    0.001368,
    0.002236,
    0.004243,
    0.00765,
    0.01431,
    0.02319,
    0.04351,
    0.07763,
    0.13438,
    0.21477,
    0.2839,
    0.3285,
    0.34828,
    0.34806,
    0.3362,
    0.3187,
    0.2908,
    0.2511,
    0.19536,
    0.1421,
    0.09564,
    0.05795001,
    0.03201,
    0.0147,
    0.0049,
    0.0024,
    0.0093,
    0.0291,
    0.06327,
    0.1096,
    0.1655,
    0.2257499,
    0.2904,
    0.3597,
    0.4334499,
    0.5120501,
    0.5945,
    0.6784,
    0.7621,
    0.8425,
    0.9163,
    0.9786,
    1.0263,
    1.0567,
    1.0622,
    1.0456,
    1.0026,
    0.9384,
    0.8544499,
    0.7514,
    0.6424,
    0.5419,
    0.4479,
    0.3608,
    0.2835,
    0.2187,
    0.1649,
    0.1212,
    0.0874,
    0.0636,
    0.04677,
    0.0329,
    0.0227,
    0.01584,
    0.01135916,
    0.008110916,
    0.005790346,
    0.004109457,
    0.002899327,
    0.00204919,
    0.001439971,
    0.0009999493,
    0.0006900786,
    0.0004760213,
    0.0003323011,
    0.0002348261,
    0.0001661505,
    0.000117413,
    8.307527e-05,
    5.870652e-05,
    4.150994e-05,
    2.935326e-05,
    2.067383e-05,
    1.455977e-05,
    1.025398e-05,
    7.221456e-06,
    5.085868e-06,
    3.581652e-06,
    2.522525e-06,
    1.776509e-06,
    1.251141e-06,
];

const CIE_Y: [f32; CIE_SAMPLES] = [
    3.917e-06, 6.965e-06, 1.239e-05, 2.202e-05, 3.9e-05, 6.4e-05, 0.00012, 0.000217, 0.000396, 0.00064, 0.00121,
    0.00218, 0.004, 0.0073, 0.0116, 0.01684, 0.023, 0.0298, 0.038, 0.048, 0.06, 0.0739, 0.09098, 0.1126, 0.13902,
    0.1693, 0.20802, 0.2586, 0.323, 0.4073, 0.503, 0.6082, 0.71, 0.7932, 0.862, 0.9148501, 0.954, 0.9803, 0.9949501,
    1.0, 0.995, 0.9786, 0.952, 0.9154, 0.87, 0.8163, 0.757, 0.6949, 0.631, 0.5668, 0.503, 0.4412, 0.381, 0.321, 0.265,
    0.217, 0.175, 0.1382, 0.107, 0.0816, 0.061, 0.04458, 0.032, 0.0232, 0.017, 0.01192, 0.00821, 0.005723, 0.004102,
    0.002929, 0.002091, 0.001484, 0.001047, 0.00074, 0.00052, 0.0003611, 0.0002492, 0.0001719, 0.00012, 8.48e-05,
    6e-05, 4.24e-05, 3e-05, 2.12e-05, 1.499e-05, 1.06e-05, 7.4657e-06, 5.2578e-06, 3.7029e-06, 2.6078e-06, 1.8366e-06,
    1.2934e-06, 9.1093e-07, 6.4153e-07, 4.5181e-07,
];

const CIE_Z: [f32; CIE_SAMPLES] = [
    0.0006061,
    0.001086,
    0.001946,
    0.003486,
    0.006450001,
    0.01054999,
    0.02005001,
    0.03621,
    0.06785001,
    0.1102,
    0.2074,
    0.3713,
    0.6456,
    1.0390501,
    1.3856,
    1.62296,
    1.74706,
    1.7826,
    1.77211,
    1.7441,
    1.6692,
    1.5281,
    1.28764,
    1.0419,
    0.8129501,
    0.6162,
    0.46518,
    0.3533,
    0.272,
    0.2123,
    0.1582,
    0.1117,
    0.07824999,
    0.05725001,
    0.04216,
    0.02984,
    0.0203,
    0.0134,
    0.008749999,
    0.005749999,
    0.0039,
    0.002749999,
    0.0021,
    0.0018,
    0.001650001,
    0.0014,
    0.0011,
    0.001,
    0.0008,
    0.0006,
    0.00034,
    0.00024,
    0.00019,
    1e-04,
    4.999999e-05,
    3e-05,
    2e-05,
    1e-05,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
    0.0,
];

const CIE_D65: [f32; CIE_SAMPLES] = [
    0.47110626, 0.49863625, 0.52616626, 0.51549125, 0.5048162, 0.5284158, 0.55201644, 0.69397265, 0.8359299, 0.880027,
    0.92412513, 0.9339526, 0.9437802, 0.9096904, 0.8756016, 0.9674353, 1.05927, 1.1205949, 1.1819298, 1.1859906,
    1.1900512, 1.1751418, 1.1602424, 1.1656061, 1.17097, 1.1350498, 1.0991297, 1.1018672, 1.1046146, 1.0967761,
    1.0889375, 1.073725, 1.0585124, 1.0731492, 1.0877961, 1.0712098, 1.0546235, 1.0528052, 1.0509971, 1.0305623,
    1.0101273, 0.99161273, 0.9730981, 0.9703394, 0.9675808, 0.9317092, 0.89583755, 0.9025074, 0.9091773, 0.9071206,
    0.905065, 0.8954668, 0.88586855, 0.86359423, 0.84132093, 0.8433947, 0.8454686, 0.82692057, 0.8083726, 0.8093211,
    0.8102696, 0.8206901, 0.8311106, 0.8109403, 0.7907702, 0.7475215, 0.70427394, 0.71380854, 0.72334313, 0.7371808,
    0.7510196, 0.68664926, 0.62227887, 0.6641062, 0.7059336, 0.7322039, 0.7584743, 0.70042026, 0.6423673, 0.5556246,
    0.46888295, 0.5718513, 0.6748196, 0.65753335, 0.64024705, 0.64489967, 0.6495523, 0.6250456, 0.6005399, 0.5626955,
    0.5248521, 0.5525376, 0.58022326, 0.59472764, 0.6092331,
];

/// Linear interpolation in a 5 nm table (zero outside 360–830 nm).
fn table(t: &[f32; CIE_SAMPLES], w: f32) -> f32 {
    if !(CIE_MIN..=CIE_MAX).contains(&w) {
        return 0.0;
    }
    let x = (w - CIE_MIN) * ((CIE_SAMPLES - 1) as f32 / (CIE_MAX - CIE_MIN));
    let i = (x as usize).min(CIE_SAMPLES - 2);
    let f = x - i as f32;
    t[i] * (1.0 - f) + t[i + 1] * f
}

/// The CIE 1931 colour-matching functions at wavelength `w` (nm).
pub fn cie1931_xyz(w: f32) -> Vec3 {
    Vec3::new(table(&CIE_X, w), table(&CIE_Y, w), table(&CIE_Z, w))
}

/// Whether a spectrum describes emitted light or a reflectance (Mitsuba converts them differently).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpectrumUse {
    /// A reflectance or transmittance: weighted by D65, clamped to [0, 1].
    Reflectance,
    /// An unbounded non-emissive quantity (an index of refraction): weighted by D65, clamped below at 0.
    Unbounded,
    /// Emitted radiance, intensity or irradiance: not weighted, clamped below at 0.
    Emission,
}

/// The linear sRGB colour of the spectrum sampled at `wavelengths` (nm, increasing) with `values`, linearly
/// interpolated between samples and zero outside them: Mitsuba's `spectrum_list_to_srgb`, a 1000-step
/// Riemann sum over 360–830 nm. Returns the colour and whether it had to be clamped into gamut.
pub fn spectrum_list_to_srgb(wavelengths: &[f32], values: &[f32], usage: SpectrumUse) -> (Vec3, bool) {
    let mut xyz = Vec3::ZERO;
    let (Some(&first), Some(&last)) = (wavelengths.first(), wavelengths.last()) else {
        return (Vec3::ZERO, false);
    };
    const STEPS: usize = 1000;
    for i in 0..STEPS {
        let w = CIE_MIN + (i as f32 / (STEPS - 1) as f32) * (CIE_MAX - CIE_MIN);
        if w < first || w > last {
            continue;
        }
        // The interval [w_k, w_k+1] holding w.
        let k = wavelengths.partition_point(|&x| x <= w).saturating_sub(1).min(wavelengths.len().saturating_sub(2));
        let v = if wavelengths.len() == 1 {
            values[0]
        } else {
            let (w0, w1, v0, v1) = (wavelengths[k], wavelengths[k + 1], values[k], values[k + 1]);
            ((w - w1) * v0 + (w0 - w) * v1) / (w0 - w1)
        };
        let d65 = if usage == SpectrumUse::Emission { 1.0 } else { table(&CIE_D65, w) };
        xyz += cie1931_xyz(w) * (v * d65);
    }
    xyz *= (CIE_MAX - CIE_MIN) * CIE_Y_NORMALIZATION / STEPS as f32;
    let rgb = xyz_to_srgb(xyz);
    match usage {
        SpectrumUse::Reflectance if rgb.min_element() < 0.0 || rgb.max_element() > 1.0 => {
            (rgb.clamp(Vec3::ZERO, Vec3::ONE), true)
        }
        SpectrumUse::Unbounded | SpectrumUse::Emission if rgb.min_element() < 0.0 => (rgb.max(Vec3::ZERO), true),
        _ => (rgb, false),
    }
}

/// The RGB of a uniform spectrum of value `v`: `v` for reflectances, `v · xyz_to_srgb(1, 1, 1)` for emitters.
pub fn uniform_spectrum(v: f32, usage: SpectrumUse) -> Vec3 {
    match usage {
        SpectrumUse::Emission => xyz_to_srgb(Vec3::ONE) * v,
        _ => Vec3::splat(v),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values printed by Mitsuba 3.9.1 (`mi.spectrum_list_to_srgb`, scalar_rgb).
    #[test]
    fn matches_mitsuba() {
        let (e, _) =
            spectrum_list_to_srgb(&[400.0, 500.0, 600.0, 700.0], &[0.0, 8.0, 15.6, 18.4], SpectrumUse::Emission);
        for (a, b) in e.to_array().iter().zip([20.7108, 10.8546, 2.77115]) {
            assert!((a - b).abs() < 1e-3 * b, "{e}");
        }
        let (r, _) = spectrum_list_to_srgb(&[400.0, 500.0, 600.0, 700.0], &[0.78; 4], SpectrumUse::Reflectance);
        for (a, b) in r.to_array().iter().zip([0.776368, 0.779809, 0.776029]) {
            assert!((a - b).abs() < 1e-4, "{r}");
        }
        let w = uniform_spectrum(1.0, SpectrumUse::Emission);
        for (a, b) in w.to_array().iter().zip([1.20479, 0.948291, 0.908916]) {
            assert!((a - b).abs() < 1e-4, "{w}");
        }
        let c = cie1931_xyz(502.3);
        assert!((c - Vec3::new(0.00375001, 0.361778, 0.244538)).abs().max_element() < 1e-5, "{c}");
    }
}
