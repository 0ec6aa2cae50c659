//! Mitsuba's `.serialized` meshes: one or more compressed triangle meshes in one file.
//!
//! The layout, as Mitsuba documents it (little-endian throughout): a `u16` magic 0x041C and a `u16` version
//! (3 or 4), then a zlib stream holding a `u32` of flags (0x1 vertex normals, 0x2 texture coordinates, 0x8
//! vertex colours, 0x1000 single and 0x2000 double precision), in version 4 the shape's name as a
//! NUL-terminated string, a `u64` vertex count and a `u64` triangle count, the positions (x, y, z), the normals,
//! texture coordinates and colours when their flags are set (each in `f32`, or `f64` with 0x2000), and the
//! triangles as `u32` index triples. Further meshes follow, each with its own 4-byte header and zlib stream;
//! the file ends with the offset of each mesh (`u64` in version 4, `u32` in version 3) and a `u32` count,
//! which is how mesh `shape_index` is found. Colours are read past (raylab has no vertex colours).
//!
//! The input is untrusted. Counts are checked before anything is decoded: against the most DEFLATE can expand
//! the bytes that remain ([`MAX_INFLATE_RATIO`]), and against `max_decoded`, the bytes the caller allows (the
//! scene's memory budget); decompression stops at the size the counts imply, so a stream that inflates
//! further cannot run on; and arrays grow only as decompressed data actually arrives, so a truncated stream
//! claiming a huge mesh allocates no more than what it held. Truncated, corrupt or out-of-range data is an
//! error naming the file; no input panics.

use super::LoadedMesh;
use crate::geometry::{Mesh, Vec3};
use crate::scene::error::{LoadError, Position};
use flate2::read::ZlibDecoder;
use glam::Vec2;
use std::io::Read;
use std::path::Path;

/// The file format identifier every mesh starts with.
pub const MAGIC: u16 = 0x041C;

/// Most output bytes DEFLATE can produce per input byte (258-byte matches coded in under two bits each).
pub const MAX_INFLATE_RATIO: u64 = 1032;

/// Longest shape name read from a version 4 mesh.
const MAX_NAME: usize = 1 << 16;

const HAS_NORMALS: u32 = 0x1;
const HAS_UVS: u32 = 0x2;
const HAS_COLORS: u32 = 0x8;
const DOUBLE: u32 = 0x2000;

fn u16_at(b: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_le_bytes(b.get(at..at + 2)?.try_into().ok()?))
}

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
}

fn u64_at(b: &[u8], at: usize) -> Option<u64> {
    Some(u64::from_le_bytes(b.get(at..at + 8)?.try_into().ok()?))
}

/// Checks the 4-byte header at `at` and returns the version.
fn header(bytes: &[u8], at: usize, path: &Path) -> Result<u16, LoadError> {
    let err = |m: String| LoadError::at(path, Position::Byte(at as u64), m);
    let (Some(magic), Some(version)) = (u16_at(bytes, at), u16_at(bytes, at + 2)) else {
        return Err(err("truncated: no room for the 4-byte mesh header".into()));
    };
    if magic != MAGIC {
        return Err(err(format!("not a Mitsuba serialized mesh (identifier {magic:#06x}, expected {MAGIC:#06x})")));
    }
    if version != 3 && version != 4 {
        return Err(err(format!("unsupported serialized format version {version} (3 and 4 are read)")));
    }
    Ok(version)
}

/// The byte offset of mesh `index`'s header, from the dictionary at the end of the file.
fn mesh_offset(bytes: &[u8], version: u16, index: u32, path: &Path) -> Result<usize, LoadError> {
    if index == 0 {
        return Ok(0);
    }
    let err = |m: String| LoadError::file(path, m);
    let len = bytes.len();
    let count = len.checked_sub(4).and_then(|at| u32_at(bytes, at)).ok_or_else(|| err("truncated".into()))?;
    if index >= count {
        return Err(err(format!("shape_index {index} is out of range: the file holds {count} meshes")));
    }
    let entry = if version == 4 { 8 } else { 4 };
    let back = (count - index) as usize * entry + 4;
    let Some(at) = len.checked_sub(back) else {
        return Err(err(format!("the dictionary of {count} mesh offsets does not fit in the file")));
    };
    let offset = if version == 4 { u64_at(bytes, at) } else { u32_at(bytes, at).map(u64::from) };
    match offset {
        Some(o) if o + 4 <= at as u64 => Ok(o as usize),
        Some(o) => Err(err(format!("mesh {index} is said to start at byte {o}, past its data"))),
        None => Err(err("truncated dictionary".into())),
    }
}

/// A zlib stream read exactly, with errors naming the file and what was being read.
struct Stream<'a> {
    z: ZlibDecoder<&'a [u8]>,
    path: &'a Path,
    index: u32,
    read: u64,
}

