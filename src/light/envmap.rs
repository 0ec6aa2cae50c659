//! `envmap`: radiance from a latitude–longitude image, in Mitsuba 3's convention: direction
//! `(sin φ sin θ, cos θ, −cos φ sin θ)` (local, +y up) at `u = φ / 2π`, `v = θ / π`; texels centred in φ
//! (periodic) and aligned with the poles in θ (row 0 at θ = 0, the last row at θ = π), bilinearly
//! interpolated. Directions are importance-sampled by a piecewise-constant density over the image, each cell
//! weighted by the largest luminance the bilinear lookup can reach in it times sin θ (conservative, so the
//! density is positive wherever there is light).

use super::{LightSample, PiecewiseConstant2D};
use crate::geometry::Vec3;
use glam::{Mat3, Mat4, Vec2};
use std::f32::consts::PI;

/// A prepared environment map.
#[derive(Clone, Debug)]
pub struct EnvMap {
    width: usize,
    height: usize,
    /// Linear RGB texels times the scale, row-major from θ = 0.
    texels: Vec<Vec3>,
    to_world: Mat3,
    to_local: Mat3,
    distribution: PiecewiseConstant2D,
    mean_luminance: f32,
}

fn luminance(c: Vec3) -> f32 {
    0.212671 * c.x + 0.715160 * c.y + 0.072169 * c.z
}

impl EnvMap {
    /// The map of `width × height` linear RGB `texels` (at least 1 × 2), times `scale`, rotated by
    /// `to_world`.
    pub fn new(width: usize, height: usize, texels: Vec<Vec3>, scale: f32, to_world: Mat4) -> Self {
        let texels: Vec<Vec3> = texels.into_iter().map(|t| t.max(Vec3::ZERO) * scale).collect();
        let height = height.max(1);
        let mut weights = vec![0f32; width * height];
        let mut lum_sum = 0f64;
        for y in 0..height {
            // Cell y spans θ in [y, y + 1) / height · π; the lookup reads rows around it.
            let theta = (y as f32 + 0.5) / height as f32 * PI;
            let rows = |v: f32| {
                let f = v * (height - 1) as f32;
                (f.floor().max(0.0) as usize, (f.ceil() as usize).min(height - 1))
            };
            let (r0, _) = rows(y as f32 / height as f32);
            let (_, r1) = rows((y + 1) as f32 / height as f32);
            for x in 0..width {
                let mut m = 0f32;
                for r in r0..=r1 {
                    for dx in [width - 1, 0, 1] {
                        m = m.max(luminance(texels[r * width + (x + dx) % width]));
                    }
                }
                weights[y * width + x] = m * theta.sin();
                lum_sum += f64::from(luminance(texels[y * width + x])) * f64::from(theta.sin());
            }
        }
        let rot = Mat3::from_mat4(to_world);
        let norm = (width * height) as f64 * 2.0 / PI as f64;
        Self {
            width,
            height,
            distribution: PiecewiseConstant2D::new(&weights, width, height),
            texels,
            to_world: rot,
            to_local: rot.inverse(),
            mean_luminance: (lum_sum / norm) as f32,
        }
    }

    /// Mean luminance over the sphere of directions.
    pub fn mean_luminance(&self) -> f32 {
        self.mean_luminance
    }

    fn texel(&self, x: usize, y: usize) -> Vec3 {
        self.texels[y * self.width + x]
    }

    /// The bilinear lookup at `(u, v)`.
    fn lookup(&self, u: f32, v: f32) -> Vec3 {
        let u = u - u.floor();
        let v = v.clamp(0.0, 1.0);
        let fx = u * self.width as f32 - 0.5;
        let fy = v * (self.height - 1) as f32;
        let (x0, y0) = (fx.floor(), fy.floor());
        let (tx, ty) = (fx - x0, fy - y0);
        let w = self.width as i64;
        let xa = (x0 as i64).rem_euclid(w) as usize;
        let xb = (x0 as i64 + 1).rem_euclid(w) as usize;
        let ya = (y0 as usize).min(self.height - 1);
        let yb = (ya + 1).min(self.height - 1);
        let top = self.texel(xa, ya) * (1.0 - tx) + self.texel(xb, ya) * tx;
        let bottom = self.texel(xa, yb) * (1.0 - tx) + self.texel(xb, yb) * tx;
        top * (1.0 - ty) + bottom * ty
    }

    fn to_uv(local: Vec3) -> Vec2 {
        let u = local.x.atan2(-local.z) * (0.5 / PI);
        let v = local.y.clamp(-1.0, 1.0).acos() / PI;
        Vec2::new(u - u.floor(), v)
    }

    fn from_uv(uv: Vec2) -> (Vec3, f32) {
        let (st, ct) = (uv.y * PI).sin_cos();
        let (sp, cp) = (uv.x * 2.0 * PI).sin_cos();
        (Vec3::new(sp * st, ct, -cp * st), st)
    }

    /// Radiance arriving from world direction `dir` (pointing away from the scene).
    #[inline]
    pub fn eval(&self, dir: Vec3) -> Vec3 {
        let local: Vec3 = (self.to_local * glam::Vec3::from(dir)).into();
        let uv = Self::to_uv(local.normalize_or(Vec3::Y));
        self.lookup(uv.x, uv.y)
    }

    /// Solid-angle density of direction `dir` under [`EnvMap::sample`].
    #[inline]
    pub fn pdf(&self, dir: Vec3) -> f32 {
        let local: Vec3 = (self.to_local * glam::Vec3::from(dir)).into();
        let local = local.normalize_or(Vec3::Y);
        let sin_t = (local.x * local.x + local.z * local.z).sqrt();
        if sin_t <= 0.0 {
            return 0.0;
        }
        self.distribution.pdf(Self::to_uv(local)) / (2.0 * PI * PI * sin_t)
    }

    /// A direction drawn in proportion to the map's luminance.
    #[inline]
    pub fn sample(&self, u: Vec2) -> Option<LightSample> {
        let (uv, p) = self.distribution.sample(u);
        let (local, sin_t) = Self::from_uv(uv);
        if p <= 0.0 || sin_t <= 0.0 {
            return None;
        }
        let pdf = p / (2.0 * PI * PI * sin_t);
        let wi: Vec3 = (self.to_world * glam::Vec3::from(local)).normalize().into();
        let value = self.lookup(uv.x, uv.y);
        Some(LightSample { wi, point: None, normal: Vec3::ZERO, weight: value / pdf, pdf, delta: false })
    }
}
