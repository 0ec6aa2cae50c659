//! The report's shading terms, as a lossy view of a scene described in Mitsuba's terms. Only the `phong`
//! integrator reads it; the mapping is the one the report's scenes were designed with, so their images are
//! unchanged.
//!
//! raylab's Phong terms carry no 1/π (a point light of intensity I gives a diffuse surface the radiance
//! ρ I cosθ / (4π d²)), while Mitsuba's diffuse BSDF is ρ/π. The view converts so that images agree for the
//! direct light of a diffuse surface:
//! - `point` intensity I (W/sr) → Phong intensity 4 I;
//! - an area emitter on a sphere → an emissive sphere (sampled as an area light) of emission L/π;
//! - an area emitter on a flat mesh (a rectangle, a luminaire quad) → the mesh shows its radiance L and a point
//!   light is added at its centre, just off the surface, of Phong intensity 4 L A (its radiant intensity along
//!   its normal). Shadows are hard and the emitter has no cosine fall-off; a closed or curved emitting mesh
//!   gives no light (a warning);
//! - `directional` irradiance E → a point light 1000 scene radii away, Phong intensity 4 E D²;
//! - `spot` → a point light of its axis intensity (its cone is ignored, a warning);
//! - `constant` radiance L → ambient light L (the radiance of an unoccluded diffuse surface under a uniform
//!   sky, ρ L) and, at load time, the background colour; `envmap` → the same with its mean radiance (a
//!   warning);
//! - BSDFs: `diffuse` → diffuse; `conductor` → mirror of reflectance `specular_reflectance` × the
//!   normal-incidence Fresnel reflectance of `eta`, `k`; `roughconductor` → glossy with no diffuse part,
//!   `k_s` the mean reflectance and exponent 2/α² − 2; `dielectric`, `thindielectric`, `roughdielectric` →
//!   glass of relative index int/ext, tinted by `specular_transmittance`; `plastic`, `roughplastic` → glossy
//!   with `k_s` = [`PLASTIC_SPECULAR`] × mean `specular_reflectance` and exponent [`PLASTIC_SHININESS`] (or
//!   from α); `raylab_specular` / `raylab_shininess` override both; `twosided` → its front; `mask` → its
//!   BSDF; `blendbsdf` of a diffuse and a mirror → a mirror with a diffuse part, otherwise the heavier one;
//!   textures → their mean.

use super::{BsdfDesc, EmitterDesc, Scene, SpectrumParam};
use crate::geometry::{Mesh, Sphere, Vec3};

/// Phong specular coefficient of a `plastic` per unit of its `specular_reflectance` (without `raylab_specular`).
pub const PLASTIC_SPECULAR: f32 = 0.5;

/// Phong exponent of a smooth `plastic` (without `raylab_shininess`); a rough one uses its `alpha`.
pub const PLASTIC_SHININESS: f32 = 100.0;

/// The report's four materials.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PhongKind {
    /// Lambertian: `ρ (n·l)`.
    Diffuse,
    /// Phong: diffuse plus a specular lobe `k_s (n·l) (r·v)^m`.
    Glossy {
        /// Specular coefficient `k_s`.
        specular: f32,
        /// Phong exponent `m`.
        shininess: f32,
    },
    /// Mirror: the surface colour shades diffusely (black for a pure mirror) and `reflectance` times the
    /// reflected radiance is added.
    Reflective {
        /// Mirror reflectance per channel.
        reflectance: Vec3,
    },
    /// Dielectric (glass): Fresnel-weighted reflection and refraction, total internal reflection past the
    /// critical angle; the surface colour tints the transmitted light.
    Refractive {
        /// Index of refraction of the inside relative to the outside.
        ior: f32,
    },
}

/// A material of the report: kind, surface colour and emission (in the Phong model's units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhongMaterial {
    /// What kind of surface.
    pub kind: PhongKind,
    /// Surface colour: the diffuse albedo `ρ` (transmission tint for refractive surfaces).
    pub color: Vec3,
    /// Emitted radiance added to what the surface reflects.
    pub emission: Vec3,
}

/// A point light of the report: irradiance `I / (4π d²)` (its eq. 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhongLight {
    /// Position.
    pub position: Vec3,
    /// Intensity `I` per channel.
    pub intensity: Vec3,
}

