//! The material layer between a scene's BSDF descriptions and the local-frame BSDFs of [`crate::bsdf`]:
//! precomputation once per material, texture lookups per hit, and the composite plugins (`twosided`, `mask`,
//! `blendbsdf`, `normalmap`, `bumpmap`, `null`) in Mitsuba 3's semantics.

use crate::bsdf::{
    Bsdf, BsdfSample, Conductor, Dielectric, Diffuse, Lobes, MicrofacetType, Plastic, PlasticParams, Principled,
    PrincipledThin, RoughConductor, RoughDielectric, RoughPlastic, RoughPlasticParams, ThinDielectric,
};
use crate::geometry::Vec3;
use crate::render::integrator::shading::Frame;
use crate::scene::{BsdfDesc, FloatParam, Interaction, MicrofacetKind, SpectrumParam, Texture};
use crate::texture::TexPoint;
use glam::Vec2;

/// A BSDF ready to be evaluated at any surface point: the description plus what it precomputes.
#[derive(Clone, Debug)]
pub enum PreparedBsdf {
    /// A BSDF of [`crate::bsdf`].
    Leaf(Leaf),
    /// `twosided`: front BSDF for `wi.z > 0`, back BSDF (mirrored) for `wi.z < 0`.
    TwoSided {
        /// Front side.
        front: Box<PreparedBsdf>,
        /// Back side; `None` when it is the front one.
        back: Option<Box<PreparedBsdf>>,
    },
    /// `mask`: the nested BSDF with probability `opacity`, else straight through.
    Mask {
        /// Opacity.
        opacity: FloatParam,
        /// The opaque part.
        inner: Box<PreparedBsdf>,
    },
    /// `blendbsdf`: `(1 − w) first + w second`.
    Blend {
        /// Weight of `second`.
        weight: FloatParam,
        /// First BSDF.
        first: Box<PreparedBsdf>,
        /// Second BSDF.
        second: Box<PreparedBsdf>,
    },
    /// `normalmap`: the nested BSDF in the frame a normal map tilts.
    NormalMap {
        /// Texture of the normals.
        normalmap: u32,
        /// Mirror normals that face away from `wi`.
        flip: bool,
        /// Apply the shadowing function.
        shadowing: bool,
        /// The nested BSDF.
        inner: Box<PreparedBsdf>,
    },
    /// `bumpmap`: the nested BSDF in the frame a height texture tilts.
    BumpMap {
        /// The height texture.
        texture: u32,
        /// Height per unit of the texture's value.
        scale: f32,
        /// Mirror normals that face away from `wi`.
        flip: bool,
        /// Apply the shadowing function.
        shadowing: bool,
        /// The nested BSDF.
        inner: Box<PreparedBsdf>,
    },
    /// `null`: invisible; rays pass straight through.
    Null,
}

/// The frame a normal map tilts, relative to the shading frame (Mitsuba's `normalmap`): the normal `2c − 1`
/// from the texture's value `c` (mirrored about `z` in x and y when `wi` sees it from below, with `flip`),
/// normalised, and the shading frame's x axis made perpendicular to it as the tangent.
fn tilted_frame(c: Vec3, wi: Vec3, flip: bool) -> Option<Frame> {
    let mut n = c * 2.0 - Vec3::ONE;
    if flip && wi.z * wi.dot(n) <= 0.0 {
        n = Vec3::new(-n.x, -n.y, n.z);
    }
    let n = n.try_normalize()?;
    let s = (Vec3::X - n * n.x).try_normalize().unwrap_or_else(|| n.any_orthonormal_vector());
    Some(Frame::from_normal_and_tangent(n, s))
}

