//! Stage 3, BSDFs: one Mitsuba BSDF plugin to one [`BsdfDesc`], with Mitsuba's parameter names and defaults.

use super::build::Builder;
use super::props::Props;
use crate::geometry::Vec3;
use crate::scene::error::LoadError;
use crate::scene::spectrum::SpectrumUse;
use crate::scene::{BsdfDesc, FloatParam, Material, MicrofacetKind, PhongHint, SpectrumParam};

/// Mitsuba's named indices of refraction (its `ior.h` table).
pub const IOR_TABLE: &[(&str, f32)] = &[
    ("vacuum", 1.0),
    ("helium", 1.00004),
    ("hydrogen", 1.00013),
    ("air", 1.000277),
    ("carbon dioxide", 1.00045),
    ("water", 1.3330),
    ("acetone", 1.36),
    ("ethanol", 1.361),
    ("carbon tetrachloride", 1.461),
    ("glycerol", 1.4729),
    ("benzene", 1.501),
    ("silicone oil", 1.52045),
    ("bromine", 1.661),
    ("water ice", 1.31),
    ("fused quartz", 1.458),
    ("pyrex", 1.470),
    ("acrylic glass", 1.49),
    ("polypropylene", 1.49),
    ("bk7", 1.5046),
    ("sodium chloride", 1.544),
    ("amber", 1.55),
    ("pet", 1.5750),
    ("diamond", 2.419),
];

/// Nesting depth of composite BSDFs (twosided, mask, blendbsdf) beyond which a file is refused.
const MAX_NESTING: u32 = 16;

/// The (η, k) of one of Mitsuba's named conductors, in RGB ("none" is handled by the caller).
fn conductor_named(name: &str) -> Option<(Vec3, Vec3)> {
    crate::bsdf::conductor_ior(name)
}