/// The scene as the report's integrator sees it.
#[derive(Clone, Debug, Default)]
pub struct PhongView {
    /// The material of each scene material as seen on a triangle.
    pub mesh_materials: Vec<PhongMaterial>,
    /// The material of each scene material as seen on a sphere (emission L/π: spheres are area lights).
    pub sphere_materials: Vec<PhongMaterial>,
    /// Point lights.
    pub point_lights: Vec<PhongLight>,
    /// Emissive spheres, sampled as area lights: (sphere, emission).
    pub area_lights: Vec<(Sphere, Vec3)>,
    /// Ambient light `I_a` (the report's eq. 6).
    pub ambient: Vec3,
    /// What the view could not represent.
    pub warnings: Vec<String>,
}

fn mean(c: Vec3) -> f32 {
    (c.x + c.y + c.z) / 3.0
}

/// Normal-incidence Fresnel reflectance of a conductor of complex index `eta + i k`.
pub fn conductor_f0(eta: Vec3, k: Vec3) -> Vec3 {
    let one = Vec3::ONE;
    ((eta - one) * (eta - one) + k * k) / ((eta + one) * (eta + one) + k * k)
}

/// Phong exponent with the highlight width of a Beckmann lobe of roughness `alpha` (Walter et al. 2007).
pub fn shininess_of_alpha(alpha: f32) -> f32 {
    (2.0 / (alpha * alpha).max(1e-6) - 2.0).clamp(1.0, 1e6)
}

impl PhongView {
    /// The view of `scene`.
    pub fn of(scene: &Scene) -> Self {
        let mut v = PhongView::default();
        let texture_mean = |i: u32| scene.textures.get(i as usize).map_or(Vec3::splat(0.5), |t| Vec3::splat(t.mean()));
        for m in &scene.materials {
            let mut pm = bsdf_view(&m.bsdf, &texture_mean);
            // A textured emission as its mean.
            let l = m.emission.unwrap_or(Vec3::ZERO) * m.emission_texture.map_or(1.0, |t| texture_mean(t).x);
            pm.emission = l;
            v.mesh_materials.push(pm);
            pm.emission = l / std::f32::consts::PI;
            v.sphere_materials.push(pm);
        }
        for s in &scene.spheres {
            let m = &v.sphere_materials[s.material as usize];
            if m.emission.max_element() > 0.0 {
                v.area_lights.push((s.sphere, m.emission));
            }
        }
        for (i, o) in scene.meshes.iter().enumerate() {
            let l = v.mesh_materials[o.material as usize].emission;
            if l.max_element() <= 0.0 {
                continue;
            }
            match emitter_point_light(&o.mesh, l) {
                Some(light) => v.point_lights.push(light),
                None => v.warnings.push(format!(
                    "mesh {i}: an area emitter on a closed or strongly curved mesh gives no light in the phong \
                     integrator (only flat emitters and spheres are lights there)"
                )),
            }
        }
        let bounds = scene.bounds();
        let (center, radius) = if bounds.is_empty() {
            (Vec3::ZERO, 1.0)
        } else {
            (bounds.center(), (bounds.extent().length() * 0.5).max(1e-3))
        };
        if !scene.media.is_empty() {
            v.warnings.push("participating media are ignored by the phong integrator (render with volpath)".into());
        }
        let mut constant = Vec3::ZERO;
        for e in &scene.emitters {
            match e {
                EmitterDesc::Point { position, intensity } => {
                    v.point_lights.push(PhongLight { position: *position, intensity: *intensity * 4.0 })
                }
                EmitterDesc::Spot { to_world, intensity, .. } => {
                    v.warnings.push("a spot light is a point light in the phong integrator (no cone)".into());
                    let position = to_world.transform_point3(glam::Vec3::ZERO).into();
                    v.point_lights.push(PhongLight { position, intensity: *intensity * 4.0 });
                }
                EmitterDesc::Projector { to_world, irradiance, scale, .. } => {
                    v.warnings.push(
                        "a projector is a point light of its mean on-axis intensity in the phong integrator".into(),
                    );
                    let position = to_world.transform_point3(glam::Vec3::ZERO).into();
                    // On its axis a projector's intensity is π · scale · irradiance.
                    let intensity = self::constant(irradiance, &texture_mean) * (std::f32::consts::PI * *scale);
                    v.point_lights.push(PhongLight { position, intensity: intensity * 4.0 });
                }
                EmitterDesc::Directional { direction, irradiance } => {
                    let dist = 1000.0 * radius;
                    v.point_lights.push(PhongLight {
                        position: center - *direction * dist,
                        intensity: *irradiance * (4.0 * dist * dist),
                    });
                }
                EmitterDesc::Constant { radiance } => constant += *radiance,
                EmitterDesc::Envmap { texture, scale, .. } => {
                    v.warnings.push("an envmap is its mean radiance in the phong integrator".into());
                    constant += texture_mean(*texture) * *scale;
                }
            }
        }
        v.ambient = scene.phong_ambient.unwrap_or(constant);
        v
    }
}