/// The frame a bump map tilts, relative to the shading frame (Mitsuba's `bumpmap`, after Blinn, "Simulation of
/// Wrinkled Surfaces", SIGGRAPH 1978): the surface displaced along its shading normal by the height `h` whose
/// gradient in `(u, v)` is `grad` has the partials `dp/du + n (∂h/∂u − n · dp/du)` and likewise for `v`, whose
/// cross product, turned to the geometric normal's side, is the bumped normal; then mirrored as
/// [`tilted_frame`]'s with `flip`. The tangent is Mitsuba's: its `dp/du` in world coordinates made
/// perpendicular to the bumped normal in the shading frame's (any tangent makes a valid frame; this one keeps
/// anisotropic lobes oriented as Mitsuba's). A surface without texture coordinates (no partials) keeps its
/// frame: there is no parameterisation to differentiate the texture along.
fn bumped_frame(grad: Vec2, si: &Interaction, shading: &Frame, wi: Vec3, flip: bool) -> Option<Frame> {
    if si.dpdu == Vec3::ZERO && si.dpdv == Vec3::ZERO {
        return Some(Frame::from_normal_and_tangent(Vec3::Z, Vec3::X));
    }
    // In the shading frame the normal is z, so the displaced partials are the partials with z replaced.
    let (a, b) = (shading.to_local(si.dpdu), shading.to_local(si.dpdv));
    let mut n = Vec3::new(a.x, a.y, grad.x).cross(Vec3::new(b.x, b.y, grad.y)).try_normalize()?;
    if shading.to_local(si.ng).dot(n) < 0.0 {
        n = -n;
    }
    if flip && wi.z * wi.dot(n) <= 0.0 {
        n = Vec3::new(-n.x, -n.y, n.z);
    }
    let s = (si.dpdu - n * n.dot(si.dpdu)).try_normalize().unwrap_or_else(|| n.any_orthonormal_vector());
    Some(Frame::from_normal_and_tangent(n, s))
}

/// Estevez, Barla and Puig's microfacet shadowing for shading normals (Ray Tracing Gems, 2019), as Mitsuba's
/// `eval_shadow_terminator`: for the tilted normal `n` and `wo`, both in the unperturbed frame.
fn terminator_shadowing(n: Vec3, wo: Vec3) -> f32 {
    let tan2 = |v: Vec3| (1.0 - v.z * v.z).max(0.0) / (v.z * v.z);
    let alpha2 = (0.125 * tan2(n)).min(1.0);
    2.0 / (1.0 + (1.0 + alpha2 * tan2(wo)).sqrt())
}

/// A leaf BSDF's description, with its precomputed tables.
#[derive(Clone, Debug)]
pub struct Leaf {
    desc: BsdfDesc,
    /// The coating of a smooth `plastic`.
    plastic: Option<PlasticParams>,
    /// The coating and tables of a `roughplastic`.
    rough_plastic: Option<Box<RoughPlasticParams>>,
    /// The BSDF itself when it is an untextured `diffuse` (most surfaces of most scenes), the same at every
    /// point, so that a hit copies it instead of evaluating the description.
    fixed_diffuse: Option<Diffuse>,
}

fn microfacet(k: MicrofacetKind) -> MicrofacetType {
    match k {
        MicrofacetKind::Beckmann => MicrofacetType::Beckmann,
        MicrofacetKind::Ggx => MicrofacetType::Ggx,
    }
}

/// Mean over the channels (and texels) of a parameter: what Mitsuba's `Texture::mean` gives, for the
/// plastics' lobe-sampling weights.
fn param_mean(p: &SpectrumParam, textures: &[Texture]) -> f32 {
    match p {
        SpectrumParam::Constant(c) => (c.x + c.y + c.z) / 3.0,
        SpectrumParam::Texture(t) => textures.get(*t as usize).map_or(0.0, |t| t.mean()),
    }
}

#[inline]
fn spectrum(p: &SpectrumParam, point: TexPoint, textures: &[Texture]) -> Vec3 {
    match p {
        SpectrumParam::Constant(c) => *c,
        SpectrumParam::Texture(t) => spectrum_of(*t, point, textures),
    }
}

#[inline]
/// The RGB value of texture `t` at `point` (black for a missing texture).
fn spectrum_of(t: u32, point: TexPoint, textures: &[Texture]) -> Vec3 {
    textures.get(t as usize).map_or(Vec3::ZERO, |t| t.eval_rgb(point))
}

fn scalar(p: &FloatParam, point: TexPoint, textures: &[Texture]) -> f32 {
    match p {
        FloatParam::Constant(c) => *c,
        FloatParam::Texture(t) => textures.get(*t as usize).map_or(0.0, |t| t.eval_mono(point)),
    }
}

