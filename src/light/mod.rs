//! Light sources prepared for sampling, in Mitsuba 3's terms: point, spot, projector, directional, constant and
//! environment emitters, and area emitters on spheres (sampled by solid angle) and triangle meshes (sampled by
//! area with a per-mesh distribution).
//!
//! Choosing a light: the lights with a position are chosen among themselves in proportion to their power
//! (pbrt-v4's `PowerLightSampler`), mixed half and half with the uniform choice (defensive importance sampling,
//! Hesterberg 1995), so that no light gets less than half the samples Mitsuba's uniform choice gives it; the
//! lights without one (constant, envmap, directional), whose "power" over a scene-sized sphere says nothing
//! about what they give one point, each take the share one more light would have, `1 / (infinite + 1)`, as
//! pbrt-v4's `BVHLightSampler` treats them. The choice changes the noise, not the expected image; the uniform
//! half is there because power alone starves dim lights that light much of an image, whose regions then have
//! more variance than Mitsuba's references, and fail its z-test (docs/scene-files.md, "What loads").

pub mod distribution;
mod emission;
mod envmap;
mod projector;

pub use distribution::{Discrete, PiecewiseConstant2D};
pub(crate) use emission::off_surface;
pub use emission::{EmissionSample, VisibleEmitter};
pub use envmap::EnvMap;
pub use projector::Projector;

use crate::geometry::{Triangle, Vec3};
use crate::scene::{EmitterDesc, Scene, Texture};
use glam::{Mat3, Vec2};
use std::f32::consts::{FRAC_1_PI, PI};

/// The uniform part of the choice among lights with a position (see the module documentation).
const UNIFORM_SHARE: f64 = 0.5;

/// Index of "no light" in the per-primitive light tables.
pub const NO_LIGHT: u32 = u32::MAX;

/// A direction towards a light, drawn for next-event estimation.
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    /// Unit direction from the shading point to the light.
    pub wi: Vec3,
    /// The point sampled on the light (for a shadow ray); infinitely far lights have none.
    pub point: Option<Vec3>,
    /// The light's surface normal at `point` (zero for point-like lights).
    pub normal: Vec3,
    /// Radiance (or intensity over distance squared) arriving, divided by `pdf`.
    pub weight: Vec3,
    /// Solid-angle density of `wi`, including the choice of this light; for delta lights, the choice alone.
    pub pdf: f32,
    /// True when the light is a point or a direction (no density: BSDF sampling cannot find it).
    pub delta: bool,
}

/// One light.
#[derive(Clone, Debug)]
pub enum Light {
    /// `point`: intensity `I` (W/sr) at a position.
    Point {
        /// Position.
        position: Vec3,
        /// Radiant intensity.
        intensity: Vec3,
    },
    /// `spot`: a point light limited to a cone.
    Spot(Spot),
    /// `projector`: a point light projecting an image.
    Projector(Box<Projector>),
    /// `directional`: irradiance from one direction.
    Directional {
        /// Direction the light travels.
        direction: Vec3,
        /// Irradiance on a surface facing it.
        irradiance: Vec3,
    },
    /// `constant`: uniform radiance from every direction.
    Constant {
        /// Radiance.
        radiance: Vec3,
    },
    /// `envmap`: radiance from a latitude–longitude image.
    Envmap(Box<EnvMap>),
    /// An emitting sphere, sampled by the cone it subtends.
    Sphere {
        /// Centre.
        center: Vec3,
        /// Radius.
        radius: f32,
        /// Emitted radiance (outward side).
        radiance: Vec3,
        /// The texture multiplying the radiance, if any.
        texture: Option<SphereTexture>,
    },
    /// An emitting triangle mesh, sampled by area.
    Mesh(MeshLight),
}

/// A spot light (Mitsuba's `spot`).
#[derive(Clone, Debug)]
pub struct Spot {
    /// Position.
    pub position: Vec3,
    /// World-to-light rotation (the light looks along its local +z).
    pub to_local: Mat3,
    /// Light-to-world, its inverse.
    pub to_world: Mat3,
    /// Intensity on the axis.
    pub intensity: Vec3,
    cos_cutoff: f32,
    cos_beam: f32,
    cutoff: f32,
    inv_transition: f32,
    uv_factor: f32,
    /// The projected texture.
    pub texture: Option<u32>,
}

