//! Stage 3, textures: `bitmap`, `checkerboard` and `mesh_attribute` (Mitsuba 3's plugins; their parameters
//! are documented in [`crate::texture`]).

use super::build::Builder;
use super::props::{Obj, Props};
use crate::scene::SpectrumParam;
use crate::scene::Texture;
use crate::scene::error::LoadError;
use crate::scene::spectrum::SpectrumUse;
use crate::texture::{
    BitmapParams, Checkerboard, FilterType, MeshAttributeTexture, StorageFormat, WrapMode, to_uv_from_4x4,
};
use glam::Mat4;

/// Nesting depth of textures inside textures (a checkerboard of checkerboards) beyond which a file is refused.
const MAX_TEXTURE_NESTING: u32 = 8;

impl Builder<'_> {
    /// A texture object given for parameter `name`: its index in the scene's textures (each texture node is
    /// read once, each image file once).
    pub(super) fn texture(&mut self, o: Obj, name: &str) -> Result<Option<u32>, LoadError> {
        self.texture_at_depth(o, name, 0)
    }

    fn texture_at_depth(&mut self, o: Obj, name: &str, depth: u32) -> Result<Option<u32>, LoadError> {
        if let Some(&i) = self.textures.get(&o.node) {
            return Ok(Some(i));
        }
        let node = self.r.node(o.node);
        if node.tag != "texture" {
            return Err(self.r.node(o.at).error(format!(
                "{name} must be a texture, found <{}>",
                node.tag,
                name = crate::text::quote(name)
            )));
        }
        if depth > MAX_TEXTURE_NESTING {
            return Err(node.error(format!("textures nested more than {MAX_TEXTURE_NESTING} deep")));
        }
        let ty = self.node_type(o.node)?;
        let mut p = Props::new(self.r, o.node)?;
        let to_uv = p.transform("to_uv")?.unwrap_or(Mat4::IDENTITY);
        let texture = match ty {
            "bitmap" => {
                let Some((filename, fnode)) = p.string("filename")? else {
                    return Err(node.error("a bitmap texture needs a filename"));
                };
                let path = self.find_named_file(o.node, fnode, &filename, "texture", "")?;
                let mut params = BitmapParams::new(path);
                if let Some((v, n)) = p.string("filter_type")? {
                    params.filter_type = FilterType::from_name(&v).ok_or_else(|| {
                        n.error(format!("bad filter_type {v} (bilinear or nearest)", v = crate::text::quote(&v)))
                    })?;
                }
                if let Some((v, n)) = p.string("wrap_mode")? {
                    params.wrap_mode = WrapMode::from_name(&v).ok_or_else(|| {
                        n.error(format!("bad wrap_mode {v} (repeat, mirror or clamp)", v = crate::text::quote(&v)))
                    })?;
                }
                if let Some((v, n)) = p.string("format")? {
                    params.format = StorageFormat::from_name(&v).ok_or_else(|| {
                        n.error(format!("bad format {v} (auto, variant, float16 or uint8)", v = crate::text::quote(&v)))
                    })?;
                }
                params.raw = p.bool("raw")?.unwrap_or(false);
                params.to_uv = to_uv_from_4x4(to_uv);
                let t = self.bitmaps.texture(&params).map_err(|e| fnode.error(e.to_string()))?;
                Texture::Bitmap(t)
            }
            "checkerboard" => {
                let color = |b: &mut Self, p: &mut Props, which: &str, default: f32| -> Result<Texture, LoadError> {
                    if let Some(t) = p.object_named(which) {
                        return Ok(match b.texture_at_depth(t, which, depth + 1)? {
                            Some(i) => b.scene.textures[i as usize].clone(),
                            None => Texture::Uniform(default),
                        });
                    }
                    Ok(match b.spectrum(p, which, SpectrumUse::Reflectance)? {
                        Some(SpectrumParam::Constant(c)) => Texture::Rgb(c),
                        Some(SpectrumParam::Texture(i)) => b.scene.textures[i as usize].clone(),
                        None => Texture::Uniform(default),
                    })
                };
                let color0 = color(self, &mut p, "color0", 0.4)?;
                let color1 = color(self, &mut p, "color1", 0.2)?;
                Texture::Checkerboard(Box::new(Checkerboard { color0, color1, to_uv: to_uv_from_4x4(to_uv) }))
            }
            "rawconstant" => {
                // A constant taken as it is (no colour conversion): a number or three.
                match p.tag_of("value") {
                    Some("float") => Texture::Uniform(p.float("value")?.unwrap_or(0.0)),
                    Some("vector") => Texture::Rgb(p.vec3("value", "vector")?.unwrap_or_default()),
                    _ => return Err(node.error("rawconstant needs a value: a <float> or a <vector>")),
                }
            }
            "mesh_attribute" => {
                let Some((name, name_node)) = p.string("name")? else {
                    return Err(node.error("a mesh_attribute texture needs the attribute's name"));
                };
                if !(name.starts_with("vertex_") || name.starts_with("face_")) {
                    return Err(name_node.error(format!(
                        "bad mesh attribute name {n}: it starts with vertex_ or face_",
                        n = crate::text::quote(&name)
                    )));
                }
                let scale = p.float("scale")?.unwrap_or(1.0);
                if !scale.is_finite() {
                    return Err(node.error(format!("the scale must be finite, not {scale}")));
                }
                Texture::MeshAttribute(Box::new(MeshAttributeTexture::new(name, scale)))
            }
            _ => {
                let e = node.error(format!(
                    "unsupported texture type {ty} (supported: bitmap, checkerboard, mesh_attribute, rawconstant; lenient: the parameter's default)",
                    ty = crate::text::quote(ty)
                ));
                self.unsupported(e)?;
                return Ok(None);
            }
        };
        self.finish(&p)?;
        let i = self.scene.textures.len() as u32;
        self.scene.textures.push(texture);
        self.textures.insert(o.node, i);
        Ok(Some(i))
    }

    /// Refuses a `mesh_attribute` texture whose attribute no mesh of the scene has (Mitsuba fails at the first
    /// lookup, in the render), naming the texture and the attributes the meshes do have.
    pub(super) fn check_mesh_attributes(&self) -> Result<(), LoadError> {
        let mut uses: Vec<(usize, u32)> = self.textures.iter().map(|(&node, &i)| (node, i)).collect();
        uses.sort_unstable();
        let on_meshes: Vec<&str> =
            self.scene.meshes.iter().flat_map(|m| m.mesh.attributes.iter().map(|a| a.name.as_str())).collect();
        for (node, i) in uses {
            for name in self.scene.textures[i as usize].mesh_attributes() {
                if !on_meshes.contains(&name) {
                    let mut have: Vec<&str> = on_meshes.clone();
                    have.sort_unstable();
                    have.dedup();
                    let have = if have.is_empty() { "none".to_string() } else { have.join(", ") };
                    return Err(self.r.node(node).error(format!(
                        "no mesh of the scene has the attribute {n} (the meshes' attributes: {have})",
                        n = crate::text::quote(name)
                    )));
                }
            }
        }
        Ok(())
    }
}
