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
//!
//! Passes over the text: the first checks every line and counts what the last stores, so each array is
//! allocated once at its exact size and no list of corners is kept (a middle pass, when the mesh has normals or
//! texture coordinates, finds the vertices to split); a mesh that would decode to more than
//! [`super::decoded_limit`] of the file's size is refused before it is allocated.

use super::{LoadedMesh, check_decoded_size};
use crate::geometry::{Mesh, Vec3};
use crate::scene::error::{LoadError, Position};
use crate::text::{plural, quote_bytes};
use glam::Vec2;
use std::path::Path;

/// A face corner: position, texture coordinate and normal indices (`NONE` without one).
type Corner = (u32, u32, u32);

/// What a vertex is used with: (texture coordinate, normal), each `NONE` when the mesh does not keep it.
type Key = (u32, u32);

const NONE: u32 = u32::MAX;

/// What the first pass learns.
#[derive(Default)]
struct Counts {
    positions: usize,
    normals: usize,
    texcoords: usize,
    triangles: usize,
    corners: usize,
    /// Every corner of every face has a normal.
    all_normals: bool,
    /// Every corner of every face has a texture coordinate.
    all_texcoords: bool,
}

/// Which vertices are used with more than one (texture coordinate, normal) pair.
#[derive(Default)]
struct Splits {
    /// The key each vertex is first used with.
    first: Vec<Key>,
    /// Corners whose vertex was first used with another key (a hard edge, a uv seam): each distinct one becomes
    /// a copy of the vertex. Sorted and deduplicated, then looked up by binary search (no hashing, so no input
    /// can make lookups slow).
    split: Vec<(u32, Key)>,
}

impl Splits {
    /// Bytes held.
    fn bookkeeping(&self) -> u64 {
        (self.first.capacity() * 8 + self.split.capacity() * 12) as u64
    }
}

/// Parses OBJ text.
pub fn parse_obj(bytes: &[u8], path: &Path) -> Result<LoadedMesh, LoadError> {
    let mut c = Counts { all_normals: true, all_texcoords: true, ..Default::default() };
    for_each_statement(bytes, path, &mut |s| {
        match s {
            Statement::Position(_) => c.positions += 1,
            Statement::Normal(_) => c.normals += 1,
            Statement::TexCoord(_) => c.texcoords += 1,
            Statement::Face(corners) => {
                c.triangles += corners.len() - 2;
                c.corners += corners.len();
                c.all_normals &= corners.iter().all(|k| k.2 != NONE);
                c.all_texcoords &= corners.iter().all(|k| k.1 != NONE);
            }
        }
        Ok(())
    })?;
    let with_normals = c.all_normals && c.normals > 0 && c.corners > 0;
    let with_uvs = c.all_texcoords && c.texcoords > 0 && c.corners > 0;
    let key = |(_, t, n): Corner| -> Key { (if with_uvs { t } else { NONE }, if with_normals { n } else { NONE }) };
    let file_vertices = c.positions;
    let mut sp = Splits::default();
    if with_normals || with_uvs {
        sp.first = vec![(NONE, NONE); file_vertices];
        for_each_statement(bytes, path, &mut |s| {
            if let Statement::Face(corners) = s {
                for &k in corners {
                    let first = &mut sp.first[k.0 as usize];
                    if first.0 == NONE && first.1 == NONE {
                        *first = key(k);
                    } else if *first != key(k) {
                        sp.split.push((k.0, key(k)));
                    }
                }
                // The bookkeeping of split vertices grows with the faces: bound it as it grows.
                check_decoded_size(path, bytes.len(), sp.bookkeeping())?;
            }
            Ok(())
        })?;
    }
    sp.split.sort_unstable();
    sp.split.dedup();
    let total = file_vertices + sp.split.len();
    if total >= u32::MAX as usize {
        return Err(LoadError::file(path, "too many vertices (at most 4294967294)"));
    }
    let v = std::mem::size_of::<Vec3>();
    let stored_normals = if with_normals { c.normals + total } else { 0 };
    let stored_uvs = if with_uvs { c.texcoords + total } else { 0 };
    let decoded = (total + stored_normals) * v + stored_uvs * 8 + c.triangles * 12;
    check_decoded_size(path, bytes.len(), decoded as u64 + sp.bookkeeping())?;

    let mut positions: Vec<Vec3> = Vec::with_capacity(total);
    let mut normals: Vec<Vec3> = Vec::with_capacity(if with_normals { c.normals } else { 0 });
    let mut texcoords: Vec<Vec2> = Vec::with_capacity(if with_uvs { c.texcoords } else { 0 });
    let mut indices: Vec<[u32; 3]> = Vec::with_capacity(c.triangles);
    let vertex_of = |k: Corner| -> u32 {
        if !(with_normals || with_uvs) || sp.first[k.0 as usize] == key(k) {
            return k.0;
        }
        let j = sp.split.binary_search(&(k.0, key(k))).expect("every split corner was recorded in the second pass");
        (file_vertices + j) as u32
    };
    for_each_statement(bytes, path, &mut |s| {
        match s {
            Statement::Position(p) => positions.push(p),
            Statement::Normal(n) if with_normals => normals.push(n.normalize_or_zero()),
            Statement::TexCoord(t) if with_uvs => texcoords.push(t),
            Statement::Normal(_) | Statement::TexCoord(_) => {}
            Statement::Face(corners) => {
                let a = vertex_of(corners[0]);
                let mut b = vertex_of(corners[1]);
                for &k in &corners[2..] {
                    let k = vertex_of(k);
                    indices.push([a, b, k]);
                    b = k;
                }
            }
        }
        Ok(())
    })?;
    positions.resize(total, Vec3::ZERO);
    for (j, &(p, _)) in sp.split.iter().enumerate() {
        positions[file_vertices + j] = positions[p as usize];
    }
    // Each vertex's attributes from the key it is used with (zero for a vertex no face uses).
    let keys = || sp.first.iter().copied().chain(sp.split.iter().map(|&(_, k)| k));
    let out_normals =
        with_normals.then(|| keys().map(|(_, n)| if n == NONE { Vec3::ZERO } else { normals[n as usize] }).collect());
    let out_uvs =
        with_uvs.then(|| keys().map(|(t, _)| if t == NONE { Vec2::ZERO } else { texcoords[t as usize] }).collect());
    let mesh = Mesh { positions, normals: out_normals, indices, uvs: out_uvs, attributes: Vec::new() };
    Ok(LoadedMesh { mesh, file_vertices, format: "OBJ" })
}