/// An emitting mesh: its triangles (world space) with their normals, chosen by area.
#[derive(Clone, Debug)]
pub struct MeshLight {
    /// The triangles.
    pub triangles: Vec<Triangle>,
    /// Per triangle, the vertex normals to interpolate, or `None` for the face normal.
    pub normals: Vec<Option<[Vec3; 3]>>,
    /// Per triangle, the face normal.
    pub face_normals: Vec<Vec3>,
    /// Choice of a triangle, by area.
    pub by_area: Discrete,
    /// Total area.
    pub area: f32,
    /// Emitted radiance.
    pub radiance: Vec3,
    /// The texture multiplying the radiance, if any.
    pub texture: Option<EmissionTexture>,
}

/// The texture of a textured emitting sphere, read at the sphere's texture coordinates.
#[derive(Clone, Copy, Debug)]
pub struct SphereTexture {
    /// Index into the scene's textures.
    pub texture: u32,
    /// The sphere's local frame ([`crate::scene::SphereObject::to_local`]), in which its coordinates are defined.
    pub to_local: Mat3,
    /// The texture's mean (grey), which scales the light's power when lights are chosen.
    pub mean: f32,
}

/// The radiance an emitting sphere of radiance `radiance` and texture `texture` sends out at the point of
/// outward unit normal `n`.
#[inline]
fn sphere_radiance(radiance: Vec3, texture: &Option<SphereTexture>, n: Vec3, textures: &[Texture]) -> Vec3 {
    match texture {
        Some(t) => {
            let l: Vec3 = (t.to_local * glam::Vec3::from(n)).normalize_or(glam::Vec3::Z).into();
            let uv = crate::scene::sphere_uv(l);
            let on = crate::texture::MeshPoint::NONE;
            radiance
                * textures
                    .get(t.texture as usize)
                    .map_or(Vec3::ONE, |x| x.eval_rgb(crate::texture::TexPoint { uv, on }))
        }
        None => radiance,
    }
}

/// The texture of a textured area light, at the points its light samples land on.
#[derive(Clone, Debug)]
pub struct EmissionTexture {
    /// Index into the scene's textures.
    pub texture: u32,
    /// Per triangle, its vertices' texture coordinates (`None`: the barycentric coordinates stand in, as in
    /// the surface interaction).
    pub uvs: Vec<Option<[Vec2; 3]>>,
    /// The texture's mean (grey), which scales the light's power when lights are chosen.
    pub mean: f32,
    /// The mesh's index in the scene, for a texture of its attributes.
    pub mesh: u32,
}

fn luminance(c: Vec3) -> f32 {
    0.212671 * c.x + 0.715160 * c.y + 0.072169 * c.z
}

/// Uniform direction in a cone of half-angle `acos(cos_max)` around +z.
#[inline]
fn square_to_uniform_cone(u: Vec2, cos_max: f32) -> Vec3 {
    let cos_t = 1.0 - u.x * (1.0 - cos_max);
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    let (s, c) = (2.0 * PI * u.y).sin_cos();
    Vec3::new(c * sin_t, s * sin_t, cos_t)
}

/// Uniform direction on the sphere.
#[inline]
pub fn square_to_uniform_sphere(u: Vec2) -> Vec3 {
    let z = 1.0 - 2.0 * u.y;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let (s, c) = (2.0 * PI * u.x).sin_cos();
    Vec3::new(r * c, r * s, z)
}

/// Orthonormal frame with `n` as its third axis (Duff et al., "Building an Orthonormal Basis, Revisited",
/// JCGT 2017), as Mitsuba's `coordinate_system`.
#[inline]
pub fn coordinate_system(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x), Vec3::new(b, sign + n.y * n.y * a, -n.y))
}

