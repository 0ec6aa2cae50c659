//! Wavefront OBJ: `v` (x y z, extra w or colour values ignored), `vt` (u v, extra w ignored), `vn`, and `f`
//! with `i`, `i/t`, `i//n`, `i/t/n` corners, 1-based or negative (relative) indices, polygons of any size
//! fan-triangulated. Every other statement (`o`, `g`, `s`, `usemtl`, `mtllib`, `l`, `p`, curves, ...) is
//! ignored, as OBJ readers do: materials come from the scene file. Texture coordinates are returned as the file
//! gives them; Mitsuba's `flip_tex_coords` (v → 1 − v, its default for OBJ) is the scene loader's business.
//!
//! Why not tobj: tobj keeps only the vertices that faces reference (the bunny has 1,113 unreferenced vertices,
//! and the report renders every vertex as a sphere: 35,947, not 34,834), hashes every corner, and its errors
//! carry no line number. This reader keeps every vertex in file order, reports the line of every error, and
//! is checked against tobj on the triangles in the tests.

use super::LoadedMesh;
use crate::geometry::{Mesh, Vec3};
use crate::scene::error::{LoadError, Position};
use std::collections::HashMap;
use std::path::Path;

/// Parses OBJ text.
pub fn parse_obj(bytes: &[u8], path: &Path) -> Result<LoadedMesh, LoadError> {
    let mut positions: Vec<Vec3> = Vec::new();
    let mut normals: Vec<Vec3> = Vec::new();
    let mut texcoords: Vec<glam::Vec2> = Vec::new();
    // Corners of all faces, as (position, texture coordinate or u32::MAX, normal or u32::MAX), with the start
    // of each face.
    let mut corners: Vec<Corner> = Vec::new();
    let mut face_starts: Vec<u32> = Vec::new();
    for (i, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let line_no = (i + 1).min(u32::MAX as usize) as u32;
        let err = |msg: String| LoadError::at(path, Position::Line(line_no), msg);
        let mut tokens = raw.split(|b| b.is_ascii_whitespace()).filter(|t| !t.is_empty());
        let Some(keyword) = tokens.next() else { continue };
        match keyword {
            b"v" | b"vn" => {
                let mut xyz = [0f32; 3];
                for (k, slot) in xyz.iter_mut().enumerate() {
                    let tok = tokens.next().ok_or_else(|| {
                        err(format!("'{}' needs 3 coordinates, found {k}", String::from_utf8_lossy(keyword)))
                    })?;
                    *slot = parse_f32(tok).ok_or_else(|| err(format!("bad number '{}'", lossy(tok))))?;
                    if !slot.is_finite() {
                        return Err(err(format!("coordinate '{}' is not finite", lossy(tok))));
                    }
                }
                let p = Vec3::from_array(xyz);
                if keyword == b"v" {
                    if positions.len() >= u32::MAX as usize - 1 {
                        return Err(err("too many vertices".into()));
                    }
                    positions.push(p);
                } else {
                    normals.push(p.normalize_or_zero());
                }
            }
            b"vt" => {
                let mut uv = [0f32; 2];
                for (k, slot) in uv.iter_mut().enumerate() {
                    let tok = tokens.next().ok_or_else(|| err(format!("'vt' needs 2 coordinates, found {k}")))?;
                    *slot = parse_f32(tok).ok_or_else(|| err(format!("bad number '{}'", lossy(tok))))?;
                    if !slot.is_finite() {
                        return Err(err(format!("texture coordinate '{}' is not finite", lossy(tok))));
                    }
                }
                texcoords.push(glam::Vec2::from_array(uv));
            }
            b"f" => {
                let start = corners.len();
                for tok in tokens {
                    corners.push(parse_corner(tok, positions.len(), texcoords.len(), normals.len()).map_err(err)?);
                }
                let n = corners.len() - start;
                if n < 3 {
                    return Err(err(format!("a face needs at least 3 vertices, found {n}")));
                }
                if corners.len() > u32::MAX as usize / 2 {
                    return Err(err("too many face corners".into()));
                }
                face_starts.push(start as u32);
            }
            _ => {}
        }
    }
    face_starts.push(corners.len() as u32);
    assemble(path, positions, texcoords, normals, &corners, &face_starts)
}

/// A face corner: position index, texture coordinate index and normal index (`u32::MAX`: none).
type Corner = (u32, u32, u32);

