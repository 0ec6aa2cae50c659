//! Light leaving the lights, for tracing paths from them (the particle tracer): a ray drawn from each light's
//! emission, position and direction together (Mitsuba 3's `sample_ray`), and a point drawn on an area light or
//! a direction towards an infinitely distant one, to be joined to the camera directly (Mitsuba's
//! `sample_visible_emitters`). Each is weighted by the emitted flux over its density (Veach 1997, §8.1), so that
//! the mean of a weight is the light's power.

use super::{Light, LightSet, coordinate_system, square_to_uniform_cone, square_to_uniform_sphere};
use crate::bsdf::{square_to_cosine_hemisphere, square_to_uniform_disk_concentric};
use crate::geometry::{Vec3, offset_ray_origin};
use crate::scene::Texture;
use crate::texture::{MeshPoint, TexPoint};
use glam::Vec2;
use std::f32::consts::PI;

/// A ray leaving a light: where and which way, and the flux it carries over its density.
#[derive(Clone, Copy, Debug)]
pub struct EmissionSample {
    /// Origin, moved off the light's surface to the side the ray leaves.
    pub origin: Vec3,
    /// Unit direction.
    pub dir: Vec3,
    /// Flux over the density of the ray (position and direction), including the choice of the light.
    pub weight: Vec3,
}

/// A point on a light (or a direction towards one infinitely far) to be joined to the camera directly.
#[derive(Clone, Copy, Debug)]
pub enum VisibleEmitter {
    /// A point on an area light: the radiance it emits on the side of `normal`, over the density of the point
    /// (area measure) and of the choice of the light.
    Surface {
        /// The point.
        point: Vec3,
        /// The light's normal there (the emitting side).
        normal: Vec3,
        /// Radiance over the densities.
        weight: Vec3,
    },
    /// A direction from the camera towards an infinitely distant light: the radiance arriving along it over
    /// its density (solid angle) and the light's choice.
    Distant {
        /// Unit direction, pointing away from the scene.
        dir: Vec3,
        /// Radiance over the densities.
        weight: Vec3,
    },
}

/// An origin on a light's surface at `q` with outward normal `n`, moved off it (as a shadow ray's target is).
#[inline]
pub(crate) fn off_surface(q: Vec3, n: Vec3) -> Vec3 {
    let err = 8.0 * f32::EPSILON * q.abs().max_element();
    offset_ray_origin(q + n * err, n)
}

/// `local` (z along `n`) in the world.
#[inline]
fn around(n: Vec3, local: Vec3) -> Vec3 {
    let (s, t) = coordinate_system(n);
    (s * local.x + t * local.y + n * local.z).normalize()
}

impl LightSet {
    /// A ray leaving one of the lights: `u_light` chooses the light (by [`LightSet::choice`]), `u_pos` the
    /// position and `u_dir` the direction. `None` when the light drawn sends nothing that way.
    pub fn sample_emission(
        &self,
        u_light: f32,
        u_pos: Vec2,
        u_dir: Vec2,
        textures: &[Texture],
    ) -> Option<EmissionSample> {
        if self.lights.is_empty() {
            return None;
        }
        let (i, pmf, _) = self.choice.sample(u_light);
        let mut s = self.lights[i].sample_emission(u_pos, u_dir, textures, self.world)?;
        s.weight /= pmf;
        (s.weight.max_element() > 0.0 && s.weight.is_finite()).then_some(s)
    }

    /// A point on an area light, or a direction from `eye` towards an infinitely distant light, for joining to
    /// the camera: `u_light` chooses the light, `u` the point. `None` for point-like and directional lights
    /// (the camera cannot see them), as in Mitsuba.
    pub fn sample_visible(&self, u_light: f32, u: Vec2, eye: Vec3, textures: &[Texture]) -> Option<VisibleEmitter> {
        if self.lights.is_empty() {
            return None;
        }
        let (i, pmf, _) = self.choice.sample(u_light);
        let scale = 1.0 / pmf;
        match &self.lights[i] {
            Light::Point { .. } | Light::Spot(_) | Light::Projector(_) | Light::Directional { .. } => None,
            Light::Constant { .. } | Light::Envmap(_) => {
                let ls = self.lights[i].sample(eye, u, textures)?;
                Some(VisibleEmitter::Distant { dir: ls.wi, weight: ls.weight * scale })
            }
            Light::Sphere { center, radius, radiance, texture } => {
                let n = square_to_uniform_sphere(u);
                let area = 4.0 * PI * radius * radius;
                let radiance = super::sphere_radiance(*radiance, texture, n, textures);
                Some(VisibleEmitter::Surface {
                    point: *center + n * *radius,
                    normal: n,
                    weight: radiance * area * scale,
                })
            }
            Light::Mesh(m) => {
                let (q, n, at) = m.sample_point(u);
                let radiance = m.radiance_at(at, textures);
                Some(VisibleEmitter::Surface { point: q, normal: n, weight: radiance * m.area * scale })
            }
        }
    }
}

