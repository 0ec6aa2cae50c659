use crate::geometry::Vec3;

/// The report's four materials.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MaterialKind {
    /// Lambertian: `ρ (n·l)`.
    Diffuse,
    /// Phong: diffuse plus a specular lobe `k_s (n·l) (r·v)^m`.
    Glossy {
        /// Specular coefficient `k_s`.
        specular: f32,
        /// Phong exponent `m`.
        shininess: f32,
    },
    /// Mirror: the surface colour shades diffusely (use black for a pure mirror) and `reflectance` times the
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

/// A material: kind, surface colour and emission.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// What kind of surface.
    pub kind: MaterialKind,
    /// Surface colour: the diffuse albedo `ρ` (transmission tint for refractive surfaces).
    pub color: Vec3,
    /// Emitted radiance; a sphere with non-zero emission is an area light.
    pub emission: Vec3,
}

impl Material {
    /// A diffuse material.
    pub fn diffuse(color: Vec3) -> Self {
        Self { kind: MaterialKind::Diffuse, color, emission: Vec3::ZERO }
    }

    /// A glossy (Phong) material.
    pub fn glossy(color: Vec3, specular: f32, shininess: f32) -> Self {
        Self { kind: MaterialKind::Glossy { specular, shininess }, color, emission: Vec3::ZERO }
    }

    /// A mirror with a diffuse part of colour `color`.
    pub fn reflective(color: Vec3, reflectance: Vec3) -> Self {
        Self { kind: MaterialKind::Reflective { reflectance }, color, emission: Vec3::ZERO }
    }

    /// Glass of index `ior`, tinted by `color`.
    pub fn refractive(color: Vec3, ior: f32) -> Self {
        Self { kind: MaterialKind::Refractive { ior }, color, emission: Vec3::ZERO }
    }

    /// An emitter (diffuse, black, emitting `emission`).
    pub fn emissive(emission: Vec3) -> Self {
        Self { kind: MaterialKind::Diffuse, color: Vec3::ZERO, emission }
    }

    /// True when the material emits light.
    pub fn is_emissive(&self) -> bool {
        self.emission.max_element() > 0.0
    }
}