/// One statement that matters.
enum Statement<'a> {
    Position(Vec3),
    Normal(Vec3),
    TexCoord(Vec2),
    /// The corners of a face (at least 3), indices resolved and checked.
    Face(&'a [Corner]),
}

/// Calls `f` on every `v`, `vt`, `vn` and `f` line in order, checked (relative indices count back from the
/// positions, texture coordinates and normals defined so far). Errors name the line.
fn for_each_statement(
    bytes: &[u8],
    path: &Path,
    f: &mut dyn FnMut(Statement) -> Result<(), LoadError>,
) -> Result<(), LoadError> {
    let (mut n_pos, mut n_tex, mut n_norm) = (0usize, 0usize, 0usize);
    let mut corners: Vec<Corner> = Vec::new();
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
                        let found = plural(k as u64, "coordinate", "coordinates");
                        err(format!("'{}' needs 3 coordinates, found {found}", String::from_utf8_lossy(keyword)))
                    })?;
                    *slot = parse_f32(tok).ok_or_else(|| err(format!("bad number {}", quote_bytes(tok))))?;
                    if !slot.is_finite() {
                        return Err(err(format!(
                            "coordinate {} is not finite (or too large for 32 bits)",
                            quote_bytes(tok)
                        )));
                    }
                }
                let p = Vec3::from_array(xyz);
                if keyword == b"v" {
                    n_pos += 1;
                    f(Statement::Position(p))?;
                } else {
                    n_norm += 1;
                    f(Statement::Normal(p))?;
                }
            }
            b"vt" => {
                let mut uv = [0f32; 2];
                for (k, slot) in uv.iter_mut().enumerate() {
                    let tok = tokens.next().ok_or_else(|| {
                        let found = plural(k as u64, "coordinate", "coordinates");
                        err(format!("'vt' needs 2 coordinates, found {found}"))
                    })?;
                    *slot = parse_f32(tok).ok_or_else(|| err(format!("bad number {}", quote_bytes(tok))))?;
                    if !slot.is_finite() {
                        return Err(err(format!("texture coordinate {} is not finite", quote_bytes(tok))));
                    }
                }
                n_tex += 1;
                f(Statement::TexCoord(Vec2::from_array(uv)))?;
            }
            b"f" => {
                corners.clear();
                for tok in tokens {
                    corners.push(parse_corner(tok, n_pos, n_tex, n_norm).map_err(err)?);
                }
                if corners.len() < 3 {
                    return Err(err(format!("a face needs at least 3 vertices, found {}", corners.len())));
                }
                f(Statement::Face(&corners))?;
            }
            _ => {}
        }
    }
    Ok(())
}

fn parse_f32(tok: &[u8]) -> Option<f32> {
    std::str::from_utf8(tok).ok()?.parse().ok()
}

/// Resolves a 1-based or negative (relative to the `count` items defined so far) OBJ index to 0-based.
fn resolve_index(tok: &[u8], count: usize, what: (&str, &str)) -> Result<u32, String> {
    let i: i64 = std::str::from_utf8(tok)
        .ok()
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| format!("bad {} index {}", what.0, quote_bytes(tok)))?;
    let resolved = if i > 0 {
        i - 1
    } else if i < 0 {
        count as i64 + i
    } else {
        -1
    };
    if i == 0 || resolved < 0 || resolved >= count as i64 {
        let so_far = plural(count as u64, what.0, what.1);
        return Err(format!("{} index {i} is out of range ({so_far} defined so far)", what.0));
    }
    Ok(resolved as u32)
}

fn parse_corner(tok: &[u8], n_pos: usize, n_tex: usize, n_norm: usize) -> Result<Corner, String> {
    if tok.iter().filter(|&&b| b == b'/').count() > 2 {
        return Err(format!("bad face corner {}", quote_bytes(tok)));
    }
    let mut parts = tok.split(|&b| b == b'/');
    let p = resolve_index(parts.next().unwrap_or_default(), n_pos, ("vertex", "vertices"))?;
    let t = match parts.next() {
        Some(t) if !t.is_empty() => resolve_index(t, n_tex, ("texture coordinate", "texture coordinates"))?,
        _ => NONE,
    };
    let n = match parts.next() {
        Some(t) if !t.is_empty() => resolve_index(t, n_norm, ("normal", "normals"))?,
        _ => NONE,
    };
    Ok((p, t, n))
}