impl Leaf {
    fn new(desc: &BsdfDesc, textures: &[Texture]) -> Self {
        let (mut plastic, mut rough_plastic) = (None, None);
        if let BsdfDesc::Plastic {
            rough,
            diffuse_reflectance,
            specular_reflectance,
            int_ior,
            ext_ior,
            nonlinear,
            sample_visible,
            ..
        } = desc
        {
            let eta = int_ior / ext_ior;
            let (dm, sm) = (param_mean(diffuse_reflectance, textures), param_mean(specular_reflectance, textures));
            match rough {
                None => plastic = Some(PlasticParams::new(eta, *nonlinear).with_texture_means(dm, sm)),
                Some((kind, alpha)) => {
                    rough_plastic = Some(Box::new(
                        RoughPlasticParams::new(microfacet(*kind), *alpha, eta, *sample_visible, *nonlinear)
                            .with_texture_means(dm, sm),
                    ))
                }
            }
        }
        let fixed_diffuse = match desc {
            BsdfDesc::Diffuse { reflectance: SpectrumParam::Constant(c) } => Some(Diffuse { reflectance: *c }),
            _ => None,
        };
        Leaf { desc: desc.clone(), plastic, rough_plastic, fixed_diffuse }
    }

    /// The local-frame BSDF at `point`.
    #[inline]
    fn at(&self, point: TexPoint, textures: &[Texture]) -> Bsdf<'_> {
        if let Some(d) = self.fixed_diffuse {
            return Bsdf::Diffuse(d);
        }
        let sp = |p: &SpectrumParam| spectrum(p, point, textures);
        let index = |eta: &Option<SpectrumParam>, k: &Option<SpectrumParam>| match (eta, k) {
            // Mitsuba's material "none": eta 0, k 1, reflectance 1 at every angle.
            (None, None) => (Vec3::ZERO, Vec3::ONE),
            (e, k) => (e.as_ref().map_or(Vec3::ZERO, sp), k.as_ref().map_or(Vec3::ONE, sp)),
        };
        match &self.desc {
            BsdfDesc::Diffuse { reflectance } => Bsdf::Diffuse(Diffuse { reflectance: sp(reflectance) }),
            BsdfDesc::Conductor { eta, k, specular_reflectance } => {
                let (eta, k) = index(eta, k);
                Bsdf::Conductor(Conductor { eta, k, specular_reflectance: sp(specular_reflectance) })
            }
            BsdfDesc::RoughConductor {
                distribution,
                alpha_u,
                alpha_v,
                eta,
                k,
                specular_reflectance,
                sample_visible,
                ..
            } => {
                let (eta, k) = index(eta, k);
                Bsdf::RoughConductor(RoughConductor {
                    distribution: microfacet(*distribution),
                    alpha_u: scalar(alpha_u, point, textures),
                    alpha_v: scalar(alpha_v, point, textures),
                    sample_visible: *sample_visible,
                    eta,
                    k,
                    specular_reflectance: sp(specular_reflectance),
                })
            }
            BsdfDesc::Dielectric { int_ior, ext_ior, specular_reflectance, specular_transmittance } => {
                Bsdf::Dielectric(Dielectric {
                    eta: int_ior / ext_ior,
                    specular_reflectance: sp(specular_reflectance),
                    specular_transmittance: sp(specular_transmittance),
                })
            }
            BsdfDesc::ThinDielectric { int_ior, ext_ior, specular_reflectance, specular_transmittance } => {
                Bsdf::ThinDielectric(ThinDielectric {
                    eta: int_ior / ext_ior,
                    specular_reflectance: sp(specular_reflectance),
                    specular_transmittance: sp(specular_transmittance),
                })
            }
            BsdfDesc::RoughDielectric {
                distribution,
                alpha_u,
                alpha_v,
                int_ior,
                ext_ior,
                specular_reflectance,
                specular_transmittance,
                sample_visible,
            } => Bsdf::RoughDielectric(RoughDielectric {
                distribution: microfacet(*distribution),
                alpha_u: scalar(alpha_u, point, textures),
                alpha_v: scalar(alpha_v, point, textures),
                sample_visible: *sample_visible,
                eta: int_ior / ext_ior,
                specular_reflectance: sp(specular_reflectance),
                specular_transmittance: sp(specular_transmittance),
            }),
            BsdfDesc::Plastic { diffuse_reflectance, specular_reflectance, .. } => {
                let (d, s) = (sp(diffuse_reflectance), sp(specular_reflectance));
                match (&self.plastic, &self.rough_plastic) {
                    (Some(p), _) => Bsdf::Plastic(Plastic::new(p, d, s)),
                    (None, Some(p)) => Bsdf::RoughPlastic(RoughPlastic::new(p, d, s)),
                    (None, None) => Bsdf::Diffuse(Diffuse { reflectance: d }),
                }
            }
            BsdfDesc::Principled(d) => {
                let f = |p: &FloatParam| scalar(p, point, textures);
                Bsdf::Principled(Principled {
                    base_color: sp(&d.base_color),
                    roughness: f(&d.roughness),
                    anisotropic: f(&d.anisotropic),
                    spec_trans: f(&d.spec_trans),
                    has_spec_trans: d.has_spec_trans,
                    sheen: f(&d.sheen),
                    sheen_tint: f(&d.sheen_tint),
                    flatness: f(&d.flatness),
                    spec_tint: f(&d.spec_tint),
                    metallic: f(&d.metallic),
                    clearcoat: f(&d.clearcoat),
                    clearcoat_gloss: f(&d.clearcoat_gloss),
                    eta: d.eta,
                    specular_rate: d.specular_rate,
                    clearcoat_rate: d.clearcoat_rate,
                    diffuse_rate: d.diffuse_rate,
                })
            }
            BsdfDesc::PrincipledThin(d) => {
                let f = |p: &FloatParam| scalar(p, point, textures);
                Bsdf::PrincipledThin(PrincipledThin {
                    base_color: sp(&d.base_color),
                    roughness: f(&d.roughness),
                    anisotropic: f(&d.anisotropic),
                    spec_trans: f(&d.spec_trans),
                    has_spec_trans: d.has_spec_trans,
                    diff_trans: if d.has_diff_trans { f(&d.diff_trans) / 2.0 } else { 0.0 },
                    has_diff_trans: d.has_diff_trans,
                    eta: f(&d.eta),
                    spec_tint: f(&d.spec_tint),
                    sheen: f(&d.sheen),
                    sheen_tint: f(&d.sheen_tint),
                    flatness: f(&d.flatness),
                    rates: d.rates,
                })
            }
            // Composites are never leaves (see PreparedBsdf::new).
            _ => Bsdf::Diffuse(Diffuse { reflectance: Vec3::ZERO }),
        }
    }
}

