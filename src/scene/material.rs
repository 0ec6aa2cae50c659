//! Surfaces in Mitsuba 3's terms: a BSDF description per plugin (parameter names, defaults and units of
//! Mitsuba's plugin docs) and the area emission a shape may carry. Nothing here shades: the path tracer
//! prepares these for evaluation (`render::material`), and the report's Phong integrator reads them through
//! a lossy view (`scene::phong`).

use crate::geometry::Vec3;

/// A colour-valued parameter: a constant (linear RGB) or a texture of the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SpectrumParam {
    /// The same value everywhere.
    Constant(Vec3),
    /// Index into [`crate::scene::Scene::textures`].
    Texture(u32),
}

/// A scalar parameter: a constant or a texture (its one-channel value).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FloatParam {
    /// The same value everywhere.
    Constant(f32),
    /// Index into [`crate::scene::Scene::textures`].
    Texture(u32),
}

impl From<Vec3> for SpectrumParam {
    fn from(c: Vec3) -> Self {
        SpectrumParam::Constant(c)
    }
}

impl From<f32> for FloatParam {
    fn from(x: f32) -> Self {
        FloatParam::Constant(x)
    }
}

/// Microfacet normal distributions (Walter et al. 2007).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MicrofacetKind {
    /// Beckmann's distribution.
    Beckmann,
    /// Trowbridge–Reitz, "GGX" (Mitsuba's default).
    Ggx,
}

/// What the report's Phong integrator should use for a lobe it can only approximate: the scene file's
/// `raylab_specular` (`k_s`) and `raylab_shininess` (exponent), when given.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhongHint {
    /// Phong specular coefficient `k_s`.
    pub specular: Option<f32>,
    /// Phong exponent.
    pub shininess: Option<f32>,
}