impl Builder<'_> {
    fn ior(&mut self, p: &mut Props, name: &str, default: f32) -> Result<f32, LoadError> {
        if p.tag_of(name) != Some("string")
            && let Some(v) = p.float(name)?
        {
            if v <= 0.0 {
                return Err(p.owner().error(format!("{name} must be positive")));
            }
            return Ok(v);
        }
        match p.string(name)? {
            None => Ok(default),
            Some((s, n)) => {
                IOR_TABLE.iter().find(|(k, _)| k.eq_ignore_ascii_case(s.trim())).map(|&(_, v)| v).ok_or_else(|| {
                    let names: Vec<&str> = IOR_TABLE.iter().map(|e| e.0).collect();
                    n.error(format!(
                        "unknown index of refraction {s} (a number, or one of: {})",
                        names.join(", "),
                        s = crate::text::quote(&s)
                    ))
                })
            }
        }
    }

    fn reflectance(&mut self, p: &mut Props, name: &str, default: f32) -> Result<SpectrumParam, LoadError> {
        Ok(self.spectrum(p, name, SpectrumUse::Reflectance)?.unwrap_or(SpectrumParam::Constant(Vec3::splat(default))))
    }

    /// A conductor's `eta` and `k`, from `material` (a name, or "none") or given directly.
    fn conductor_index(&mut self, p: &mut Props) -> Result<(Option<SpectrumParam>, Option<SpectrumParam>), LoadError> {
        let material = p.string("material")?;
        let eta = self.spectrum(p, "eta", SpectrumUse::Unbounded)?;
        let k = self.spectrum(p, "k", SpectrumUse::Unbounded)?;
        match material {
            Some((_, n)) if eta.is_some() || k.is_some() => Err(n.error("give either material or eta and k, not both")),
            Some((m, _)) if m == "none" => Ok((None, None)),
            Some((m, n)) => match conductor_named(&m) {
                Some((e, k)) => Ok((Some(e.into()), Some(k.into()))),
                None => {
                    let names = crate::bsdf::conductor_names().collect::<Vec<_>>().join(", ");
                    Err(n.error(format!(
                        "unknown conductor material {m} (valid: none, {names})",
                        m = crate::text::quote(&m)
                    )))
                }
            },
            // Mitsuba's default, material "none": eta 0 and k 1, a perfect mirror.
            None if eta.is_none() && k.is_none() => Ok((None, None)),
            None => Ok((eta.or(Some(Vec3::ZERO.into())), k.or(Some(Vec3::ONE.into())))),
        }
    }

    fn distribution(&mut self, p: &mut Props) -> Result<MicrofacetKind, LoadError> {
        match p.string("distribution")? {
            None => Ok(MicrofacetKind::Beckmann),
            Some((d, n)) => match d.as_str() {
                "beckmann" => Ok(MicrofacetKind::Beckmann),
                "ggx" => Ok(MicrofacetKind::Ggx),
                _ => Err(n.error(format!("bad distribution {d} (beckmann or ggx)", d = crate::text::quote(&d)))),
            },
        }
    }

    /// `alpha`, or `alpha_u` and `alpha_v` (default 0.1 each).
    fn roughness(&mut self, p: &mut Props) -> Result<(FloatParam, FloatParam), LoadError> {
        let a = self.float_param(p, "alpha")?;
        let u = self.float_param(p, "alpha_u")?;
        let v = self.float_param(p, "alpha_v")?;
        let owner = p.owner();
        let pair = match (a, u, v) {
            (Some(_), Some(_), _) | (Some(_), _, Some(_)) => {
                return Err(owner.error("give either alpha or alpha_u and alpha_v, not both"));
            }
            (Some(a), None, None) => (a, a),
            (None, Some(u), Some(v)) => (u, v),
            (None, None, None) => (FloatParam::Constant(0.1), FloatParam::Constant(0.1)),
            _ => return Err(owner.error("alpha_u and alpha_v must be given together")),
        };
        for x in [pair.0, pair.1] {
            if let FloatParam::Constant(x) = x
                && x <= 0.0
            {
                return Err(owner.error(format!("roughness {x} must be positive")));
            }
        }
        Ok(pair)
    }

    fn phong_hint(&mut self, p: &mut Props) -> Result<PhongHint, LoadError> {
        let hint = PhongHint { specular: p.float("raylab_specular")?, shininess: p.float("raylab_shininess")? };
        if hint.specular.is_some_and(|s| s < 0.0) || hint.shininess.is_some_and(|s| s < 0.0) {
            return Err(p.owner().error("raylab_specular and raylab_shininess must not be negative"));
        }
        Ok(hint)
    }

    /// The description of bsdf node `i`.
    pub(super) fn bsdf(&mut self, i: usize, depth: u32) -> Result<BsdfDesc, LoadError> {
        if let Some(b) = self.bsdfs.get(&i) {
            return Ok(b.clone());
        }
        let ty = self.node_type(i)?;
        let node = self.r.node(i);
        if depth > MAX_NESTING {
            return Err(node.error(format!("bsdfs nested more than {MAX_NESTING} deep")));
        }
        let mut p = Props::new(self.r, i)?;
        let nested = |b: &mut Self, p: &mut Props, what: &str| -> Result<Vec<BsdfDesc>, LoadError> {
            let inner = p.objects("bsdf");
            if inner.is_empty() {
                return Err(node.error(format!("{ty} needs {what}")));
            }
            inner.iter().map(|o| b.bsdf(o.node, depth + 1)).collect()
        };
        let desc =
            match ty {
                "diffuse" => BsdfDesc::Diffuse { reflectance: self.reflectance(&mut p, "reflectance", 0.5)? },
                "conductor" => {
                    let (eta, k) = self.conductor_index(&mut p)?;
                    let specular_reflectance = self.reflectance(&mut p, "specular_reflectance", 1.0)?;
                    BsdfDesc::Conductor { eta, k, specular_reflectance }
                }
                "roughconductor" => {
                    let (eta, k) = self.conductor_index(&mut p)?;
                    let specular_reflectance = self.reflectance(&mut p, "specular_reflectance", 1.0)?;
                    let distribution = self.distribution(&mut p)?;
                    let (alpha_u, alpha_v) = self.roughness(&mut p)?;
                    let sample_visible = p.bool("sample_visible")?.unwrap_or(true);
                    let phong = self.phong_hint(&mut p)?;
                    BsdfDesc::RoughConductor {
                        distribution,
                        alpha_u,
                        alpha_v,
                        eta,
                        k,
                        specular_reflectance,
                        sample_visible,
                        phong,
                    }
                }
                "dielectric" | "thindielectric" | "roughdielectric" => {
                    let int_ior = self.ior(&mut p, "int_ior", 1.5046)?;
                    let ext_ior = self.ior(&mut p, "ext_ior", 1.000277)?;
                    let specular_reflectance = self.reflectance(&mut p, "specular_reflectance", 1.0)?;
                    let specular_transmittance = self.reflectance(&mut p, "specular_transmittance", 1.0)?;
                    match ty {
                        "dielectric" => {
                            BsdfDesc::Dielectric { int_ior, ext_ior, specular_reflectance, specular_transmittance }
                        }
                        "thindielectric" => {
                            BsdfDesc::ThinDielectric { int_ior, ext_ior, specular_reflectance, specular_transmittance }
                        }
                        _ => {
                            let distribution = self.distribution(&mut p)?;
                            let (alpha_u, alpha_v) = self.roughness(&mut p)?;
                            let sample_visible = p.bool("sample_visible")?.unwrap_or(true);
                            BsdfDesc::RoughDielectric {
                                distribution,
                                alpha_u,
                                alpha_v,
                                int_ior,
                                ext_ior,
                                specular_reflectance,
                                specular_transmittance,
                                sample_visible,
                            }
                        }
                    }
                }
                "plastic" | "roughplastic" => {
                    let diffuse_reflectance = self.reflectance(&mut p, "diffuse_reflectance", 0.5)?;
                    let specular_reflectance = self.reflectance(&mut p, "specular_reflectance", 1.0)?;
                    let int_ior = self.ior(&mut p, "int_ior", 1.49)?;
                    let ext_ior = self.ior(&mut p, "ext_ior", 1.000277)?;
                    let nonlinear = p.bool("nonlinear")?.unwrap_or(false);
                    let (rough, sample_visible) = if ty == "roughplastic" {
                        let distribution = self.distribution(&mut p)?;
                        let alpha = p.float("alpha")?.unwrap_or(0.1);
                        if alpha <= 0.0 {
                            return Err(node.error(format!("alpha {alpha} must be positive")));
                        }
                        (Some((distribution, alpha)), p.bool("sample_visible")?.unwrap_or(true))
                    } else {
                        (None, true)
                    };
                    let phong = self.phong_hint(&mut p)?;
                    BsdfDesc::Plastic {
                        rough,
                        diffuse_reflectance,
                        specular_reflectance,
                        int_ior,
                        ext_ior,
                        nonlinear,
                        sample_visible,
                        phong,
                    }
                }
                "twosided" => {
                    let inner = nested(self, &mut p, "one or two nested bsdfs")?;
                    match inner.len() {
                        1 => BsdfDesc::TwoSided { front: Box::new(inner[0].clone()), back: Box::new(inner[0].clone()) },
                        2 => BsdfDesc::TwoSided { front: Box::new(inner[0].clone()), back: Box::new(inner[1].clone()) },
                        _ => return Err(node.error("twosided takes one or two nested bsdfs")),
                    }
                }
                "mask" => {
                    let opacity = self.float_param(&mut p, "opacity")?.unwrap_or(FloatParam::Constant(0.5));
                    if let FloatParam::Constant(o) = opacity
                        && !(0.0..=1.0).contains(&o)
                    {
                        return Err(node.error(format!("opacity {o} must be between 0 and 1")));
                    }
                    let inner = nested(self, &mut p, "a nested bsdf")?;
                    if inner.len() != 1 {
                        return Err(node.error("mask takes one nested bsdf"));
                    }
                    BsdfDesc::Mask { opacity, bsdf: Box::new(inner[0].clone()) }
                }
                "blendbsdf" => {
                    let weight = self.float_param(&mut p, "weight")?.unwrap_or(FloatParam::Constant(0.5));
                    if let FloatParam::Constant(w) = weight
                        && !(0.0..=1.0).contains(&w)
                    {
                        return Err(node.error(format!("weight {w} must be between 0 and 1")));
                    }
                    let inner = nested(self, &mut p, "two nested bsdfs")?;
                    if inner.len() != 2 {
                        return Err(node.error("blendbsdf takes two nested bsdfs"));
                    }
                    BsdfDesc::Blend { weight, first: Box::new(inner[0].clone()), second: Box::new(inner[1].clone()) }
                }
                "null" => BsdfDesc::Null,
                _ => {
                    self.unsupported(node.error(format!(
                        "unsupported bsdf type {ty} (lenient: diffuse 0.5)",
                        ty = crate::text::quote(ty)
                    )))?;
                    return Ok(BsdfDesc::default_diffuse());
                }
            };
        self.finish(&p)?;
        self.bsdfs.insert(i, desc.clone());
        Ok(desc)
    }

    /// The index of the material for bsdf node `bsdf` (None: Mitsuba's default diffuse 0.5) emitting
    /// `emission`.
    pub(super) fn material(&mut self, bsdf: Option<usize>, emission: Option<Vec3>) -> Result<u32, LoadError> {
        let key = (bsdf, emission.map(|e| e.to_array().map(f32::to_bits)));
        if let Some(&m) = self.materials.get(&key) {
            return Ok(m);
        }
        let bsdf = match bsdf {
            Some(b) => self.bsdf(b, 0)?,
            None => BsdfDesc::default_diffuse(),
        };
        let idx = self.scene.add_material(Material { bsdf, emission });
        self.materials.insert(key, idx);
        Ok(idx)
    }
}