impl PreparedBsdf {
    /// Prepares a description (precomputing its tables; `textures` for the means some of them need).
    pub fn new(desc: &BsdfDesc, textures: &[Texture]) -> Self {
        let prep = |d: &BsdfDesc| Box::new(Self::new(d, textures));
        match desc {
            BsdfDesc::TwoSided { front, back } => {
                PreparedBsdf::TwoSided { front: prep(front), back: (back != front).then(|| prep(back)) }
            }
            BsdfDesc::Mask { opacity, bsdf } => PreparedBsdf::Mask { opacity: *opacity, inner: prep(bsdf) },
            BsdfDesc::Blend { weight, first, second } => {
                PreparedBsdf::Blend { weight: *weight, first: prep(first), second: prep(second) }
            }
            BsdfDesc::NormalMap { normalmap, flip_invalid_normals, use_shadowing_function, bsdf } => {
                PreparedBsdf::NormalMap {
                    normalmap: *normalmap,
                    flip: *flip_invalid_normals,
                    shadowing: *use_shadowing_function,
                    inner: prep(bsdf),
                }
            }
            BsdfDesc::BumpMap { texture, scale, flip_invalid_normals, use_shadowing_function, bsdf } => {
                PreparedBsdf::BumpMap {
                    texture: *texture,
                    scale: *scale,
                    flip: *flip_invalid_normals,
                    shadowing: *use_shadowing_function,
                    inner: prep(bsdf),
                }
            }
            BsdfDesc::Null => PreparedBsdf::Null,
            leaf => PreparedBsdf::Leaf(Leaf::new(leaf, textures)),
        }
    }