/// A BSDF as a Mitsuba 3 scene file describes it. Indices of refraction are stored as given (interior and
/// exterior), roughness as Mitsuba's α (`alpha_u` along the shading frame's first tangent).
#[derive(Clone, Debug, PartialEq)]
pub enum BsdfDesc {
    /// `diffuse`: Lambertian, `reflectance` (default 0.5).
    Diffuse {
        /// Albedo.
        reflectance: SpectrumParam,
    },
    /// `conductor`: a smooth metal, Fresnel of the complex index `eta + i k`; `eta = k = None` is Mitsuba's
    /// `material = "none"` (a perfect mirror).
    Conductor {
        /// Real part of the index, or `None` for a perfect mirror.
        eta: Option<SpectrumParam>,
        /// Imaginary part (absorption).
        k: Option<SpectrumParam>,
        /// Scale on the reflectance (default 1; not physical).
        specular_reflectance: SpectrumParam,
    },
    /// `roughconductor`: a microfacet metal.
    RoughConductor {
        /// GGX or Beckmann.
        distribution: MicrofacetKind,
        /// Roughness along the first tangent.
        alpha_u: FloatParam,
        /// Roughness along the second tangent.
        alpha_v: FloatParam,
        /// Real part of the index (`None`: perfect reflector).
        eta: Option<SpectrumParam>,
        /// Imaginary part.
        k: Option<SpectrumParam>,
        /// Scale on the reflectance.
        specular_reflectance: SpectrumParam,
        /// Sample the distribution of visible normals (Heitz 2018).
        sample_visible: bool,
        /// For the Phong view.
        phong: PhongHint,
    },
    /// `dielectric`: smooth glass.
    Dielectric {
        /// Interior index of refraction.
        int_ior: f32,
        /// Exterior index.
        ext_ior: f32,
        /// Scale on reflection.
        specular_reflectance: SpectrumParam,
        /// Scale on transmission (the report's glass tint).
        specular_transmittance: SpectrumParam,
    },
    /// `thindielectric`: a thin slab (window pane), transmission undeflected.
    ThinDielectric {
        /// Interior index.
        int_ior: f32,
        /// Exterior index.
        ext_ior: f32,
        /// Scale on reflection.
        specular_reflectance: SpectrumParam,
        /// Scale on transmission.
        specular_transmittance: SpectrumParam,
    },
    /// `roughdielectric`: microfacet glass (Walter et al. 2007).
    RoughDielectric {
        /// GGX or Beckmann.
        distribution: MicrofacetKind,
        /// Roughness along the first tangent.
        alpha_u: FloatParam,
        /// Roughness along the second tangent.
        alpha_v: FloatParam,
        /// Interior index.
        int_ior: f32,
        /// Exterior index.
        ext_ior: f32,
        /// Scale on reflection.
        specular_reflectance: SpectrumParam,
        /// Scale on transmission.
        specular_transmittance: SpectrumParam,
        /// Sample visible normals.
        sample_visible: bool,
    },
    /// `plastic` (smooth coating over a diffuse base) and `roughplastic` (`alpha: Some`, a microfacet coating).
    Plastic {
        /// `None` for the smooth `plastic`; for `roughplastic` its distribution and α (isotropic).
        rough: Option<(MicrofacetKind, f32)>,
        /// Base albedo (default 0.5).
        diffuse_reflectance: SpectrumParam,
        /// Scale on the coating's reflection (default 1).
        specular_reflectance: SpectrumParam,
        /// Interior index (default polypropylene, 1.49).
        int_ior: f32,
        /// Exterior index (default air).
        ext_ior: f32,
        /// Mitsuba's `nonlinear`: account for the colour shift of internal scattering.
        nonlinear: bool,
        /// Sample visible normals (rough only).
        sample_visible: bool,
        /// For the Phong view.
        phong: PhongHint,
    },
    /// `twosided`: `front` on the front side and `back` (mirrored) on the back.
    TwoSided {
        /// BSDF of the front side.
        front: Box<BsdfDesc>,
        /// BSDF of the back side (the same as `front` when one is given).
        back: Box<BsdfDesc>,
    },
    /// `mask`: `bsdf` with probability `opacity`, else the ray passes straight through.
    Mask {
        /// Opacity in [0, 1] (default 0.5).
        opacity: FloatParam,
        /// The opaque part.
        bsdf: Box<BsdfDesc>,
    },
    /// `blendbsdf`: `(1 − weight) · first + weight · second`.
    Blend {
        /// Blend weight in [0, 1] (default 0.5).
        weight: FloatParam,
        /// Chosen with probability `1 − weight`.
        first: Box<BsdfDesc>,
        /// Chosen with probability `weight`.
        second: Box<BsdfDesc>,
    },
    /// `normalmap`: `bsdf` in a shading frame tilted by a normal map (Mitsuba's plugin).
    NormalMap {
        /// The texture whose RGB `c` gives the normal `2c − 1` in the unperturbed shading frame.
        normalmap: u32,
        /// Mitsuba's `flip_invalid_normals` (default true): a normal that faces away from `wi` is mirrored about
        /// the unperturbed normal.
        flip_invalid_normals: bool,
        /// Mitsuba's `use_shadowing_function` (default true): the microfacet shadowing of Estevez et al. that
        /// hides the shading-normal terminator.
        use_shadowing_function: bool,
        /// The BSDF in the tilted frame.
        bsdf: Box<BsdfDesc>,
    },
    /// `principled`: Disney's principled BSDF (Mitsuba's plugin; see [`crate::bsdf::Principled`]).
    Principled(Box<PrincipledDesc>),
    /// `principledthin`: its thin-sheet variant (Mitsuba's plugin; see [`crate::bsdf::PrincipledThin`]).
    PrincipledThin(Box<PrincipledThinDesc>),
    /// `bumpmap`: `bsdf` in a shading frame tilted by a height texture (Mitsuba's plugin).
    BumpMap {
        /// The texture whose value, times `scale`, displaces the surface along its shading normal.
        texture: u32,
        /// Mitsuba's `scale` (default 1): the height per unit of the texture's value.
        scale: f32,
        /// Mitsuba's `flip_invalid_normals` (default true), as for `normalmap`.
        flip_invalid_normals: bool,
        /// Mitsuba's `use_shadowing_function` (default true), as for `normalmap`.
        use_shadowing_function: bool,
        /// The BSDF in the tilted frame.
        bsdf: Box<BsdfDesc>,
    },
    /// `null`: an invisible surface (only its emission, if any, is seen).
    Null,
}