impl Light {
    /// [`LightSet::sample_emission`] for this light; `world` is the scene's bounding sphere (centre and
    /// radius), which the infinitely distant lights send their light through.
    fn sample_emission(
        &self,
        u_pos: Vec2,
        u_dir: Vec2,
        textures: &[Texture],
        (centre, radius): (Vec3, f32),
    ) -> Option<EmissionSample> {
        let (origin, dir, weight) = match self {
            Light::Point { position, intensity } => (*position, square_to_uniform_sphere(u_dir), *intensity * 4.0 * PI),
            Light::Spot(s) => {
                let local = square_to_uniform_cone(u_dir, s.cos_cutoff);
                let pdf = 1.0 / (2.0 * PI * (1.0 - s.cos_cutoff));
                let mut value = s.intensity * (s.falloff(local) / pdf);
                if let Some(t) = s.texture.and_then(|t| textures.get(t as usize)) {
                    value *= t.eval_rgb(s.uv(local).into());
                }
                let dir: Vec3 = (s.to_world * glam::Vec3::from(local)).normalize().into();
                (s.position, dir, value)
            }
            Light::Projector(p) => {
                let (dir, value) = p.sample_emission(u_dir, textures)?;
                (p.position, dir, value)
            }
            Light::Directional { direction, irradiance } => {
                // Through a disk as wide as the scene, from behind it.
                let disk = square_to_uniform_disk_concentric(u_pos) * radius;
                let (s, t) = coordinate_system(*direction);
                let origin = centre + s * disk.x + t * disk.y - *direction * radius;
                (origin, *direction, *irradiance * (PI * radius * radius))
            }
            Light::Constant { radiance } => {
                // From a point of the bounding sphere, inwards by the cosine.
                let v = square_to_uniform_sphere(u_pos);
                let dir = around(-v, square_to_cosine_hemisphere(u_dir));
                (centre + v * radius, dir, *radiance * (4.0 * PI * radius * radius * PI))
            }
            Light::Envmap(e) => {
                // A direction by the map, then a point of the disk across the scene facing it.
                let ls = e.sample(u_dir)?;
                let disk = square_to_uniform_disk_concentric(u_pos) * radius;
                let (s, t) = coordinate_system(ls.wi);
                let origin = centre + ls.wi * radius + s * disk.x + t * disk.y;
                (origin, -ls.wi, ls.weight * (PI * radius * radius))
            }
            Light::Sphere { center, radius: r, radiance, texture } => {
                let n = square_to_uniform_sphere(u_pos);
                let q = *center + n * *r;
                let dir = around(n, square_to_cosine_hemisphere(u_dir));
                let radiance = super::sphere_radiance(*radiance, texture, n, textures);
                (off_surface(q, n), dir, radiance * (PI * 4.0 * PI * r * r))
            }
            Light::Mesh(m) => {
                let (q, n, at) = m.sample_point(u_pos);
                let radiance = m.radiance_at(at, textures);
                let dir = around(n, square_to_cosine_hemisphere(u_dir));
                (off_surface(q, n), dir, radiance * (PI * m.area))
            }
        };
        (weight.max_element() > 0.0).then_some(EmissionSample { origin, dir, weight })
    }
}

impl super::MeshLight {
    /// A point drawn uniformly by area (Mitsuba's `square_to_uniform_triangle` on a triangle chosen by area),
    /// its normal (interpolated where the mesh has normals) and where it lies on the mesh (for
    /// [`MeshLight::radiance_at`](super::MeshLight::radiance_at)).
    #[inline]
    pub(super) fn sample_point(&self, u: Vec2) -> (Vec3, Vec3, MeshPoint) {
        let (i, _, uy) = self.by_area.sample(u.y);
        let t = &self.triangles[i];
        let s = (1.0 - u.x).max(0.0).sqrt();
        let (b1, b2) = (1.0 - s, s * uy);
        let q = t.v[0] + (t.v[1] - t.v[0]) * b1 + (t.v[2] - t.v[0]) * b2;
        let n = match &self.normals[i] {
            Some(ns) => (ns[0] * (1.0 - b1 - b2) + ns[1] * b1 + ns[2] * b2).normalize_or(self.face_normals[i]),
            None => self.face_normals[i],
        };
        let mesh = self.texture.as_ref().map_or(0, |e| e.mesh);
        (q, n, MeshPoint { mesh, face: i as u32, bary: Vec2::new(b1, b2) })
    }

    /// The radiance emitted at `at` (a point of [`MeshLight::sample_point`](super::MeshLight::sample_point)).
    #[inline]
    pub(super) fn radiance_at(&self, at: MeshPoint, textures: &[Texture]) -> Vec3 {
        let Some(e) = &self.texture else { return self.radiance };
        let (b1, b2) = (at.bary.x, at.bary.y);
        let uv = match e.uvs[at.face as usize] {
            Some([ta, tb, tc]) => ta * (1.0 - b1 - b2) + tb * b1 + tc * b2,
            None => at.bary,
        };
        self.radiance * textures.get(e.texture as usize).map_or(Vec3::ONE, |t| t.eval_rgb(TexPoint { uv, on: at }))
    }
}