    /// The fraction of light that passes straight through the surface at `point` (Mitsuba's
    /// `eval_null_transmission`), for `wi` the direction towards where it goes in the local shading frame: 1
    /// for `null`, a thin dielectric's transmittance, a `mask`'s transparency, and blends and two-sided BSDFs of
    /// those; 0 for every other BSDF. What a shadow ray through participating media carries across a surface.
    pub fn null_transmission(&self, point: TexPoint, wi: Vec3, textures: &[Texture]) -> Vec3 {
        match self {
            PreparedBsdf::Null => Vec3::ONE,
            PreparedBsdf::Mask { opacity, inner } => {
                let o = scalar(opacity, point, textures).clamp(0.0, 1.0);
                Vec3::ONE - o * (Vec3::ONE - inner.null_transmission(point, wi, textures))
            }
            PreparedBsdf::Blend { weight, first, second } => {
                let w = scalar(weight, point, textures).clamp(0.0, 1.0);
                first.null_transmission(point, wi, textures) * (1.0 - w)
                    + second.null_transmission(point, wi, textures) * w
            }
            PreparedBsdf::TwoSided { front, back } => match back {
                Some(b) if wi.z < 0.0 => b.null_transmission(point, flip_z(wi), textures),
                _ => front.null_transmission(point, Vec3::new(wi.x, wi.y, wi.z.abs()), textures),
            },
            PreparedBsdf::NormalMap { inner, .. } | PreparedBsdf::BumpMap { inner, .. } => {
                inner.null_transmission(point, wi, textures)
            }
            PreparedBsdf::Leaf(l) => l.at(point, textures).eval_null_transmission(wi),
        }
    }

    /// The BSDF at texture coordinates `uv` of a surface whose geometry does not matter (a `bumpmap` there keeps
    /// the shading frame); a leaf's textures are looked up once here.
    #[inline]
    pub fn at<'a>(&'a self, uv: Vec2, textures: &'a [Texture]) -> SurfaceBsdf<'a> {
        self.at_point(uv.into(), None, textures)
    }

    /// The BSDF at surface point `si` with shading frame `frame` (`Frame::of(si)`), for the integrators.
    #[inline]
    pub fn at_surface<'a>(&'a self, si: &'a Interaction, frame: &'a Frame, textures: &'a [Texture]) -> SurfaceBsdf<'a> {
        self.at_point(si.tex_point(), Some((si, frame)), textures)
    }

    #[inline]
    fn at_point<'a>(
        &'a self,
        point: TexPoint,
        surface: Option<(&'a Interaction, &'a Frame)>,
        textures: &'a [Texture],
    ) -> SurfaceBsdf<'a> {
        match self {
            PreparedBsdf::Leaf(l) => SurfaceBsdf::Leaf(l.at(point, textures)),
            _ => SurfaceBsdf::Composite { prepared: self, point, surface, textures },
        }
    }
}

/// A prepared BSDF at one surface point, evaluated in the local shading frame (`z` the shading normal).
#[derive(Clone, Copy)]
pub enum SurfaceBsdf<'a> {
    /// A leaf, its parameters evaluated.
    Leaf(Bsdf<'a>),
    /// A composite, whose children are evaluated as needed.
    Composite {
        /// The composite.
        prepared: &'a PreparedBsdf,
        /// Where its textures are evaluated.
        point: TexPoint,
        /// The surface and its shading frame, for a `bumpmap` (children see the same, unperturbed, surface).
        surface: Option<(&'a Interaction, &'a Frame)>,
        /// The scene's textures.
        textures: &'a [Texture],
    },
}

#[inline]
fn flip_z(v: Vec3) -> Vec3 {
    Vec3::new(v.x, v.y, -v.z)
}