impl Spot {
    /// Mitsuba's fall-off: full within the beam width, linear in angle to zero at the cutoff.
    #[inline]
    fn falloff(&self, local: Vec3) -> f32 {
        let cos_t = local.z;
        if cos_t <= self.cos_cutoff {
            0.0
        } else if cos_t >= self.cos_beam {
            1.0
        } else {
            (self.cutoff - cos_t.clamp(-1.0, 1.0).acos()) * self.inv_transition
        }
    }

    /// Mitsuba's projection of a local direction onto the spot's texture.
    #[inline]
    fn uv(&self, local: Vec3) -> Vec2 {
        Vec2::new(0.5 + 0.5 * local.x / (local.z * self.uv_factor), 0.5 + 0.5 * local.y / (local.z * self.uv_factor))
    }
}

/// All lights of a scene, with the distribution that chooses among them.
#[derive(Clone, Debug, Default)]
pub struct LightSet {
    /// The lights.
    pub lights: Vec<Light>,
    /// Choice of a light: by power and uniformly, half and half (see the module documentation).
    pub choice: Discrete,
    /// The infinitely distant lights (constant, envmap), seen by rays that escape.
    pub environment: Vec<u32>,
    /// The scene's bounding sphere (centre, radius), through which the infinitely distant lights send the
    /// rays of [`LightSet::sample_emission`].
    pub world: (Vec3, f32),
}