impl Stream<'_> {
    fn fill(&mut self, buf: &mut [u8], what: &str) -> Result<(), LoadError> {
        let mut done = 0;
        while done < buf.len() {
            match self.z.read(&mut buf[done..]) {
                Ok(0) => {
                    return Err(LoadError::file(
                        self.path,
                        format!(
                            "truncated: mesh {} ends after {} decompressed bytes, in its {what}",
                            self.index,
                            self.read + done as u64
                        ),
                    ));
                }
                Ok(n) => done += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => {
                    return Err(LoadError::file(
                        self.path,
                        format!("corrupt compressed data in mesh {} ({what}): {e}", self.index),
                    ));
                }
            }
        }
        self.read += done as u64;
        Ok(())
    }

    fn u32(&mut self, what: &str) -> Result<u32, LoadError> {
        let mut b = [0; 4];
        self.fill(&mut b, what)?;
        Ok(u32::from_le_bytes(b))
    }

    fn u64(&mut self, what: &str) -> Result<u64, LoadError> {
        let mut b = [0; 8];
        self.fill(&mut b, what)?;
        Ok(u64::from_le_bytes(b))
    }

    /// Reads `count` records of `size` bytes, handing each (with its number) to `f`, in chunks of about 64 KiB
    /// so that nothing is allocated ahead of the data and the decoder is called once per chunk.
    fn records(
        &mut self,
        count: u64,
        size: usize,
        what: &str,
        mut f: impl FnMut(u64, &[u8]) -> Result<(), LoadError>,
    ) -> Result<(), LoadError> {
        let per_chunk = ((1 << 16) / size).max(1);
        let mut chunk = vec![0u8; per_chunk * size];
        let mut done = 0u64;
        while done < count {
            let n = (count - done).min(per_chunk as u64) as usize;
            let buf = &mut chunk[..n * size];
            self.fill(buf, what)?;
            for r in buf.chunks_exact(size) {
                f(done, r)?;
                done += 1;
            }
        }
        Ok(())
    }

    /// Reads `count` groups of `N` finite floats (`f64` when `double`), handing each group to `f`.
    fn floats<const N: usize>(
        &mut self,
        count: u64,
        double: bool,
        what: &str,
        mut f: impl FnMut([f32; N]),
    ) -> Result<(), LoadError> {
        let size = if double { 8 } else { 4 };
        let (path, index) = (self.path, self.index);
        self.records(count, N * size, what, |i, g| {
            let v: [f32; N] = std::array::from_fn(|k| {
                let b = &g[k * size..(k + 1) * size];
                if double {
                    f64::from_le_bytes(b.try_into().unwrap_or_default()) as f32
                } else {
                    f32::from_le_bytes(b.try_into().unwrap_or_default())
                }
            });
            if !v.iter().all(|x| x.is_finite()) {
                let m = format!("mesh {index}: {what} {i} is not finite (or out of single-precision range)");
                return Err(LoadError::file(path, m));
            }
            f(v);
            Ok(())
        })
    }
}

/// What a mesh's stream starts with.
struct Counts {
    flags: u32,
    vertices: u64,
    triangles: u64,
}

/// Reads the flags, the name (version 4) and the counts, and checks the counts against what `compressed`
/// bytes could hold and against `max_decoded`, before anything is allocated for them.
fn read_counts(s: &mut Stream, version: u16, compressed: usize, max_decoded: u64) -> Result<Counts, LoadError> {
    let flags = s.u32("flags")?;
    let (path, index) = (s.path, s.index);
    let err = |m: String| LoadError::file(path, format!("mesh {index}: {m}"));
    if version == 4 {
        let mut name_len = 0;
        let mut b = [0u8; 1];
        loop {
            s.fill(&mut b, "name")?;
            if b[0] == 0 {
                break;
            }
            name_len += 1;
            if name_len > MAX_NAME {
                return Err(err(format!("the name is over {MAX_NAME} bytes")));
            }
        }
    }
    let vertices = s.u64("vertex count")?;
    let triangles = s.u64("triangle count")?;
    if vertices > u64::from(u32::MAX) {
        return Err(err(format!("{vertices} vertices: more than 32-bit indices can address")));
    }
    let fsize: u64 = if flags & DOUBLE != 0 { 8 } else { 4 };
    let floats_per_vertex = 3
        + if flags & HAS_NORMALS != 0 { 3 } else { 0 }
        + if flags & HAS_UVS != 0 { 2 } else { 0 }
        + if flags & HAS_COLORS != 0 { 3 } else { 0 };
    let payload = vertices
        .checked_mul(floats_per_vertex * fsize)
        .and_then(|v| triangles.checked_mul(12).and_then(|t| v.checked_add(t)));
    let most = (compressed as u64).saturating_mul(MAX_INFLATE_RATIO);
    if payload.is_none_or(|p| p > most) {
        return Err(err(format!(
            "claims {vertices} vertices and {triangles} triangles, more than its {compressed} compressed bytes can hold"
        )));
    }
    // What is built: positions and normals 12 bytes a vertex, texture coordinates 8, triangles 12.
    let built = vertices * (12 + 12 + if flags & HAS_UVS != 0 { 8 } else { 0 }) + triangles * 12;
    if built > max_decoded {
        return Err(err(format!(
            "{vertices} vertices and {triangles} triangles would take {built} bytes, over the memory limit of \
             {max_decoded} bytes (raise --memory-limit)"
        )));
    }
    Ok(Counts { flags, vertices, triangles })
}