impl<'a> SurfaceBsdf<'a> {
    fn child(
        point: TexPoint,
        surface: Option<(&'a Interaction, &'a Frame)>,
        textures: &'a [Texture],
        p: &'a PreparedBsdf,
    ) -> SurfaceBsdf<'a> {
        p.at_point(point, surface, textures)
    }

    /// The lobes it has.
    pub fn lobes(&self) -> Lobes {
        let (prepared, point, surface, textures) = match *self {
            SurfaceBsdf::Leaf(b) => return b.lobes(),
            SurfaceBsdf::Composite { prepared, point, surface, textures } => (prepared, point, surface, textures),
        };
        let child = |p| Self::child(point, surface, textures, p).lobes();
        match prepared {
            PreparedBsdf::Leaf(l) => l.at(point, textures).lobes(),
            PreparedBsdf::TwoSided { front, back } => {
                let f = child(front);
                back.as_ref().map_or(f, |b| f | child(b))
            }
            PreparedBsdf::Mask { inner, .. } => child(inner) | Lobes::NULL,
            PreparedBsdf::NormalMap { inner, .. } | PreparedBsdf::BumpMap { inner, .. } => child(inner),
            PreparedBsdf::Blend { first, second, .. } => child(first) | child(second),
            PreparedBsdf::Null => Lobes::NULL,
        }
    }

    /// The diffuse reflectance seen from `wi` (see [`Bsdf::diffuse_reflectance`]): a `twosided` gives its side's,
    /// the composites that perturb or hide a BSDF their inner one's, a blend π times its value towards the
    /// normal (Mitsuba's default).
    pub fn diffuse_reflectance(&self, wi: Vec3) -> Vec3 {
        let (prepared, point, surface, textures) = match *self {
            SurfaceBsdf::Leaf(b) => return b.diffuse_reflectance(wi),
            SurfaceBsdf::Composite { prepared, point, surface, textures } => (prepared, point, surface, textures),
        };
        let child = |p| Self::child(point, surface, textures, p);
        match prepared {
            PreparedBsdf::Leaf(l) => l.at(point, textures).diffuse_reflectance(wi),
            PreparedBsdf::TwoSided { front, back } => match back {
                None => child(front).diffuse_reflectance(Vec3::new(wi.x, wi.y, wi.z.abs())),
                Some(b) if wi.z < 0.0 => child(b).diffuse_reflectance(flip_z(wi)),
                Some(_) => child(front).diffuse_reflectance(wi),
            },
            PreparedBsdf::Mask { inner, .. }
            | PreparedBsdf::NormalMap { inner, .. }
            | PreparedBsdf::BumpMap { inner, .. } => child(inner).diffuse_reflectance(wi),
            PreparedBsdf::Blend { .. } => self.eval(wi, Vec3::Z) * std::f32::consts::PI,
            PreparedBsdf::Null => Vec3::ZERO,
        }
    }

    /// BSDF times `|cos θo|` (see [`Bsdf::eval`]).
    pub fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        self.eval_pdf(wi, wo).0
    }

    /// Value (times the cosine) and density of `wo`.
    #[inline]
    pub fn eval_pdf(&self, wi: Vec3, wo: Vec3) -> (Vec3, f32) {
        match *self {
            SurfaceBsdf::Leaf(b) => b.eval_pdf(wi, wo),
            SurfaceBsdf::Composite { prepared, point, surface, textures } => {
                Self::composite_eval_pdf(prepared, point, surface, textures, wi, wo)
            }
        }
    }

    /// [`SurfaceBsdf::eval_pdf`] of a composite: out of line, so that the leaf's case, inlined into the
    /// integrators, stays as small as the leaf's own evaluation.
    #[inline(never)]
    fn composite_eval_pdf(
        prepared: &'a PreparedBsdf,
        point: TexPoint,
        surface: Option<(&'a Interaction, &'a Frame)>,
        textures: &'a [Texture],
        wi: Vec3,
        wo: Vec3,
    ) -> (Vec3, f32) {
        let child = |p| Self::child(point, surface, textures, p);
        match prepared {
            PreparedBsdf::Leaf(l) => l.at(point, textures).eval_pdf(wi, wo),
            PreparedBsdf::TwoSided { front, back } => match back {
                // One BSDF on both sides: mirror the pair onto the front side.
                None => {
                    let wo = if wi.z < 0.0 { flip_z(wo) } else { wo };
                    child(front).eval_pdf(Vec3::new(wi.x, wi.y, wi.z.abs()), wo)
                }
                Some(b) if wi.z < 0.0 => child(b).eval_pdf(flip_z(wi), flip_z(wo)),
                Some(_) if wi.z > 0.0 => child(front).eval_pdf(wi, wo),
                Some(_) => (Vec3::ZERO, 0.0),
            },
            PreparedBsdf::Mask { opacity, inner } => {
                let o = scalar(opacity, point, textures).clamp(0.0, 1.0);
                let (v, p) = child(inner).eval_pdf(wi, wo);
                (v * o, p * o)
            }
            PreparedBsdf::Blend { weight, first, second } => {
                let w = scalar(weight, point, textures).clamp(0.0, 1.0);
                let (v0, p0) = child(first).eval_pdf(wi, wo);
                let (v1, p1) = child(second).eval_pdf(wi, wo);
                (v0 * (1.0 - w) + v1 * w, p0 * (1.0 - w) + p1 * w)
            }
            PreparedBsdf::NormalMap { normalmap, flip, shadowing, inner } => {
                let Some(f) = tilted_frame(spectrum_of(*normalmap, point, textures), wi, *flip) else {
                    return (Vec3::ZERO, 0.0);
                };
                Self::tilted_eval_pdf(child(inner), &f, *shadowing, wi, wo)
            }
            PreparedBsdf::BumpMap { texture, scale, flip, shadowing, inner } => {
                let Some(f) = Self::bump_frame(*texture, *scale, *flip, point, surface, textures, wi) else {
                    return (Vec3::ZERO, 0.0);
                };
                Self::tilted_eval_pdf(child(inner), &f, *shadowing, wi, wo)
            }
            PreparedBsdf::Null => (Vec3::ZERO, 0.0),
        }
    }

    /// Draws `wo` for `wi` from `u1` (lobe choice) and `u2` (direction).
    #[inline]
    pub fn sample(&self, wi: Vec3, u1: f32, u2: Vec2) -> Option<BsdfSample> {
        match *self {
            SurfaceBsdf::Leaf(b) => b.sample(wi, u1, u2),
            SurfaceBsdf::Composite { prepared, point, surface, textures } => {
                Self::composite_sample(prepared, point, surface, textures, wi, u1, u2)
            }
        }
    }

    /// [`SurfaceBsdf::sample`] of a composite, out of line (see [`SurfaceBsdf::composite_eval_pdf`]).
    #[inline(never)]
    fn composite_sample(
        prepared: &'a PreparedBsdf,
        point: TexPoint,
        surface: Option<(&'a Interaction, &'a Frame)>,
        textures: &'a [Texture],
        wi: Vec3,
        u1: f32,
        u2: Vec2,
    ) -> Option<BsdfSample> {
        let child = |p| Self::child(point, surface, textures, p);
        match prepared {
            PreparedBsdf::Leaf(l) => l.at(point, textures).sample(wi, u1, u2),
            PreparedBsdf::TwoSided { front, back } => match back {
                None => {
                    let mut s = child(front).sample(Vec3::new(wi.x, wi.y, wi.z.abs()), u1, u2)?;
                    if wi.z < 0.0 {
                        s.wo = flip_z(s.wo);
                    }
                    Some(s)
                }
                Some(b) if wi.z < 0.0 => {
                    let mut s = child(b).sample(flip_z(wi), u1, u2)?;
                    s.wo = flip_z(s.wo);
                    Some(s)
                }
                Some(_) if wi.z > 0.0 => child(front).sample(wi, u1, u2),
                Some(_) => None,
            },
            PreparedBsdf::Mask { opacity, inner } => {
                let o = scalar(opacity, point, textures).clamp(0.0, 1.0);
                if u1 < o {
                    let mut s = child(inner).sample(wi, u1 / o, u2)?;
                    s.pdf *= o;
                    Some(s)
                } else {
                    Some(BsdfSample { wo: -wi, pdf: 1.0 - o, eta: 1.0, lobe: Lobes::NULL, weight: Vec3::ONE })
                }
            }
            PreparedBsdf::Blend { weight, first, second } => {
                let w = scalar(weight, point, textures).clamp(0.0, 1.0);
                let (chosen, other, pc, u1) =
                    if u1 > w { (first, second, 1.0 - w, (u1 - w) / (1.0 - w)) } else { (second, first, w, u1 / w) };
                let mut s = child(chosen).sample(wi, u1.min(ONE_MINUS_EPSILON), u2)?;
                // One-sample combination of both lobes' densities, as Mitsuba's blendbsdf. Mitsuba mixes them
                // for a delta lobe's sample too, its discrete probability taken as a density beside the other
                // lobe's: where a delta lobe is blended with a continuous one, that weighs the delta part down
                // by (w F + (1 − w) f) / ((w + (1 − w) p) F) instead of giving its value, which is not an
                // unbiased estimate but is Mitsuba's image; raylab follows it.
                let (vo, po) = child(other).eval_pdf(wi, s.wo);
                let value = s.weight * s.pdf * pc + vo * (1.0 - pc);
                let pdf = s.pdf * pc + po * (1.0 - pc);
                if pdf.is_nan() || pdf <= 0.0 {
                    return None;
                }
                s.weight = value / pdf;
                s.pdf = pdf;
                Some(s)
            }
            PreparedBsdf::NormalMap { normalmap, flip, shadowing, inner } => {
                let f = tilted_frame(spectrum_of(*normalmap, point, textures), wi, *flip)?;
                Self::tilted_sample(child(inner), &f, *shadowing, wi, u1, u2)
            }
            PreparedBsdf::BumpMap { texture, scale, flip, shadowing, inner } => {
                let f = Self::bump_frame(*texture, *scale, *flip, point, surface, textures, wi)?;
                Self::tilted_sample(child(inner), &f, *shadowing, wi, u1, u2)
            }
            PreparedBsdf::Null => {
                Some(BsdfSample { wo: -wi, pdf: 1.0, eta: 1.0, lobe: Lobes::NULL, weight: Vec3::ONE })
            }
        }
    }
}