/// The parameters of a `principled` BSDF, in Mitsuba's names and defaults (see [`crate::bsdf::Principled`]).
#[derive(Clone, Debug, PartialEq)]
pub struct PrincipledDesc {
    /// `base_color` (default 0.5).
    pub base_color: SpectrumParam,
    /// `roughness` (default 0.5).
    pub roughness: FloatParam,
    /// `anisotropic` (default 0).
    pub anisotropic: FloatParam,
    /// `spec_trans` (default 0).
    pub spec_trans: FloatParam,
    /// Whether `spec_trans` was given (other than as the number 0), Mitsuba's `has_spec_trans`.
    pub has_spec_trans: bool,
    /// `sheen` (default 0).
    pub sheen: FloatParam,
    /// `sheen_tint` (default 0).
    pub sheen_tint: FloatParam,
    /// `flatness` (default 0).
    pub flatness: FloatParam,
    /// `spec_tint` (default 0).
    pub spec_tint: FloatParam,
    /// `metallic` (default 0).
    pub metallic: FloatParam,
    /// `clearcoat` (default 0).
    pub clearcoat: FloatParam,
    /// `clearcoat_gloss` (default 0).
    pub clearcoat_gloss: FloatParam,
    /// The relative index of refraction, from `eta` or `specular`.
    pub eta: f32,
    /// `main_specular_sampling_rate` (default 1).
    pub specular_rate: f32,
    /// `clearcoat_sampling_rate` (default 1).
    pub clearcoat_rate: f32,
    /// `diffuse_reflectance_sampling_rate` (default 1).
    pub diffuse_rate: f32,
}

/// The parameters of a `principledthin` BSDF, in Mitsuba's names and defaults (see
/// [`crate::bsdf::PrincipledThin`]).
#[derive(Clone, Debug, PartialEq)]
pub struct PrincipledThinDesc {
    /// `base_color` (default 0.5).
    pub base_color: SpectrumParam,
    /// `roughness` (default 0.5).
    pub roughness: FloatParam,
    /// `anisotropic` (default 0).
    pub anisotropic: FloatParam,
    /// `spec_trans` (default 0).
    pub spec_trans: FloatParam,
    /// Whether `spec_trans` was given (other than as the number 0).
    pub has_spec_trans: bool,
    /// `diff_trans` (default 0; 0 to 2).
    pub diff_trans: FloatParam,
    /// Whether `diff_trans` was given (other than as the number 0).
    pub has_diff_trans: bool,
    /// `eta` (default 1.5).
    pub eta: FloatParam,
    /// `spec_tint` (default 0).
    pub spec_tint: FloatParam,
    /// `sheen` (default 0).
    pub sheen: FloatParam,
    /// `sheen_tint` (default 0).
    pub sheen_tint: FloatParam,
    /// `flatness` (default 0).
    pub flatness: FloatParam,
    /// The sampling rates of specular reflection, specular transmission, diffuse reflection and diffuse
    /// transmission (default 1 each).
    pub rates: [f32; 4],
}

impl BsdfDesc {
    /// The Mitsuba plugin name.
    pub fn plugin_name(&self) -> &'static str {
        match self {
            BsdfDesc::Diffuse { .. } => "diffuse",
            BsdfDesc::Conductor { .. } => "conductor",
            BsdfDesc::RoughConductor { .. } => "roughconductor",
            BsdfDesc::Dielectric { .. } => "dielectric",
            BsdfDesc::ThinDielectric { .. } => "thindielectric",
            BsdfDesc::RoughDielectric { .. } => "roughdielectric",
            BsdfDesc::Plastic { rough: None, .. } => "plastic",
            BsdfDesc::Plastic { rough: Some(_), .. } => "roughplastic",
            BsdfDesc::TwoSided { .. } => "twosided",
            BsdfDesc::Mask { .. } => "mask",
            BsdfDesc::Blend { .. } => "blendbsdf",
            BsdfDesc::NormalMap { .. } => "normalmap",
            BsdfDesc::BumpMap { .. } => "bumpmap",
            BsdfDesc::Principled(_) => "principled",
            BsdfDesc::PrincipledThin(_) => "principledthin",
            BsdfDesc::Null => "null",
        }
    }

    /// Mitsuba's default BSDF: diffuse, reflectance 0.5.
    pub fn default_diffuse() -> Self {
        BsdfDesc::Diffuse { reflectance: Vec3::splat(0.5).into() }
    }
}

