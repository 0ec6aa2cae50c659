//! Stage 3, BSDFs: one Mitsuba BSDF plugin to one [`BsdfDesc`], with Mitsuba's parameter names and defaults.

use super::build::Builder;
use super::props::Props;
use crate::geometry::Vec3;
use crate::scene::error::LoadError;
use crate::scene::spectrum::SpectrumUse;
use crate::scene::{
    BsdfDesc, FloatParam, Material, MicrofacetKind, PhongHint, PrincipledDesc, PrincipledThinDesc, ShapeMedia,
    SpectrumParam,
};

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
            Some((s, n)) => crate::bsdf::dielectric_ior(s.trim()).ok_or_else(|| {
                let names: Vec<&str> = crate::bsdf::fresnel::DIELECTRIC_IOR.iter().map(|e| e.0).collect();
                n.error(format!(
                    "unknown index of refraction {s} (a number, or one of: {})",
                    names.join(", "),
                    s = crate::text::quote(&s)
                ))
            }),
        }
    }

    fn reflectance(&mut self, p: &mut Props, name: &str, default: f32) -> Result<SpectrumParam, LoadError> {
        Ok(self.spectrum(p, name, SpectrumUse::Reflectance)?.unwrap_or(SpectrumParam::Constant(Vec3::splat(default))))
    }

    /// A conductor's `eta` and `k`, from `material` (a name, or "none") or given directly.
    fn conductor_index(&mut self, p: &mut Props) -> Result<(Option<SpectrumParam>, Option<SpectrumParam>), LoadError> {
        let material = p.string("material")?;
        let eta = self.spectrum_signed(p, "eta", SpectrumUse::Unbounded, true)?;
        let k = self.spectrum_signed(p, "k", SpectrumUse::Unbounded, true)?;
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
        let desc = match ty {
            "diffuse" => BsdfDesc::Diffuse { reflectance: self.reflectance(&mut p, "reflectance", 0.5)? },
            "conductor" | "roughconductor" => self.conductor(&mut p, ty == "roughconductor")?,
            "dielectric" | "thindielectric" | "roughdielectric" => self.dielectric(&mut p, ty)?,
            "plastic" | "roughplastic" => self.plastic(&mut p, ty == "roughplastic")?,
            "twosided" | "mask" | "blendbsdf" => self.composite(&mut p, ty, depth)?,
            "normalmap" => self.normal_map(&mut p, depth)?,
            "bumpmap" => self.bump_map(&mut p, depth)?,
            "principled" => self.principled(&mut p)?,
            "principledthin" => self.principled_thin(&mut p)?,
            "null" => BsdfDesc::Null,
            _ => {
                let ty = crate::text::quote(ty);
                self.unsupported(node.error(format!("unsupported bsdf type {ty} (lenient: diffuse 0.5)")))?;
                return Ok(BsdfDesc::default_diffuse());
            }
        };
        self.finish(&p)?;
        self.bsdfs.insert(i, desc.clone());
        Ok(desc)
    }

    /// `conductor` or `roughconductor`.
    fn conductor(&mut self, p: &mut Props, rough: bool) -> Result<BsdfDesc, LoadError> {
        let (eta, k) = self.conductor_index(p)?;
        let specular_reflectance = self.reflectance(p, "specular_reflectance", 1.0)?;
        if !rough {
            return Ok(BsdfDesc::Conductor { eta, k, specular_reflectance });
        }
        let distribution = self.distribution(p)?;
        let (alpha_u, alpha_v) = self.roughness(p)?;
        let sample_visible = p.bool("sample_visible")?.unwrap_or(true);
        let phong = self.phong_hint(p)?;
        Ok(BsdfDesc::RoughConductor {
            distribution,
            alpha_u,
            alpha_v,
            eta,
            k,
            specular_reflectance,
            sample_visible,
            phong,
        })
    }

    /// `dielectric`, `thindielectric` or `roughdielectric`.
    fn dielectric(&mut self, p: &mut Props, ty: &str) -> Result<BsdfDesc, LoadError> {
        let int_ior = self.ior(p, "int_ior", 1.5046)?;
        let ext_ior = self.ior(p, "ext_ior", 1.000277)?;
        let specular_reflectance = self.reflectance(p, "specular_reflectance", 1.0)?;
        let specular_transmittance = self.reflectance(p, "specular_transmittance", 1.0)?;
        Ok(match ty {
            "dielectric" => BsdfDesc::Dielectric { int_ior, ext_ior, specular_reflectance, specular_transmittance },
            "thindielectric" => {
                BsdfDesc::ThinDielectric { int_ior, ext_ior, specular_reflectance, specular_transmittance }
            }
            _ => {
                let distribution = self.distribution(p)?;
                let (alpha_u, alpha_v) = self.roughness(p)?;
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
        })
    }

    /// `plastic` or `roughplastic`.
    fn plastic(&mut self, p: &mut Props, rough: bool) -> Result<BsdfDesc, LoadError> {
        let diffuse_reflectance = self.reflectance(p, "diffuse_reflectance", 0.5)?;
        let specular_reflectance = self.reflectance(p, "specular_reflectance", 1.0)?;
        let int_ior = self.ior(p, "int_ior", 1.49)?;
        let ext_ior = self.ior(p, "ext_ior", 1.000277)?;
        let nonlinear = p.bool("nonlinear")?.unwrap_or(false);
        let (rough, sample_visible) = if rough {
            let distribution = self.distribution(p)?;
            let alpha = p.float("alpha")?.unwrap_or(0.1);
            if alpha <= 0.0 {
                return Err(p.owner().error(format!("alpha {alpha} must be positive")));
            }
            (Some((distribution, alpha)), p.bool("sample_visible")?.unwrap_or(true))
        } else {
            (None, true)
        };
        let phong = self.phong_hint(p)?;
        Ok(BsdfDesc::Plastic {
            rough,
            diffuse_reflectance,
            specular_reflectance,
            int_ior,
            ext_ior,
            nonlinear,
            sample_visible,
            phong,
        })
    }

    /// `twosided`, `mask` or `blendbsdf`, whose nested bsdfs are read at `depth + 1`.
    fn composite(&mut self, p: &mut Props, ty: &str, depth: u32) -> Result<BsdfDesc, LoadError> {
        let node = p.owner();
        let fraction = |b: &mut Self, p: &mut Props, name: &str| -> Result<FloatParam, LoadError> {
            let x = b.float_param(p, name)?.unwrap_or(FloatParam::Constant(0.5));
            if let FloatParam::Constant(x) = x
                && !(0.0..=1.0).contains(&x)
            {
                return Err(node.error(format!("{name} {x} must be between 0 and 1")));
            }
            Ok(x)
        };
        let amount = match ty {
            "mask" => Some(fraction(self, p, "opacity")?),
            "blendbsdf" => Some(fraction(self, p, "weight")?),
            _ => None,
        };
        let inner: Vec<BsdfDesc> =
            p.objects("bsdf").iter().map(|o| self.bsdf(o.node, depth + 1)).collect::<Result<_, _>>()?;
        let boxed = |i: usize| Box::new(inner[i].clone());
        Ok(match (ty, inner.len(), amount) {
            ("twosided", 1, _) => BsdfDesc::TwoSided { front: boxed(0), back: boxed(0) },
            ("twosided", 2, _) => BsdfDesc::TwoSided { front: boxed(0), back: boxed(1) },
            ("mask", 1, Some(opacity)) => BsdfDesc::Mask { opacity, bsdf: boxed(0) },
            ("blendbsdf", 2, Some(weight)) => BsdfDesc::Blend { weight, first: boxed(0), second: boxed(1) },
            ("twosided", ..) => return Err(node.error("twosided takes one or two nested bsdfs")),
            ("mask", ..) => return Err(node.error("mask takes one nested bsdf")),
            _ => return Err(node.error("blendbsdf takes two nested bsdfs")),
        })
    }

    /// `normalmap`: one nested bsdf, read at `depth + 1`, and the `normalmap` texture (Mitsuba requires both).
    fn normal_map(&mut self, p: &mut Props, depth: u32) -> Result<BsdfDesc, LoadError> {
        let node = p.owner();
        let Some(map) = p.object_named("normalmap") else {
            return Err(node.error("normalmap needs a texture named normalmap"));
        };
        let normalmap = match self.texture(map, "normalmap")? {
            Some(i) => i,
            None => return Err(node.error("normalmap needs a texture named normalmap")),
        };
        let flip_invalid_normals = p.bool("flip_invalid_normals")?.unwrap_or(true);
        let use_shadowing_function = p.bool("use_shadowing_function")?.unwrap_or(true);
        let inner = p.objects("bsdf");
        let [b] = inner.as_slice() else { return Err(node.error("normalmap takes one nested bsdf")) };
        let bsdf = Box::new(self.bsdf(b.node, depth + 1)?);
        Ok(BsdfDesc::NormalMap { normalmap, flip_invalid_normals, use_shadowing_function, bsdf })
    }

    /// `principled`, with Mitsuba's parameters: `eta` or `specular` (not both; with transmission an `eta` of 1
    /// becomes 1.001 and a `specular` of 0 becomes 0.001, as in Mitsuba).
    fn principled(&mut self, p: &mut Props) -> Result<BsdfDesc, LoadError> {
        let owner = p.owner();
        let given_spec_trans = self.float_param(p, "spec_trans")?;
        // Mitsuba's `get_flag`: given, and not the number 0.
        let has_spec_trans = !matches!(given_spec_trans, None | Some(FloatParam::Constant(0.0)));
        let spec_trans = given_spec_trans.unwrap_or(FloatParam::Constant(0.0));
        let f = |b: &mut Self, p: &mut Props, name: &str, default: f32| -> Result<FloatParam, LoadError> {
            Ok(b.float_param(p, name)?.unwrap_or(FloatParam::Constant(default)))
        };
        let roughness = f(self, p, "roughness", 0.5)?;
        let anisotropic = f(self, p, "anisotropic", 0.0)?;
        let sheen = f(self, p, "sheen", 0.0)?;
        let sheen_tint = f(self, p, "sheen_tint", 0.0)?;
        let flatness = f(self, p, "flatness", 0.0)?;
        let spec_tint = f(self, p, "spec_tint", 0.0)?;
        let metallic = f(self, p, "metallic", 0.0)?;
        let clearcoat = f(self, p, "clearcoat", 0.0)?;
        let clearcoat_gloss = f(self, p, "clearcoat_gloss", 0.0)?;
        let base_color = self.reflectance(p, "base_color", 0.5)?;
        let eta = match (p.float("eta")?, p.float("specular")?) {
            (Some(_), Some(_)) => return Err(owner.error("principled takes eta or specular, not both")),
            (Some(eta), None) => {
                if eta <= 0.0 {
                    return Err(owner.error(format!("principled eta {eta} must be positive")));
                }
                if has_spec_trans && eta == 1.0 { 1.001 } else { eta }
            }
            (None, specular) => {
                let s = specular.unwrap_or(0.5);
                if !(0.0..12.5).contains(&s) {
                    return Err(owner.error(format!("principled specular {s} must be in [0, 12.5)")));
                }
                let s = if has_spec_trans && s == 0.0 { 1e-3 } else { s };
                2.0 / (1.0 - (0.08 * s).sqrt()) - 1.0
            }
        };
        let mut rate = |name: &str| -> Result<f32, LoadError> {
            let r = p.float(name)?.unwrap_or(1.0);
            if r < 0.0 {
                return Err(owner.error(format!("{name} {r} must not be negative")));
            }
            Ok(r)
        };
        let specular_rate = rate("main_specular_sampling_rate")?;
        let clearcoat_rate = rate("clearcoat_sampling_rate")?;
        let diffuse_rate = rate("diffuse_reflectance_sampling_rate")?;
        Ok(BsdfDesc::Principled(Box::new(PrincipledDesc {
            base_color,
            roughness,
            anisotropic,
            spec_trans,
            has_spec_trans,
            sheen,
            sheen_tint,
            flatness,
            spec_tint,
            metallic,
            clearcoat,
            clearcoat_gloss,
            eta,
            specular_rate,
            clearcoat_rate,
            diffuse_rate,
        })))
    }

    /// `principledthin`, with Mitsuba's parameters.
    fn principled_thin(&mut self, p: &mut Props) -> Result<BsdfDesc, LoadError> {
        let owner = p.owner();
        let f = |b: &mut Self, p: &mut Props, name: &str, default: f32| -> Result<(FloatParam, bool), LoadError> {
            let given = b.float_param(p, name)?;
            // Mitsuba's `get_flag`: given, and not the number 0.
            let has = !matches!(given, None | Some(FloatParam::Constant(0.0)));
            Ok((given.unwrap_or(FloatParam::Constant(default)), has))
        };
        let (spec_trans, has_spec_trans) = f(self, p, "spec_trans", 0.0)?;
        let (diff_trans, has_diff_trans) = f(self, p, "diff_trans", 0.0)?;
        let (roughness, _) = f(self, p, "roughness", 0.5)?;
        let (anisotropic, _) = f(self, p, "anisotropic", 0.0)?;
        let (eta, _) = f(self, p, "eta", 1.5)?;
        if let FloatParam::Constant(e) = eta
            && e <= 0.0
        {
            return Err(owner.error(format!("principledthin eta {e} must be positive")));
        }
        let (spec_tint, _) = f(self, p, "spec_tint", 0.0)?;
        let (sheen, _) = f(self, p, "sheen", 0.0)?;
        let (sheen_tint, _) = f(self, p, "sheen_tint", 0.0)?;
        let (flatness, _) = f(self, p, "flatness", 0.0)?;
        let base_color = self.reflectance(p, "base_color", 0.5)?;
        let mut rates = [1.0f32; 4];
        for (r, name) in rates.iter_mut().zip([
            "specular_reflectance_sampling_rate",
            "specular_transmittance_sampling_rate",
            "diffuse_reflectance_sampling_rate",
            "diffuse_transmittance_sampling_rate",
        ]) {
            *r = p.float(name)?.unwrap_or(1.0);
            if *r < 0.0 {
                return Err(owner.error(format!("{name} {r} must not be negative")));
            }
        }
        Ok(BsdfDesc::PrincipledThin(Box::new(PrincipledThinDesc {
            base_color,
            roughness,
            anisotropic,
            spec_trans,
            has_spec_trans,
            diff_trans,
            has_diff_trans,
            eta,
            spec_tint,
            sheen,
            sheen_tint,
            flatness,
            rates,
        })))
    }

    /// `bumpmap`: one nested bsdf, read at `depth + 1`, and one texture of any name (Mitsuba requires both).
    fn bump_map(&mut self, p: &mut Props, depth: u32) -> Result<BsdfDesc, LoadError> {
        let node = p.owner();
        let textures = p.objects("texture");
        let [t] = textures.as_slice() else { return Err(node.error("bumpmap takes one nested texture")) };
        let Some(texture) = self.texture(*t, "bumpmap texture")? else {
            return Err(node.error("bumpmap takes one nested texture"));
        };
        let scale = p.float("scale")?.unwrap_or(1.0);
        let flip_invalid_normals = p.bool("flip_invalid_normals")?.unwrap_or(true);
        let use_shadowing_function = p.bool("use_shadowing_function")?.unwrap_or(true);
        let inner = p.objects("bsdf");
        let [b] = inner.as_slice() else { return Err(node.error("bumpmap takes one nested bsdf")) };
        let bsdf = Box::new(self.bsdf(b.node, depth + 1)?);
        Ok(BsdfDesc::BumpMap { texture, scale, flip_invalid_normals, use_shadowing_function, bsdf })
    }

    /// The index of the material for bsdf node `bsdf` emitting `emission` (a radiance and the texture that
    /// multiplies it) between `media`. Without a bsdf, Mitsuba's default (`Shape`'s constructor): diffuse 0.5,
    /// or diffuse 0 on an area light, whose surface then only emits.
    pub(super) fn material(
        &mut self,
        bsdf: Option<usize>,
        emission: Option<(Vec3, Option<u32>)>,
        media: ShapeMedia,
    ) -> Result<u32, LoadError> {
        let key = (bsdf, emission.map(|(e, t)| (e.to_array().map(f32::to_bits), t)), media);
        if let Some(&m) = self.materials.get(&key) {
            return Ok(m);
        }
        let bsdf = match (bsdf, emission) {
            (Some(b), _) => self.bsdf(b, 0)?,
            (None, None) => BsdfDesc::default_diffuse(),
            (None, Some(_)) => BsdfDesc::Diffuse { reflectance: Vec3::ZERO.into() },
        };
        let (emission, emission_texture) = (emission.map(|e| e.0), emission.and_then(|e| e.1));
        let idx = self.scene.add_material(Material { bsdf, emission, emission_texture, media });
        self.materials.insert(key, idx);
        Ok(idx)
    }
}
