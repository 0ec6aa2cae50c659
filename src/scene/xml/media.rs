//! Stage 3, participating media: `homogeneous` and `heterogeneous` (`sigma_t`, `albedo`, `scale`,
//! `sample_emitters`, a nested `phase`: `isotropic` or `hg` with `g`; a heterogeneous medium's coefficients
//! `constvolume`s or `gridvolume`s), as a shape's `interior` or `exterior` or the sensor's `medium`.

use super::build::Builder;
use super::props::{Obj, Props};
use super::resolve::Node;
use crate::geometry::Vec3;
use crate::medium::VolumeGrid;
use crate::scene::error::{LoadError, MESH_FILE_LIMIT, read_file_limited};
use crate::scene::spectrum::SpectrumUse;
use crate::scene::{HeterogeneousDesc, MediumDesc, PhaseDesc, ShapeMedia, SpectrumParam, VolumeDesc, VolumeValues};
use crate::texture::WrapMode;
use glam::Mat4;
use std::sync::Arc;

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
        if ty != "homogeneous" && ty != "heterogeneous" {
            let e = node.error(format!(
                "unsupported medium type {ty} (supported: homogeneous, heterogeneous; lenient: vacuum)",
                ty = crate::text::quote(ty)
            ));
            self.unsupported(e)?;
            return Ok(None);
        }
        let mut p = Props::new(self.r, o.node)?;
        let sigma_t = self.volume(&mut p, "sigma_t", SpectrumUse::Unbounded, 1.0)?;
        let albedo = self.volume(&mut p, "albedo", SpectrumUse::Reflectance, 0.75)?;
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
        let constant = |v: &VolumeDesc| match v.values {
            VolumeValues::Constant(c) => Some(c),
            VolumeValues::Grid(..) => None,
        };
        let desc = match (ty, constant(&sigma_t), constant(&albedo)) {
            ("homogeneous", Some(s), Some(a)) => {
                MediumDesc { sigma_t: s * scale, albedo: a, phase, sample_emitters, heterogeneous: None }
            }
            ("homogeneous", None, _) => return Err(node.error("a homogeneous medium's sigma_t is a constant")),
            // A constant extinction with an albedo that varies (Mitsuba's homogeneous medium reads its albedo at
            // each collision): rendered as a heterogeneous medium, whose delta tracking against the constant
            // extinction as majorant never draws a null collision.
            _ => MediumDesc {
                sigma_t: Vec3::ZERO,
                albedo: Vec3::ZERO,
                phase,
                sample_emitters,
                heterogeneous: Some(Arc::new(HeterogeneousDesc {
                    sigma_t,
                    albedo,
                    scale,
                    everywhere: ty == "homogeneous",
                })),
            },
        };
        let i = self.scene.media.len() as u32;
        self.scene.media.push(desc);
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

    /// A medium's coefficient `name`: a number or colour (a `constvolume` over all space), or a nested
    /// `<volume>`: `constvolume` (`value`, `to_world`) or `gridvolume` (`filename`, `to_world`, `use_grid_bbox`,
    /// `filter_type` trilinear or nearest, `wrap_mode` clamp, repeat or mirror).
    fn volume(&mut self, p: &mut Props, name: &str, usage: SpectrumUse, default: f32) -> Result<VolumeDesc, LoadError> {
        let everywhere = |c: Vec3| VolumeDesc { values: VolumeValues::Constant(c), to_local: Mat4::IDENTITY };
        let Some(o) = p.object_named(name) else {
            return match self.spectrum(p, name, usage)? {
                None => Ok(everywhere(Vec3::splat(default))),
                Some(SpectrumParam::Constant(c)) => Ok(everywhere(c)),
                Some(SpectrumParam::Texture(_)) => {
                    Err(p.owner().error(format!("{name} must be a volume, not a texture")))
                }
            };
        };
        let node = self.r.node(o.node);
        if node.tag != "volume" {
            return Err(self.r.node(o.at).error(format!("{name} must be a <volume>, found <{}>", node.tag)));
        }
        let ty = self.node_type(o.node)?;
        let mut v = Props::new(self.r, o.node)?;
        let to_world = v.transform("to_world")?.unwrap_or(Mat4::IDENTITY);
        let values = match ty {
            "constvolume" => match self.spectrum(&mut v, "value", usage)? {
                None => VolumeValues::Constant(Vec3::ONE),
                Some(SpectrumParam::Constant(c)) => VolumeValues::Constant(c),
                Some(SpectrumParam::Texture(_)) => return Err(node.error("a constvolume's value must be a constant")),
            },
            "gridvolume" => {
                let Some((filename, fnode)) = v.string("filename")? else {
                    return Err(node.error("a gridvolume needs a filename"));
                };
                let path = self.find_named_file(o.node, fnode, &filename, "volume", "")?;
                let bytes = read_file_limited(&path, MESH_FILE_LIMIT)?;
                let grid = VolumeGrid::parse(&bytes).map_err(|e| LoadError::file(&path, e))?;
                let nearest = match v.string("filter_type")? {
                    None => false,
                    Some((f, n)) => match f.as_str() {
                        "trilinear" => false,
                        "nearest" => true,
                        _ => {
                            return Err(
                                n.error(format!("bad filter_type {} (trilinear or nearest)", crate::text::quote(&f)))
                            );
                        }
                    },
                };
                let wrap = match v.string("wrap_mode")? {
                    None => WrapMode::Clamp,
                    Some((w, n)) => WrapMode::from_name(&w).ok_or_else(|| {
                        n.error(format!("bad wrap_mode {} (repeat, mirror or clamp)", crate::text::quote(&w)))
                    })?,
                };
                let use_bbox = v.bool("use_grid_bbox")?.unwrap_or(false);
                self.finish(&v)?;
                // With use_grid_bbox, the file's bounding box places the grid in the volume's frame.
                let to_world = if use_bbox {
                    let (lo, hi) = grid.bbox;
                    to_world * Mat4::from_translation(lo.into()) * Mat4::from_scale((hi - lo).into())
                } else {
                    to_world
                };
                return finish_volume(node, VolumeValues::Grid(Arc::new(grid), nearest, wrap), to_world);
            }
            _ => {
                return Err(
                    node.error(format!("unsupported volume type {} (constvolume, gridvolume)", crate::text::quote(ty)))
                );
            }
        };
        self.finish(&v)?;
        finish_volume(node, values, to_world)
    }
}

/// A volume with its frame, checked.
fn finish_volume(node: &Node, values: VolumeValues, to_world: Mat4) -> Result<VolumeDesc, LoadError> {
    let to_local = to_world.inverse();
    if !to_local.is_finite() {
        return Err(node.error("the volume's to_world is not invertible"));
    }
    Ok(VolumeDesc { values, to_local })
}