/// What a shape's surface is: its BSDF and, for an area light, the radiance it emits.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// How the surface scatters light.
    pub bsdf: BsdfDesc,
    /// Emitted radiance (W m⁻² sr⁻¹, Mitsuba's `area` emitter's `radiance`), on the front side; `None` for
    /// a surface that does not emit.
    pub emission: Option<Vec3>,
    /// A texture (index into [`crate::scene::Scene::textures`]) the emitted radiance is multiplied by at the
    /// surface's texture coordinates: an area light's textured `radiance`, on meshes.
    pub emission_texture: Option<u32>,
    /// The media on its two sides (vacuum on both by default). A shape's media are kept with its material, so
    /// shapes of one BSDF that separate different media have different materials.
    pub media: crate::scene::ShapeMedia,
}

impl Material {
    /// A Lambertian surface of albedo `color`.
    pub fn diffuse(color: Vec3) -> Self {
        Self {
            bsdf: BsdfDesc::Diffuse { reflectance: color.into() },
            emission: None,
            emission_texture: None,
            media: Default::default(),
        }
    }

    /// The report's glossy surface: Mitsuba's `roughplastic` with diffuse albedo `color`, whose Phong view is
    /// exactly `k_s = specular`, exponent `shininess` (the coating's α is Phong's width, Walter et al. 2007's
    /// `α = sqrt(2 / (m + 2))`, for the physically based integrators).
    pub fn glossy(color: Vec3, specular: f32, shininess: f32) -> Self {
        let alpha = (2.0 / (shininess.max(0.0) + 2.0)).sqrt();
        Self {
            bsdf: BsdfDesc::Plastic {
                rough: Some((MicrofacetKind::Beckmann, alpha)),
                diffuse_reflectance: color.into(),
                specular_reflectance: Vec3::ONE.into(),
                int_ior: 1.49,
                ext_ior: 1.000277,
                nonlinear: false,
                sample_visible: true,
                phong: PhongHint { specular: Some(specular), shininess: Some(shininess) },
            },
            emission: None,
            emission_texture: None,
            media: Default::default(),
        }
    }

    /// The report's mirror with a diffuse part: a perfect mirror of reflectance `reflectance` (a `conductor`
    /// with `material = "none"`), blended with a Lambertian surface of albedo `color` when `color` is not
    /// black (Mitsuba's `blendbsdf`, weight the mirror's share).
    pub fn reflective(color: Vec3, reflectance: Vec3) -> Self {
        let mirror = BsdfDesc::Conductor { eta: None, k: None, specular_reflectance: reflectance.into() };
        let bsdf = if color == Vec3::ZERO {
            mirror
        } else {
            // Weight 1/2: the Phong view's diffuse colour is (1 − w) ρ = color exactly for ρ = 2 color, and its
            // mirror w · 2 reflectance = reflectance.
            BsdfDesc::Blend {
                weight: 0.5.into(),
                first: Box::new(BsdfDesc::Diffuse { reflectance: (color * 2.0).into() }),
                second: Box::new(BsdfDesc::Conductor {
                    eta: None,
                    k: None,
                    specular_reflectance: (reflectance * 2.0).into(),
                }),
            }
        };
        Self { bsdf, emission: None, emission_texture: None, media: Default::default() }
    }

    /// Smooth glass of relative index `ior` (in a vacuum), its transmission tinted by `color`.
    pub fn refractive(color: Vec3, ior: f32) -> Self {
        Self {
            bsdf: BsdfDesc::Dielectric {
                int_ior: ior,
                ext_ior: 1.0,
                specular_reflectance: Vec3::ONE.into(),
                specular_transmittance: color.into(),
            },
            emission: None,
            emission_texture: None,
            media: Default::default(),
        }
    }

    /// A black surface emitting radiance `radiance` (Mitsuba units): an area light.
    pub fn emissive(radiance: Vec3) -> Self {
        Self {
            bsdf: BsdfDesc::Diffuse { reflectance: Vec3::ZERO.into() },
            emission: Some(radiance),
            emission_texture: None,
            media: Default::default(),
        }
    }

    /// True when the surface emits light.
    pub fn is_emissive(&self) -> bool {
        self.emission.is_some_and(|e| e.max_element() > 0.0)
    }
}
