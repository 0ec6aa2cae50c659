//! Stage 3, participating media: `homogeneous` (`sigma_t`, `albedo`, `scale`, `sample_emitters`, a nested
//! `phase`: `isotropic` or `hg` with `g`), as a shape's `interior` or `exterior` or the sensor's `medium`.

use super::build::Builder;
use super::props::{Obj, Props};
use crate::geometry::Vec3;
use crate::scene::error::LoadError;
use crate::scene::spectrum::SpectrumUse;
use crate::scene::{MediumDesc, PhaseDesc, ShapeMedia, SpectrumParam};

impl Builder<'_> {
    /// The medium given for parameter `name` of `p` (`interior`, `exterior`, or a sensor's `medium`), if any: its
    /// index in the scene's media, each medium node read once. Under `--lenient` an unsupported medium is
    /// vacuum.
    pub(super) fn medium_named(&mut self, p: &mut Props, name: &str) -> Result<Option<u32>, LoadError> {
        let Some(o) = p.object_named(name) else { return Ok(None) };
        self.medium(o, name)
    }

    /// The media on the two sides of a shape.
    pub(super) fn shape_media(&mut self, p: &mut Props) -> Result<ShapeMedia, LoadError> {
        Ok(ShapeMedia { interior: self.medium_named(p, "interior")?, exterior: self.medium_named(p, "exterior")? })
    }

    fn medium(&mut self, o: Obj, name: &str) -> Result<Option<u32>, LoadError> {
        if let Some(&i) = self.media.get(&o.node) {
            return Ok(Some(i));
        }
        let node = self.r.node(o.node);
        if node.tag != "medium" {
            return Err(self.r.node(o.at).error(format!(
                "{name} must be a medium, found <{}>",
                node.tag,
                name = crate::text::quote(name)
            )));
        }
        let ty = self.node_type(o.node)?;
        if ty != "homogeneous" {
            let e = node.error(format!(
                "unsupported medium type {ty} (supported: homogeneous; lenient: vacuum)",
                ty = crate::text::quote(ty)
            ));
            self.unsupported(e)?;
            return Ok(None);
        }
        let mut p = Props::new(self.r, o.node)?;
        let constant = |b: &mut Self, p: &mut Props, what: &str, usage, default: f32| -> Result<Vec3, LoadError> {
            match b.spectrum(p, what, usage)? {
                None => Ok(Vec3::splat(default)),
                Some(SpectrumParam::Constant(c)) => Ok(c),
                Some(SpectrumParam::Texture(_)) => {
                    Err(node.error(format!("a spatially varying {what} is not supported (a homogeneous medium)")))
                }
            }
        };
        let sigma_t = constant(self, &mut p, "sigma_t", SpectrumUse::Unbounded, 1.0)?;
        let albedo = constant(self, &mut p, "albedo", SpectrumUse::Reflectance, 0.75)?;
        let scale = p.float("scale")?.unwrap_or(1.0);
        if !(scale >= 0.0 && scale.is_finite()) {
            return Err(node.error(format!("the medium's scale {scale} must be finite and not negative")));
        }
        let sample_emitters = p.bool("sample_emitters")?.unwrap_or(true);
        // Mitsuba's switch between its spectral and grey free-flight sampling; both estimate the same image.
        let _ = p.bool("has_spectral_extinction")?;
        let phases = p.objects("phase");
        let phase = match self.at_most_one(phases, "<phase> in a medium")? {
            None => PhaseDesc::Isotropic,
            Some(ph) => self.phase(ph)?,
        };
        self.finish(&p)?;
        let i = self.scene.media.len() as u32;
        self.scene.media.push(MediumDesc { sigma_t: sigma_t * scale, albedo, phase, sample_emitters });
        self.media.insert(o.node, i);
        Ok(Some(i))
    }

    fn phase(&mut self, o: Obj) -> Result<PhaseDesc, LoadError> {
        let node = self.r.node(o.node);
        let ty = self.node_type(o.node)?;
        let mut p = Props::new(self.r, o.node)?;
        let phase = match ty {
            "isotropic" => PhaseDesc::Isotropic,
            "hg" => {
                let g = p.float("g")?.unwrap_or(0.8);
                if !(g > -1.0 && g < 1.0) {
                    return Err(node.error(format!("hg's g {g} must be strictly between -1 and 1")));
                }
                PhaseDesc::HenyeyGreenstein { g }
            }
            _ => {
                let e = node.error(format!(
                    "unsupported phase function {ty} (supported: isotropic, hg; lenient: isotropic)",
                    ty = crate::text::quote(ty)
                ));
                self.unsupported(e)?;
                PhaseDesc::Isotropic
            }
        };
        self.finish(&p)?;
        Ok(phase)
    }
}
