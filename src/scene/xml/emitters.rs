//! Stage 3, emitters that are not shapes: `point`, `spot`, `directional`, `constant`, `envmap` and `projector`.

use super::build::Builder;
use super::props::{Obj, Props};
use super::resolve::Node;
use crate::geometry::Vec3;
use crate::scene::error::LoadError;
use crate::scene::spectrum::SpectrumUse;
use crate::scene::{EmitterDesc, SpectrumParam, Texture};
use crate::texture::{BitmapParams, StorageFormat};
use glam::{Mat4, Vec3 as V3};

impl Builder<'_> {
    /// A colour of an emitter (default 1 in every channel, as Mitsuba's RGB variants).
    fn emitted(&mut self, p: &mut Props, name: &str) -> Result<Vec3, LoadError> {
        let c = self.spectrum(p, name, SpectrumUse::Emission)?;
        self.constant_emission(c, name, p.owner())
    }

    /// An emitted colour raylab keeps constant (every emitter's but a mesh's area light's, which may be
    /// textured, and the scene's `raylab_background` and `raylab_ambient`): a texture there, which Mitsuba may
    /// accept, is an error, or when lenient a warning and the texture's mean (`Texture::mean`, grey).
    pub(super) fn constant_emission(
        &mut self,
        c: Option<SpectrumParam>,
        name: &str,
        at: &Node,
    ) -> Result<Vec3, LoadError> {
        match c {
            None => Ok(Vec3::ONE),
            Some(SpectrumParam::Constant(c)) => Ok(c),
            Some(SpectrumParam::Texture(t)) => {
                self.unsupported(at.error(format!("a textured {name} is not supported (lenient: its mean)")))?;
                Ok(Vec3::splat(self.scene.textures.get(t as usize).map_or(1.0, Texture::mean)))
            }
        }
    }

    /// A scene-level emitter.
    pub(super) fn emitter(&mut self, o: Obj) -> Result<(), LoadError> {
        let ty = self.node_type(o.node)?;
        let node = self.r.node(o.node);
        if ty == "area" {
            if !self.referenced.contains(&o.node) {
                let e = node.error("an area emitter must be inside a shape (or referenced from one)");
                self.unsupported(e)?;
            }
            return Ok(());
        }
        let mut p = Props::new(self.r, o.node)?;
        let desc = match ty {
            "point" => {
                let to_world = p.transform("to_world")?;
                let position = p.vec3("position", "point")?;
                let position = match (to_world, position) {
                    (Some(_), Some(_)) => return Err(node.error("give either position or to_world, not both")),
                    (Some(m), None) => m.transform_point3(V3::ZERO).into(),
                    (None, p) => p.unwrap_or(Vec3::ZERO),
                };
                let intensity = self.emitted(&mut p, "intensity")?;
                EmitterDesc::Point { position, intensity }
            }
            "spot" => {
                let to_world = p.transform("to_world")?.unwrap_or(Mat4::IDENTITY);
                let intensity = self.emitted(&mut p, "intensity")?;
                let cutoff_angle = p.float("cutoff_angle")?.unwrap_or(20.0);
                let beam_width = p.float("beam_width")?.unwrap_or(cutoff_angle * 3.0 / 4.0);
                if !(cutoff_angle > 0.0 && cutoff_angle <= 180.0) {
                    return Err(node.error(format!("cutoff_angle {cutoff_angle} must be in (0, 180] degrees")));
                }
                if !(beam_width > 0.0 && beam_width <= cutoff_angle) {
                    return Err(node.error(format!("beam_width {beam_width} must be in (0, cutoff_angle]")));
                }
                let texture = match p.object_named("texture") {
                    Some(t) => self.texture(t, "texture")?,
                    None => None,
                };
                EmitterDesc::Spot { to_world, intensity, cutoff_angle, beam_width, texture }
            }
            "directional" => {
                let to_world = p.transform("to_world")?;
                let dir = p.vec3("direction", "vector")?;
                let dir = match (to_world, dir) {
                    (Some(_), Some(_)) => return Err(node.error("give either direction or to_world, not both")),
                    (Some(m), None) => m.transform_vector3(V3::Z).into(),
                    (None, d) => d.unwrap_or(Vec3::Z),
                };
                let Some(direction) = dir.try_normalize() else {
                    return Err(node.error("the direction must not be zero"));
                };
                let irradiance = self.emitted(&mut p, "irradiance")?;
                EmitterDesc::Directional { direction, irradiance }
            }
            "constant" => EmitterDesc::Constant { radiance: self.emitted(&mut p, "radiance")? },
            "envmap" => {
                let Some((filename, fnode)) = p.string("filename")? else {
                    return Err(node.error("an envmap needs a filename"));
                };
                let path = self.find_named_file(o.node, fnode, &filename, "envmap", "")?;
                let scale = p.float("scale")?.unwrap_or(1.0);
                if scale < 0.0 {
                    return Err(node.error(format!("envmap scale {scale} must not be negative")));
                }
                let to_world = p.transform("to_world")?.unwrap_or(Mat4::IDENTITY);
                // Mitsuba converts the image to linear single-precision RGB (8-bit files decoded from sRGB).
                let mut params = BitmapParams::new(path);
                params.format = StorageFormat::Variant;
                let t = self.bitmaps.texture(&params).map_err(|e| fnode.error(e.to_string()))?;
                let texture = self.scene.textures.len() as u32;
                self.scene.textures.push(Texture::Bitmap(t));
                EmitterDesc::Envmap { texture, scale, to_world }
            }
            "projector" => {
                let to_world = p.transform("to_world")?.unwrap_or(Mat4::IDENTITY);
                let irradiance = self.spectrum(&mut p, "irradiance", SpectrumUse::Emission)?;
                let irradiance = irradiance.unwrap_or(SpectrumParam::Constant(Vec3::ONE));
                let scale = p.float("scale")?.unwrap_or(1.0);
                if !(scale >= 0.0 && scale.is_finite()) {
                    return Err(node.error(format!("projector scale {scale} must be finite and not negative")));
                }
                // Mitsuba's field of view applies to the texture's resolution (1 × 1 for other textures).
                let (w, h) = match irradiance {
                    SpectrumParam::Texture(t) => match self.scene.textures.get(t as usize) {
                        Some(Texture::Bitmap(b)) => (b.data().width(), b.data().height()),
                        _ => (1, 1),
                    },
                    SpectrumParam::Constant(_) => (1, 1),
                };
                let aspect = w as f32 / h.max(1) as f32;
                let tan_half_fov_x = self.field_of_view(&mut p, node)?.half_tan_x(aspect);
                EmitterDesc::Projector { to_world, irradiance, scale, tan_half_fov_x, aspect }
            }
            _ => {
                drop(p);
                let e = node.error(format!(
                    "unsupported emitter type {ty} (supported: area, point, spot, directional, constant, envmap, projector)",
                    ty = crate::text::quote(ty)
                ));
                return self.unsupported(e);
            }
        };
        self.finish(&p)?;
        self.scene.emitters.push(desc);
        Ok(())
    }
}