fn constant(p: &SpectrumParam, texture_mean: &dyn Fn(u32) -> Vec3) -> Vec3 {
    match p {
        SpectrumParam::Constant(c) => *c,
        SpectrumParam::Texture(t) => texture_mean(*t),
    }
}

fn float_constant(p: &super::FloatParam, texture_mean: &dyn Fn(u32) -> Vec3) -> f32 {
    match p {
        super::FloatParam::Constant(x) => *x,
        super::FloatParam::Texture(t) => mean(texture_mean(*t)),
    }
}

fn conductor_reflectance(
    eta: &Option<SpectrumParam>,
    k: &Option<SpectrumParam>,
    spec: &SpectrumParam,
    tm: &dyn Fn(u32) -> Vec3,
) -> Vec3 {
    let f0 = match (eta, k) {
        (None, None) => Vec3::ONE,
        (eta, k) => conductor_f0(
            eta.as_ref().map_or(Vec3::ZERO, |e| constant(e, tm)),
            k.as_ref().map_or(Vec3::ONE, |k| constant(k, tm)),
        ),
    };
    constant(spec, tm) * f0
}

/// The Phong material of a BSDF (emission zero).
fn bsdf_view(b: &BsdfDesc, tm: &dyn Fn(u32) -> Vec3) -> PhongMaterial {
    let glossy = |color, specular, shininess| PhongMaterial {
        kind: PhongKind::Glossy { specular, shininess },
        color,
        emission: Vec3::ZERO,
    };
    let plain = |kind, color| PhongMaterial { kind, color, emission: Vec3::ZERO };
    match b {
        BsdfDesc::Diffuse { reflectance } => plain(PhongKind::Diffuse, constant(reflectance, tm)),
        BsdfDesc::Conductor { eta, k, specular_reflectance } => plain(
            PhongKind::Reflective { reflectance: conductor_reflectance(eta, k, specular_reflectance, tm) },
            Vec3::ZERO,
        ),
        BsdfDesc::RoughConductor { alpha_u, alpha_v, eta, k, specular_reflectance, phong, .. } => {
            let refl = conductor_reflectance(eta, k, specular_reflectance, tm);
            let alpha = (float_constant(alpha_u, tm) * float_constant(alpha_v, tm)).sqrt();
            glossy(
                Vec3::ZERO,
                phong.specular.unwrap_or(mean(refl)),
                phong.shininess.unwrap_or(shininess_of_alpha(alpha)),
            )
        }
        BsdfDesc::Dielectric { int_ior, ext_ior, specular_transmittance, .. }
        | BsdfDesc::ThinDielectric { int_ior, ext_ior, specular_transmittance, .. }
        | BsdfDesc::RoughDielectric { int_ior, ext_ior, specular_transmittance, .. } => {
            plain(PhongKind::Refractive { ior: int_ior / ext_ior }, constant(specular_transmittance, tm))
        }
        BsdfDesc::Plastic { rough, diffuse_reflectance, specular_reflectance, phong, .. } => {
            let shininess = rough.map_or(PLASTIC_SHININESS, |(_, a)| shininess_of_alpha(a));
            glossy(
                constant(diffuse_reflectance, tm),
                phong.specular.unwrap_or(PLASTIC_SPECULAR * mean(constant(specular_reflectance, tm))),
                phong.shininess.unwrap_or(shininess),
            )
        }
        BsdfDesc::Principled(d) => {
            // Mostly transmissive: glass; else a glossy surface whose diffuse part is the non-metallic one and
            // whose specular strength goes from the dielectric's normal reflectance to the base colour's.
            let (base, metallic) = (constant(&d.base_color, tm), float_constant(&d.metallic, tm));
            let spec_trans = float_constant(&d.spec_trans, tm);
            if spec_trans > 0.5 {
                return plain(PhongKind::Refractive { ior: d.eta }, base);
            }
            let r = float_constant(&d.roughness, tm);
            let f0 = ((d.eta - 1.0) / (d.eta + 1.0)).powi(2);
            glossy(
                base * ((1.0 - metallic) * (1.0 - spec_trans)),
                f0 + (mean(base) - f0) * metallic,
                shininess_of_alpha((r * r).max(0.001)),
            )
        }
        BsdfDesc::PrincipledThin(d) => {
            // A sheet: its diffuse reflection, and a glossy highlight of the sheet's normal reflectance.
            let base = constant(&d.base_color, tm);
            let (st, dt) = (float_constant(&d.spec_trans, tm), float_constant(&d.diff_trans, tm) / 2.0);
            let (r, eta) = (float_constant(&d.roughness, tm), float_constant(&d.eta, tm));
            glossy(
                base * ((1.0 - st) * (1.0 - dt)),
                st * ((eta - 1.0) / (eta + 1.0)).powi(2),
                shininess_of_alpha((r * r).max(0.001)),
            )
        }
        BsdfDesc::TwoSided { front, .. } => bsdf_view(front, tm),
        BsdfDesc::Mask { bsdf, .. } | BsdfDesc::NormalMap { bsdf, .. } | BsdfDesc::BumpMap { bsdf, .. } => {
            bsdf_view(bsdf, tm)
        }
        BsdfDesc::Blend { weight, first, second } => {
            let w = float_constant(weight, tm);
            let (a, b) = (bsdf_view(first, tm), bsdf_view(second, tm));
            match (a.kind, b.kind) {
                (PhongKind::Diffuse, PhongKind::Reflective { reflectance }) => {
                    plain(PhongKind::Reflective { reflectance: reflectance * w }, a.color * (1.0 - w))
                }
                (PhongKind::Reflective { reflectance }, PhongKind::Diffuse) => {
                    plain(PhongKind::Reflective { reflectance: reflectance * (1.0 - w) }, b.color * w)
                }
                _ if w > 0.5 => b,
                _ => a,
            }
        }
        BsdfDesc::Null => plain(PhongKind::Diffuse, Vec3::ZERO),
    }
}

