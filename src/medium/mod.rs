//! Participating media prepared for rendering: Mitsuba 3's `homogeneous` medium (free-flight distances
//! sampled on one colour channel, transmittance in closed form), its `heterogeneous` medium (delta tracking
//! against a constant majorant, ratio tracking for transmittance: Novák et al., "Monte Carlo methods for
//! volumetric light transport simulation", 2018), and the phase functions.

mod grid;

pub use grid::VolumeGrid;

use crate::geometry::{Ray, Vec3};
use crate::light::coordinate_system;
use crate::scene::{HeterogeneousDesc, MediumDesc, PhaseDesc};
use std::sync::Arc;

use std::f32::consts::PI;

/// A medium.
#[derive(Clone, Debug)]
pub struct Medium {
    /// Extinction coefficient per channel (homogeneous).
    pub sigma_t: Vec3,
    /// Scattering coefficient per channel, `sigma_t · albedo` (homogeneous).
    pub sigma_s: Vec3,
    /// The phase function.
    pub phase: Phase,
    /// Whether scattering events sample emitters.
    pub sample_emitters: bool,
    /// A heterogeneous medium's coefficients, and the majorant of its extinction (grey: Mitsuba's
    /// `scale · max(sigma_t)` over every channel).
    pub heterogeneous: Option<(Arc<HeterogeneousDesc>, f32)>,
    /// Where a heterogeneous medium is: the world-space axis-aligned box around its extinction volume's unit
    /// cube (Mitsuba's `Volume::bbox`; inside the box and outside the cube a grid reads its edge values).
    bounds: (Vec3, Vec3),
}

impl Medium {
    /// The medium a scene describes.
    pub fn new(d: &MediumDesc) -> Self {
        let phase = match d.phase {
            PhaseDesc::Isotropic => Phase::Isotropic,
            PhaseDesc::HenyeyGreenstein { g } => Phase::HenyeyGreenstein(g),
        };
        let heterogeneous = d.heterogeneous.as_ref().map(|h| (h.clone(), h.scale * h.sigma_t.max()));
        let bounds = d.heterogeneous.as_ref().map_or((Vec3::ZERO, Vec3::ZERO), |h| {
            if h.everywhere {
                return (Vec3::splat(f32::NEG_INFINITY), Vec3::splat(f32::INFINITY));
            }
            let to_world = h.sigma_t.to_local.inverse();
            (0..8).fold((Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)), |(lo, hi), k| {
                let corner = glam::Vec3::new((k & 1) as f32, (k >> 1 & 1) as f32, (k >> 2 & 1) as f32);
                let p: Vec3 = to_world.transform_point3(corner).into();
                (lo.min(p), hi.max(p))
            })
        });
        Medium {
            sigma_t: d.sigma_t,
            sigma_s: d.sigma_t * d.albedo,
            phase,
            sample_emitters: d.sample_emitters,
            heterogeneous,
            bounds,
        }
    }

    /// A heterogeneous medium's extinction and scattering coefficients at `p`.
    #[inline]
    pub fn coefficients(h: &HeterogeneousDesc, p: Vec3) -> (Vec3, Vec3) {
        let sigma_t = h.sigma_t.eval(p) * h.scale;
        (sigma_t, sigma_t * h.albedo.eval(p))
    }

    /// The part `[t0, t1]` of `ray` (its parameter, from 0) inside a heterogeneous medium's bounds, if any.
    pub fn range(&self, ray: &Ray) -> Option<(f32, f32)> {
        let (lo, hi) = self.bounds;
        let (mut t0, mut t1) = (0.0f32, f32::INFINITY);
        for a in 0..3 {
            let (o, d) = (ray.origin[a], ray.dir[a]);
            if d == 0.0 {
                // Parallel to the slab: inside it or not at all.
                if o < lo[a] || o > hi[a] {
                    return None;
                }
                continue;
            }
            let (near, far) = ((lo[a] - o) / d, (hi[a] - o) / d);
            let (near, far) = if near <= far { (near, far) } else { (far, near) };
            t0 = t0.max(near);
            t1 = t1.min(far);
        }
        (t0 <= t1).then_some((t0, t1))
    }

    /// The fraction of light that crosses a distance `t` (`+∞` allowed) without a collision, per channel.
    #[inline]
    pub fn transmittance(&self, t: f32) -> Vec3 {
        // exp(−σ · ∞) is 0 for σ > 0 and 1 for σ = 0 (where the product would be NaN).
        let f = |s: f32| if s == 0.0 { 1.0 } else { (-s * t).exp() };
        Vec3::new(f(self.sigma_t.x), f(self.sigma_t.y), f(self.sigma_t.z))
    }

    /// A free-flight distance drawn from `u` with the extinction of `channel` (`+∞` where it is zero):
    /// `−ln(1 − u) / σ`, density `σ · exp(−σ t)` (Mitsuba's `HomogeneousMedium` through `sample_interaction`).
    #[inline]
    pub fn sample_distance(&self, u: f32, channel: usize) -> f32 {
        let s = self.sigma_t[channel];
        if s > 0.0 { -(1.0 - u).ln() / s } else { f32::INFINITY }
    }
}