impl<'a> SurfaceBsdf<'a> {
    /// The frame of a `bumpmap` at `point`: its texture's gradient scaled by `scale`, on the surface (the shading
    /// frame kept where the surface is not known).
    fn bump_frame(
        texture: u32,
        scale: f32,
        flip: bool,
        point: TexPoint,
        surface: Option<(&'a Interaction, &'a Frame)>,
        textures: &'a [Texture],
        wi: Vec3,
    ) -> Option<Frame> {
        let Some((si, shading)) = surface else { return Some(Frame::from_normal_and_tangent(Vec3::Z, Vec3::X)) };
        let grad = textures.get(texture as usize).map_or(Vec2::ZERO, |t| t.eval_1_grad(point.uv)) * scale;
        bumped_frame(grad, si, shading, wi, flip)
    }

    /// The value and density of `inner` in the tilted frame `f` of a `normalmap` or `bumpmap`, with the
    /// shadowing term: zero where the two frames see `wo` on different sides (a NaN product counts as
    /// different).
    fn tilted_eval_pdf(inner: SurfaceBsdf<'a>, f: &Frame, shadowing: bool, wi: Vec3, wo: Vec3) -> (Vec3, f32) {
        let tilted_wo = f.to_local(wo);
        let sides = wo.z * tilted_wo.z;
        if sides.is_nan() || sides <= 0.0 {
            return (Vec3::ZERO, 0.0);
        }
        let (v, p) = inner.eval_pdf(f.to_local(wi), tilted_wo);
        (if shadowing { v * terminator_shadowing(f.normal(), wo) } else { v }, p)
    }

    /// A sample of `inner` in the tilted frame `f`, taken back to the shading frame; none where the frames see
    /// it on different sides.
    fn tilted_sample(
        inner: SurfaceBsdf<'a>,
        f: &Frame,
        shadowing: bool,
        wi: Vec3,
        u1: f32,
        u2: Vec2,
    ) -> Option<BsdfSample> {
        let mut s = inner.sample(f.to_local(wi), u1, u2)?;
        let wo = f.to_world(s.wo);
        let sides = s.wo.z * wo.z;
        if s.weight == Vec3::ZERO || sides.is_nan() || sides <= 0.0 {
            return None;
        }
        s.wo = wo;
        if shadowing {
            s.weight *= terminator_shadowing(f.normal(), wo);
        }
        Some(s)
    }
}

/// The largest float below 1.
const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;
