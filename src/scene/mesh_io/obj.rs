//! Wavefront OBJ: `v` (x y z, extra w or colour values ignored), `vn`, and `f` with `i`, `i/t`, `i//n`, `i/t/n`
//! corners, 1-based or negative (relative) indices, polygons of any size fan-triangulated. Every other statement
//! (`vt`, `o`, `g`, `s`, `usemtl`, `mtllib`, `l`, `p`, curves, ...) is ignored, as OBJ readers do: materials come
//! from the scene file.
//!
//! Why not tobj: tobj keeps only the vertices that faces reference (the bunny has 1,113 unreferenced vertices,
//! and the report renders every vertex as a sphere: 35,947, not 34,834), hashes every corner, and its errors
//! carry no line number. This reader keeps every vertex in file order, reports the line of every error, and
//! is checked against tobj on the triangles in the tests.
//!
//! Two passes over the text: the first checks every line and counts what the second stores, so each array is
//! allocated once at its exact size and no list of corners is kept; a mesh that would decode to more than
//! [`super::decoded_limit`] of the file's size is refused before it is allocated.

use super::{LoadedMesh, check_decoded_size};
use crate::geometry::{Mesh, Vec3};
use crate::scene::error::{LoadError, Position};
use crate::text::{plural, quote_bytes};
use std::path::Path;

/// A vertex's corner: position index and normal index (`NONE` without one).
type Corner = (u32, u32);

const NONE: u32 = u32::MAX;

/// What the first pass learns.
#[derive(Default)]
struct Counts {
    positions: usize,
    normals: usize,
    triangles: usize,
    /// Every corner of every face has a normal (and there is at least one corner).
    all_normals: bool,
    corners: usize,
    /// The first normal each vertex is used with (while every corner so far has one).
    first_normal: Vec<u32>,
    /// Corners whose vertex was first used with another normal (a hard edge): each distinct one becomes a
    /// copy of the vertex. Sorted and deduplicated after the first pass, then looked up by binary search (no
    /// hashing, so no input can make lookups slow).
    split: Vec<Corner>,
}

impl Counts {
    /// Bytes held by the first pass's bookkeeping.
    fn bookkeeping(&self) -> u64 {
        (self.first_normal.capacity() * 4 + self.split.capacity() * 8) as u64
    }
}

/// Parses OBJ text.
pub fn parse_obj(bytes: &[u8], path: &Path) -> Result<LoadedMesh, LoadError> {
    let mut c = Counts { all_normals: true, ..Default::default() };
    for_each_statement(bytes, path, &mut |s| {
        match s {
            Statement::Position(_) => {
                c.positions += 1;
                if c.all_normals {
                    c.first_normal.push(NONE);
                }
            }
            Statement::Normal(_) => c.normals += 1,
            Statement::Face(corners) => {
                c.triangles += corners.len() - 2;
                c.corners += corners.len();
                if c.all_normals && corners.iter().any(|k| k.1 == NONE) {
                    // Normals are kept only when every corner has one.
                    c.all_normals = false;
                    c.first_normal = Vec::new();
                    c.split = Vec::new();
                }
                if c.all_normals {
                    for &(p, n) in corners {
                        let first = &mut c.first_normal[p as usize];
                        if *first == NONE {
                            *first = n;
                        } else if *first != n {
                            c.split.push((p, n));
                        }
                    }
                    // The bookkeeping of split vertices grows with the faces: bound it as it grows.
                    check_decoded_size(path, bytes.len(), c.bookkeeping())?;
                }
            }
        }
        Ok(())
    })?;
    let with_normals = c.all_normals && c.normals > 0 && c.corners > 0;
    c.split.sort_unstable();
    c.split.dedup();
    let file_vertices = c.positions;
    let splits = if with_normals { c.split.len() } else { 0 };
    let total = file_vertices + splits;
    if total >= u32::MAX as usize {
        return Err(LoadError::file(path, "too many vertices (at most 4294967294)"));
    }
    let v = std::mem::size_of::<Vec3>();
    let stored_normals = if with_normals { c.normals + total } else { 0 };
    let decoded = (total + stored_normals) * v + c.triangles * 12;
    check_decoded_size(path, bytes.len(), decoded as u64 + c.bookkeeping())?;

    let mut positions: Vec<Vec3> = Vec::with_capacity(total);
    let mut normals: Vec<Vec3> = Vec::with_capacity(if with_normals { c.normals } else { 0 });
    let mut indices: Vec<[u32; 3]> = Vec::with_capacity(c.triangles);
    let vertex_of = |(p, n): Corner| -> u32 {
        if !with_normals || c.first_normal[p as usize] == n {
            return p;
        }
        let j = c.split.binary_search(&(p, n)).expect("every split corner was recorded in the first pass");
        (file_vertices + j) as u32
    };
    for_each_statement(bytes, path, &mut |s| {
        match s {
            Statement::Position(p) => positions.push(p),
            Statement::Normal(n) if with_normals => normals.push(n.normalize_or_zero()),
            Statement::Normal(_) => {}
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
    let out_normals = with_normals.then(|| {
        let mut out = Vec::with_capacity(total);
        out.extend(c.first_normal.iter().map(|&n| if n == NONE { Vec3::ZERO } else { normals[n as usize] }));
        out.resize(total, Vec3::ZERO);
        positions.resize(total, Vec3::ZERO);
        for (j, &(p, n)) in c.split.iter().enumerate() {
            positions[file_vertices + j] = positions[p as usize];
            out[file_vertices + j] = normals[n as usize];
        }
        out
    });
    let mesh = Mesh { positions, normals: out_normals, indices };
    Ok(LoadedMesh { mesh, file_vertices, format: "OBJ" })
}

/// One statement that matters.
enum Statement<'a> {
    Position(Vec3),
    Normal(Vec3),
    /// The corners of a face (at least 3), indices resolved and checked.
    Face(&'a [Corner]),
}

/// Calls `f` on every `v`, `vn` and `f` line in order, checked (relative indices count back from the
/// positions and normals defined so far). Errors name the line.
fn for_each_statement(
    bytes: &[u8],
    path: &Path,
    f: &mut dyn FnMut(Statement) -> Result<(), LoadError>,
) -> Result<(), LoadError> {
    let (mut n_pos, mut n_norm) = (0usize, 0usize);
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
            b"f" => {
                corners.clear();
                for tok in tokens {
                    corners.push(parse_corner(tok, n_pos, n_norm).map_err(err)?);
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

fn parse_corner(tok: &[u8], n_pos: usize, n_norm: usize) -> Result<Corner, String> {
    let mut parts = tok.split(|&b| b == b'/');
    let p = resolve_index(parts.next().unwrap_or_default(), n_pos, ("vertex", "vertices"))?;
    let _texcoord = parts.next();
    let n = match parts.next() {
        Some(t) if !t.is_empty() => resolve_index(t, n_norm, ("normal", "normals"))?,
        _ => NONE,
    };
    if parts.next().is_some() {
        return Err(format!("bad face corner {}", quote_bytes(tok)));
    }
    Ok((p, n))
}