fn lossy(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn parse_f32(tok: &[u8]) -> Option<f32> {
    std::str::from_utf8(tok).ok()?.parse().ok()
}

/// Resolves a 1-based or negative (relative to the `count` items defined so far) OBJ index to 0-based.
fn resolve_index(tok: &[u8], count: usize, what: &str) -> Result<u32, String> {
    let s = std::str::from_utf8(tok).map_err(|_| format!("bad {what} index"))?;
    let i: i64 = s.parse().map_err(|_| format!("bad {what} index '{s}'"))?;
    let resolved = if i > 0 {
        i - 1
    } else if i < 0 {
        count as i64 + i
    } else {
        -1
    };
    if i == 0 || resolved < 0 || resolved >= count as i64 {
        return Err(format!("{what} index {i} is out of range (there are {count} {what}s so far)"));
    }
    Ok(resolved as u32)
}

fn parse_corner(tok: &[u8], n_pos: usize, n_tex: usize, n_norm: usize) -> Result<Corner, String> {
    if tok.iter().filter(|&&b| b == b'/').count() > 2 {
        return Err(format!("bad face corner '{}'", lossy(tok)));
    }
    let mut parts = tok.split(|&b| b == b'/');
    let p = resolve_index(parts.next().unwrap_or_default(), n_pos, "vertex")?;
    let t = match parts.next() {
        Some(t) if !t.is_empty() => resolve_index(t, n_tex, "texture coordinate")?,
        _ => u32::MAX,
    };
    let n = match parts.next() {
        Some(t) if !t.is_empty() => resolve_index(t, n_norm, "normal")?,
        _ => u32::MAX,
    };
    if parts.next().is_some() {
        return Err(format!("bad face corner '{}'", lossy(tok)));
    }
    Ok((p, t, n))
}

/// Builds the mesh. Normals (texture coordinates) are kept only when every corner has one; a vertex used with
/// two different normals or texture coordinates (a hard edge, a seam) is duplicated after the file's vertices,
/// so the first `file_vertices` positions stay exactly the file's `v` lines.
fn assemble(
    path: &Path,
    mut positions: Vec<Vec3>,
    texcoords: Vec<glam::Vec2>,
    normals: Vec<Vec3>,
    corners: &[Corner],
    face_starts: &[u32],
) -> Result<LoadedMesh, LoadError> {
    let file_vertices = positions.len();
    let with_normals = !normals.is_empty() && !corners.is_empty() && corners.iter().all(|c| c.2 != u32::MAX);
    let with_uvs = !texcoords.is_empty() && !corners.is_empty() && corners.iter().all(|c| c.1 != u32::MAX);
    // The (texture coordinate, normal) each file vertex was first used with; later corners with another pair
    // get a copy of the vertex.
    let mut first_use = if with_normals || with_uvs { vec![(u32::MAX, u32::MAX); file_vertices] } else { Vec::new() };
    let mut out_normals: Vec<Vec3> = if with_normals { vec![Vec3::ZERO; file_vertices] } else { Vec::new() };
    let mut out_uvs: Vec<glam::Vec2> = if with_uvs { vec![glam::Vec2::ZERO; file_vertices] } else { Vec::new() };
    let mut split: HashMap<Corner, u32> = HashMap::new();
    let mut vertex_of = |(p, t, n): Corner| -> u32 {
        if !with_normals && !with_uvs {
            return p;
        }
        let key = (if with_uvs { t } else { 0 }, if with_normals { n } else { 0 });
        let slot = &mut first_use[p as usize];
        if slot.0 == u32::MAX {
            *slot = key;
            if with_normals {
                out_normals[p as usize] = normals[n as usize];
            }
            if with_uvs {
                out_uvs[p as usize] = texcoords[t as usize];
            }
        }
        if *slot == key {
            return p;
        }
        *split.entry((p, key.0, key.1)).or_insert_with(|| {
            positions.push(positions[p as usize]);
            if with_normals {
                out_normals.push(normals[n as usize]);
            }
            if with_uvs {
                out_uvs.push(texcoords[t as usize]);
            }
            (positions.len() - 1) as u32
        })
    };
    let mut indices: Vec<[u32; 3]> = Vec::with_capacity(corners.len().saturating_sub(2 * (face_starts.len() - 1)));
    for w in face_starts.windows(2) {
        let face = &corners[w[0] as usize..w[1] as usize];
        let a = vertex_of(face[0]);
        let mut b = vertex_of(face[1]);
        for &c in &face[2..] {
            let c = vertex_of(c);
            indices.push([a, b, c]);
            b = c;
        }
    }
    if positions.len() > u32::MAX as usize {
        return Err(LoadError::file(path, "too many vertices"));
    }
    let mesh =
        Mesh { positions, normals: with_normals.then_some(out_normals), indices, uvs: with_uvs.then_some(out_uvs) };
    Ok(LoadedMesh { mesh, file_vertices, format: "OBJ" })
}