/// A phase function: the density of scattering from travel direction `d` into direction `wo`.
#[derive(Clone, Copy, Debug)]
pub enum Phase {
    /// `1 / 4π`.
    Isotropic,
    /// Henyey and Greenstein's ("Diffuse radiation in the galaxy", 1941), mean cosine `g`.
    HenyeyGreenstein(f32),
}

impl Phase {
    /// The value, which is also the density of [`Phase::sample`], of scattering from travel direction `d`
    /// into `wo` (both unit).
    #[inline]
    pub fn eval(&self, d: Vec3, wo: Vec3) -> f32 {
        match *self {
            Phase::Isotropic => 0.25 / PI,
            Phase::HenyeyGreenstein(g) => {
                let denom = 1.0 + g * g - 2.0 * g * d.dot(wo);
                0.25 / PI * (1.0 - g * g) / (denom * denom.max(0.0).sqrt())
            }
        }
    }

    /// A direction drawn from `u` in proportion to [`Phase::eval`] (so the weight is 1), with its density.
    #[inline]
    pub fn sample(&self, d: Vec3, u: glam::Vec2) -> (Vec3, f32) {
        let cos_t = match *self {
            Phase::Isotropic => 1.0 - 2.0 * u.x,
            Phase::HenyeyGreenstein(g) if g.abs() < 1e-3 => 1.0 - 2.0 * u.x,
            // The inverse of the cumulative distribution of the cosine with the travel direction.
            Phase::HenyeyGreenstein(g) => {
                let s = (1.0 - g * g) / (1.0 - g + 2.0 * g * u.x);
                ((1.0 + g * g - s * s) / (2.0 * g)).clamp(-1.0, 1.0)
            }
        };
        let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
        let (s, c) = (2.0 * PI * u.y).sin_cos();
        let (t1, t2) = coordinate_system(d);
        let wo = (t1 * (c * sin_t) + t2 * (s * sin_t) + d * cos_t).normalize_or(d);
        (wo, self.eval(d, wo))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The phase functions integrate to one over the sphere, and their samples have the mean cosine `g`.
    #[test]
    fn phase_functions_are_normalised_and_sampled_by_their_density() {
        let d = Vec3::new(0.3, -0.5, 0.8).normalize();
        for (phase, g) in
            [(Phase::Isotropic, 0.0), (Phase::HenyeyGreenstein(0.6), 0.6), (Phase::HenyeyGreenstein(-0.4), -0.4)]
        {
            // Integral by a stratified grid over (cos θ, φ) around d.
            let (n, mut sum) = (400, 0.0f64);
            let (t1, t2) = coordinate_system(d);
            for i in 0..n {
                for j in 0..n {
                    let cos_t = -1.0 + 2.0 * (i as f32 + 0.5) / n as f32;
                    let phi = 2.0 * PI * (j as f32 + 0.5) / n as f32;
                    let sin_t = (1.0 - cos_t * cos_t).sqrt();
                    let wo = t1 * (phi.cos() * sin_t) + t2 * (phi.sin() * sin_t) + d * cos_t;
                    sum += f64::from(phase.eval(d, wo)) * (4.0 * f64::from(PI)) / f64::from(n * n);
                }
            }
            assert!((sum - 1.0).abs() < 2e-3, "{phase:?}: integral {sum}");
            let (m, mut mean) = (200_000, 0.0f64);
            let mut state = 12345u64;
            let mut next = || {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (state >> 40) as f32 / (1u64 << 24) as f32
            };
            for _ in 0..m {
                let (wo, pdf) = phase.sample(d, glam::Vec2::new(next(), next()));
                assert!((pdf - phase.eval(d, wo)).abs() <= 1e-4 * pdf && (wo.length() - 1.0).abs() < 1e-4);
                mean += f64::from(wo.dot(d));
            }
            assert!((mean / m as f64 - g).abs() < 0.01, "{phase:?}: mean cosine {}", mean / m as f64);
        }
    }

    #[test]
    fn transmittance_and_free_flights() {
        let m = Medium::new(&MediumDesc {
            sigma_t: Vec3::new(2.0, 0.0, 0.5),
            albedo: Vec3::splat(0.5),
            phase: PhaseDesc::Isotropic,
            sample_emitters: true,
            heterogeneous: None,
        });
        assert_eq!(m.transmittance(f32::INFINITY), Vec3::new(0.0, 1.0, 0.0));
        assert!((m.transmittance(1.0) - Vec3::new((-2f32).exp(), 1.0, (-0.5f32).exp())).abs().max_element() < 1e-6);
        assert_eq!(m.sample_distance(0.5, 1), f32::INFINITY);
        assert!((m.sample_distance(1.0 - (-1f32).exp(), 0) - 0.5).abs() < 1e-5);
    }
}