impl LightSet {
    /// The lights of `scene`: its emitters and its emitting shapes. Returns the set and, for each sphere and
    /// each mesh of the scene, the index of its light (or [`NO_LIGHT`]).
    pub fn new(scene: &Scene) -> (Self, Vec<u32>, Vec<u32>) {
        let mut lights = Vec::new();
        let mut sphere_lights = vec![NO_LIGHT; scene.spheres.len()];
        let mut mesh_lights = vec![NO_LIGHT; scene.meshes.len()];
        for (i, s) in scene.spheres.iter().enumerate() {
            let material = &scene.materials[s.material as usize];
            if let Some(radiance) = material.emission.filter(|l| l.max_element() > 0.0) {
                sphere_lights[i] = lights.len() as u32;
                let texture = material.emission_texture.map(|t| SphereTexture {
                    texture: t,
                    to_local: s.to_local,
                    mean: scene.textures.get(t as usize).map_or(1.0, Texture::mean),
                });
                lights.push(Light::Sphere { center: s.sphere.center, radius: s.sphere.radius, radiance, texture });
            }
        }
        for (i, m) in scene.meshes.iter().enumerate() {
            let Some(radiance) = scene.materials[m.material as usize].emission.filter(|l| l.max_element() > 0.0) else {
                continue;
            };
            let triangles: Vec<Triangle> = (0..m.mesh.indices.len()).map(|f| m.mesh.triangle(f)).collect();
            let areas: Vec<f32> =
                triangles.iter().map(|t| 0.5 * (t.v[1] - t.v[0]).cross(t.v[2] - t.v[0]).length()).collect();
            let area: f32 = areas.iter().map(|&a| f64::from(a)).sum::<f64>() as f32;
            if area.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
                continue;
            }
            let normals = m
                .mesh
                .indices
                .iter()
                .map(|&[a, b, c]| m.mesh.normals.as_ref().map(|n| [n[a as usize], n[b as usize], n[c as usize]]))
                .collect();
            mesh_lights[i] = lights.len() as u32;
            let face_normals = triangles.iter().map(|t| t.normal()).collect();
            let texture = scene.materials[m.material as usize].emission_texture.map(|t| {
                let uvs =
                    m.mesh.indices.iter().map(|&[a, b, c]| {
                        m.mesh.uvs.as_ref().map(|uv| [uv[a as usize], uv[b as usize], uv[c as usize]])
                    });
                let mean = scene.textures.get(t as usize).map_or(1.0, Texture::mean);
                EmissionTexture { texture: t, uvs: uvs.collect(), mean, mesh: i as u32 }
            });
            lights.push(Light::Mesh(MeshLight {
                triangles,
                normals,
                face_normals,
                by_area: Discrete::new(&areas),
                area,
                radiance,
                texture,
            }));
        }
        let bounds = scene.bounds();
        let radius = if bounds.is_empty() { 1.0 } else { (bounds.extent().length() * 0.5).max(1e-3) };
        let mut environment = Vec::new();
        for e in &scene.emitters {
            let light = match e {
                EmitterDesc::Point { position, intensity } => {
                    Light::Point { position: *position, intensity: *intensity }
                }
                EmitterDesc::Spot { to_world, intensity, cutoff_angle, beam_width, texture } => {
                    let (cutoff, beam) = (cutoff_angle.to_radians(), beam_width.to_radians());
                    let rot = Mat3::from_mat4(*to_world);
                    Light::Spot(Spot {
                        position: to_world.transform_point3(glam::Vec3::ZERO).into(),
                        to_local: rot.inverse(),
                        to_world: rot,
                        intensity: *intensity,
                        cos_cutoff: cutoff.cos(),
                        cos_beam: beam.cos(),
                        cutoff,
                        inv_transition: 1.0 / (cutoff - beam),
                        uv_factor: cutoff.tan(),
                        texture: *texture,
                    })
                }
                EmitterDesc::Directional { direction, irradiance } => {
                    Light::Directional { direction: *direction, irradiance: *irradiance }
                }
                EmitterDesc::Projector { .. } => {
                    let Some(p) = Projector::new(e, &scene.textures) else { continue };
                    Light::Projector(Box::new(p))
                }
                EmitterDesc::Constant { radiance } => {
                    environment.push(lights.len() as u32);
                    Light::Constant { radiance: *radiance }
                }
                EmitterDesc::Envmap { texture, scale, to_world } => {
                    let Some(Texture::Bitmap(b)) = scene.textures.get(*texture as usize) else { continue };
                    let d = b.data();
                    let (w, h) = (d.width(), d.height());
                    let texels = (0..h).flat_map(|y| (0..w).map(move |x| (x, y))).map(|(x, y)| d.texel(x, y)).collect();
                    environment.push(lights.len() as u32);
                    Light::Envmap(Box::new(EnvMap::new(w, h, texels, *scale, *to_world)))
                }
            };
            lights.push(light);
        }
        let choice = Self::choice(&lights, radius);
        let centre = if bounds.is_empty() { Vec3::ZERO } else { bounds.center() };
        (Self { lights, choice, environment, world: (centre, radius) }, sphere_lights, mesh_lights)
    }

    /// The distribution that chooses a light (see the module documentation).
    fn choice(lights: &[Light], radius: f32) -> Discrete {
        let infinite = |l: &Light| matches!(l, Light::Constant { .. } | Light::Envmap(_) | Light::Directional { .. });
        let n_inf = lights.iter().filter(|l| infinite(l)).count();
        let finite_power: f64 = lights.iter().filter(|l| !infinite(l)).map(|l| f64::from(l.power(radius))).sum();
        let n_finite = lights.len() - n_inf;
        let groups = n_inf + usize::from(n_finite > 0);
        let share = 1.0 / groups.max(1) as f64;
        let weights: Vec<f32> = lights
            .iter()
            .map(|l| {
                if infinite(l) {
                    share as f32
                } else if finite_power > 0.0 {
                    let by_power = f64::from(l.power(radius)) / finite_power;
                    (share * ((1.0 - UNIFORM_SHARE) * by_power + UNIFORM_SHARE / n_finite as f64)) as f32
                } else {
                    (share / n_finite as f64) as f32
                }
            })
            .collect();
        Discrete::new(&weights)
    }

    /// True when there are no lights.
    pub fn is_empty(&self) -> bool {
        self.lights.is_empty()
    }

    /// Draws a light and a direction towards it from shading point `p`, using `u.x` for the light's choice
    /// (reused, rescaled, for its direction) and `u` for the direction.
    #[inline]
    pub fn sample(&self, p: Vec3, u: Vec2, textures: &[Texture]) -> Option<LightSample> {
        if self.lights.is_empty() {
            return None;
        }
        let (i, pmf, ux) = self.choice.sample(u.x);
        let mut s = self.lights[i].sample(p, Vec2::new(ux, u.y), textures)?;
        s.pdf *= pmf;
        s.weight /= pmf;
        Some(s)
    }

    /// Density with which [`LightSet::sample`] from `p` returns direction `wi` hitting light `light` at point
    /// `q` with normal `n` (solid angle, including the light's choice).
    #[inline]
    pub fn pdf(&self, light: u32, p: Vec3, wi: Vec3, q: Vec3, n: Vec3) -> f32 {
        let l = &self.lights[light as usize];
        self.choice.pmf(light as usize) * l.pdf(p, wi, q, n)
    }

    /// Radiance of the environment lights along `dir` (a ray that escaped).
    #[inline]
    pub fn environment_radiance(&self, dir: Vec3) -> Vec3 {
        let mut sum = Vec3::ZERO;
        for &i in &self.environment {
            sum += match &self.lights[i as usize] {
                Light::Constant { radiance } => *radiance,
                Light::Envmap(e) => e.eval(dir),
                _ => Vec3::ZERO,
            };
        }
        sum
    }

    /// Density with which [`LightSet::sample`] returns direction `dir` from the environment lights.
    #[inline]
    pub fn environment_pdf(&self, dir: Vec3) -> f32 {
        let mut pdf = 0.0;
        for &i in &self.environment {
            let l = &self.lights[i as usize];
            pdf += self.choice.pmf(i as usize) * l.pdf(Vec3::ZERO, dir, Vec3::ZERO, Vec3::ZERO);
        }
        pdf
    }
}