/// Parses mesh `shape_index` of a `.serialized` file's bytes, allowing at most `max_decoded` bytes for the
/// decompressed data and the mesh built from it; `path` is only used in messages.
pub fn parse_serialized(
    bytes: &[u8],
    shape_index: u32,
    path: &Path,
    max_decoded: u64,
) -> Result<LoadedMesh, LoadError> {
    let version = header(bytes, 0, path)?;
    let offset = mesh_offset(bytes, version, shape_index, path)?;
    if offset != 0 {
        let v = header(bytes, offset, path)?;
        if v != version {
            let e = format!("mesh {shape_index} has version {v}, the file's first mesh {version}");
            return Err(LoadError::at(path, Position::Byte(offset as u64), e));
        }
    }
    let compressed = &bytes[offset + 4..];
    let mut s = Stream { z: ZlibDecoder::new(compressed), path, index: shape_index, read: 0 };
    let Counts { flags, vertices, triangles } = read_counts(&mut s, version, compressed.len(), max_decoded)?;
    let double = flags & DOUBLE != 0;
    let err = |m: String| LoadError::file(path, format!("mesh {shape_index}: {m}"));

    let mut mesh = Mesh::default();
    s.floats::<3>(vertices, double, "vertex position", |p| mesh.positions.push(Vec3::new(p[0], p[1], p[2])))?;
    if flags & HAS_NORMALS != 0 {
        let mut normals = Vec::new();
        s.floats::<3>(vertices, double, "vertex normal", |n| normals.push(Vec3::new(n[0], n[1], n[2])))?;
        mesh.normals = Some(normals);
    }
    if flags & HAS_UVS != 0 {
        let mut uvs = Vec::new();
        s.floats::<2>(vertices, double, "texture coordinate", |t| uvs.push(Vec2::new(t[0], t[1])))?;
        mesh.uvs = Some(uvs);
    }
    if flags & HAS_COLORS != 0 {
        s.floats::<3>(vertices, double, "vertex colour", |_| {})?;
    }
    s.records(triangles, 12, "triangles", |t, r| {
        let idx: [u32; 3] = std::array::from_fn(|k| u32::from_le_bytes([0, 1, 2, 3].map(|j| r[4 * k + j])));
        if let Some(&bad) = idx.iter().find(|&&i| u64::from(i) >= vertices) {
            return Err(err(format!("triangle {t} uses vertex {bad}, but there are {vertices}")));
        }
        mesh.indices.push(idx);
        Ok(())
    })?;
    // Reading on to the stream's end checks its Adler-32 trailer (data past the mesh is ignored, as Mitsuba does).
    let mut rest = [0u8; 1];
    if let Err(e) = s.z.read(&mut rest) {
        return Err(err(format!("corrupt or truncated compressed data after the triangles: {e}")));
    }
    let format = if version == 4 { "Mitsuba serialized (version 4)" } else { "Mitsuba serialized (version 3)" };
    Ok(LoadedMesh { mesh, file_vertices: vertices as usize, format })
}

#[cfg(test)]
mod tests {
    use super::*;
    use flate2::Compression;
    use flate2::write::ZlibEncoder;
    use std::io::Write;

    /// One mesh's bytes (header and stream) in version 4, single precision.
    fn mesh_bytes(positions: &[[f32; 3]], tris: &[[u32; 3]], flags: u32) -> Vec<u8> {
        let mut raw = Vec::new();
        raw.extend(flags.to_le_bytes());
        raw.extend(b"name\0");
        raw.extend((positions.len() as u64).to_le_bytes());
        raw.extend((tris.len() as u64).to_le_bytes());
        for p in positions {
            p.iter().for_each(|x| raw.extend(x.to_le_bytes()));
        }
        for t in tris {
            t.iter().for_each(|x| raw.extend(x.to_le_bytes()));
        }
        let mut z = ZlibEncoder::new(Vec::new(), Compression::default());
        z.write_all(&raw).unwrap();
        let mut out = vec![0x1C, 0x04, 4, 0];
        out.extend(z.finish().unwrap());
        out
    }

    #[test]
    fn reads_one_triangle() {
        let b = mesh_bytes(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], &[[0, 1, 2]], 0x1000);
        let m = parse_serialized(&b, 0, Path::new("t.serialized"), 1 << 20).unwrap();
        assert_eq!(m.mesh.positions.len(), 3);
        assert_eq!(m.mesh.indices, vec![[0, 1, 2]]);
    }

    #[test]
    fn every_truncation_is_an_error() {
        let b = mesh_bytes(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], &[[0, 1, 2]], 0x1000);
        for n in 0..b.len() {
            assert!(parse_serialized(&b[..n], 0, Path::new("t.serialized"), 1 << 20).is_err(), "{n}");
        }
    }
}