/// The point light standing in for a flat area emitter of radiance `l` on `mesh` (world space): at the
/// area-weighted centroid, nudged off the surface along its mean normal (so the emitter's own triangles do not
/// shadow it), with Phong intensity 4·L·A — the emitter's radiant intensity along its normal, L·A, in Mitsuba's
/// units, converted as for point lights. Surfaces facing the emitter are lit as Mitsuba lights them; surfaces to
/// the side get somewhat more (the point has no cosine fall-off), which roughly stands in for the indirect
/// light a Whitted tracer lacks. `None` when the mesh is not flat enough (|Σ n dA| < A / 2) for one point.
pub fn emitter_point_light(mesh: &Mesh, l: Vec3) -> Option<PhongLight> {
    let (mut area, mut centroid, mut nsum) = (0f32, Vec3::ZERO, Vec3::ZERO);
    for i in 0..mesh.indices.len() {
        let t = mesh.triangle(i);
        let c = (t.v[1] - t.v[0]).cross(t.v[2] - t.v[0]);
        let a = 0.5 * c.length();
        area += a;
        centroid += (t.v[0] + t.v[1] + t.v[2]) * (a / 3.0);
        nsum += c * 0.5;
    }
    if area <= 0.0 || !area.is_finite() || nsum.length() < 0.5 * area {
        return None;
    }
    let normal = nsum.normalize();
    let position = centroid / area + normal * (1e-3 * area.sqrt());
    Some(PhongLight { position, intensity: l * (4.0 * area) })
}