impl Light {
    /// Emitted power (luminance), for choosing among lights; `radius` is the scene's bounding radius, over
    /// which infinitely distant lights spread their power.
    fn power(&self, radius: f32) -> f32 {
        match self {
            Light::Point { intensity, .. } => 4.0 * PI * luminance(*intensity),
            Light::Spot(s) => 2.0 * PI * (1.0 - 0.5 * (s.cos_cutoff + s.cos_beam)) * luminance(s.intensity),
            Light::Projector(p) => p.power,
            Light::Directional { irradiance, .. } => PI * radius * radius * luminance(*irradiance),
            Light::Constant { radiance } => 4.0 * PI * PI * radius * radius * luminance(*radiance),
            Light::Envmap(e) => 4.0 * PI * PI * radius * radius * e.mean_luminance(),
            Light::Sphere { radius: r, radiance, texture, .. } => {
                PI * 4.0 * PI * r * r * luminance(*radiance) * texture.as_ref().map_or(1.0, |t| t.mean)
            }
            Light::Mesh(m) => PI * m.area * luminance(m.radiance) * m.texture.as_ref().map_or(1.0, |t| t.mean),
        }
    }

    /// A direction from `p` towards this light; `weight` is the arriving radiance over the density.
    #[inline]
    fn sample(&self, p: Vec3, u: Vec2, textures: &[Texture]) -> Option<LightSample> {
        match self {
            Light::Point { position, intensity } => {
                let d = *position - p;
                let d2 = d.length_squared();
                let wi = d / d2.sqrt();
                Some(LightSample {
                    wi,
                    point: Some(*position),
                    normal: Vec3::ZERO,
                    weight: *intensity / d2,
                    pdf: 1.0,
                    delta: true,
                })
            }
            Light::Spot(s) => {
                let d = s.position - p;
                let d2 = d.length_squared();
                let wi = d / d2.sqrt();
                let local: Vec3 = (s.to_local * glam::Vec3::from(-wi)).normalize_or_zero().into();
                let falloff = s.falloff(local);
                if falloff <= 0.0 {
                    return None;
                }
                let mut value = s.intensity * (falloff / d2);
                if let Some(t) = s.texture.and_then(|t| textures.get(t as usize)) {
                    value *= t.eval_rgb(s.uv(local).into());
                }
                Some(LightSample {
                    wi,
                    point: Some(s.position),
                    normal: Vec3::ZERO,
                    weight: value,
                    pdf: 1.0,
                    delta: true,
                })
            }
            Light::Projector(pr) => pr.sample(p, textures),
            Light::Directional { direction, irradiance } => Some(LightSample {
                wi: -*direction,
                point: None,
                normal: Vec3::ZERO,
                weight: *irradiance,
                pdf: 1.0,
                delta: true,
            }),
            Light::Constant { radiance } => {
                let wi = square_to_uniform_sphere(u);
                let pdf = 0.25 * FRAC_1_PI;
                Some(LightSample { wi, point: None, normal: Vec3::ZERO, weight: *radiance / pdf, pdf, delta: false })
            }
            Light::Envmap(e) => e.sample(u),
            Light::Sphere { center, radius, radiance, texture } => {
                let dc = *center - p;
                let dc2 = dc.length_squared();
                if dc2 <= radius * radius * (1.0 + 1e-4) {
                    // Inside (or on) the sphere: sample its surface by area.
                    let n = square_to_uniform_sphere(u);
                    let q = *center + n * *radius;
                    let d = q - p;
                    let dist2 = d.length_squared();
                    if dist2 == 0.0 {
                        return None;
                    }
                    let wi = d / dist2.sqrt();
                    let cos = n.dot(-wi);
                    // One-sided, facing out: from inside, the inner side faces away.
                    if cos <= 0.0 {
                        return None;
                    }
                    let pdf = dist2 / (4.0 * PI * radius * radius * cos);
                    return Some(LightSample {
                        wi,
                        point: Some(q),
                        normal: n,
                        weight: sphere_radiance(*radiance, texture, n, textures) / pdf,
                        pdf,
                        delta: false,
                    });
                }
                let sin2_max = radius * radius / dc2;
                let cos_max = (1.0 - sin2_max).max(0.0).sqrt();
                let w = dc / dc2.sqrt();
                let (tx, ty) = coordinate_system(w);
                let l = square_to_uniform_cone(u, cos_max);
                let wi = (tx * l.x + ty * l.y + w * l.z).normalize();
                // The point where the direction meets the sphere (the near root; clamped at the silhouette).
                let b = dc.dot(wi);
                let disc = (b * b - (dc2 - radius * radius)).max(0.0);
                let t = b - disc.sqrt();
                let q = p + wi * t;
                let normal = (q - *center).normalize_or(-wi);
                let pdf = 1.0 / (2.0 * PI * (1.0 - cos_max));
                if !(pdf.is_finite() && pdf > 0.0) {
                    return None;
                }
                let weight = sphere_radiance(*radiance, texture, normal, textures) / pdf;
                Some(LightSample { wi, point: Some(q), normal, weight, pdf, delta: false })
            }
            Light::Mesh(m) => {
                let (q, n, at) = m.sample_point(u);
                let d = q - p;
                let dist2 = d.length_squared();
                if dist2 == 0.0 {
                    return None;
                }
                let wi = d / dist2.sqrt();
                let cos = n.dot(-wi);
                if cos <= 0.0 {
                    return None;
                }
                let pdf = dist2 / (m.area * cos);
                let weight = m.radiance_at(at, textures) / pdf;
                Some(LightSample { wi, point: Some(q), normal: n, weight, pdf, delta: false })
            }
        }
    }

    /// Density (solid angle, from `p`) of direction `wi` reaching this light at `q` with normal `n`.
    #[inline]
    fn pdf(&self, p: Vec3, wi: Vec3, q: Vec3, n: Vec3) -> f32 {
        match self {
            Light::Point { .. } | Light::Spot(_) | Light::Projector(_) | Light::Directional { .. } => 0.0,
            Light::Constant { .. } => 0.25 * FRAC_1_PI,
            Light::Envmap(e) => e.pdf(wi),
            Light::Sphere { center, radius, .. } => {
                let dc2 = (*center - p).length_squared();
                if dc2 <= radius * radius * (1.0 + 1e-4) {
                    let dist2 = (q - p).length_squared();
                    let cos = n.dot(-wi);
                    if cos <= 0.0 {
                        return 0.0;
                    }
                    return dist2 / (4.0 * PI * radius * radius * cos);
                }
                let cos_max = (1.0 - radius * radius / dc2).max(0.0).sqrt();
                1.0 / (2.0 * PI * (1.0 - cos_max))
            }
            Light::Mesh(m) => {
                let cos = n.dot(-wi);
                if cos <= 0.0 {
                    return 0.0;
                }
                (q - p).length_squared() / (m.area * cos)
            }
        }
    }
}
