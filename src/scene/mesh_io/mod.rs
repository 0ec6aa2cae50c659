//! Mesh files: Wavefront OBJ ([`parse_obj`]), Stanford PLY ([`parse_ply`]) and Mitsuba's compressed
//! `.serialized` ([`parse_serialized`]), loaded into a [`Mesh`].
//!
//! The OBJ and PLY readers keep every vertex of the file, in file order, as the first [`LoadedMesh::file_vertices`]
//! positions (the report renders each of them as a sphere, referenced by a face or not), check every index and
//! coordinate, and report errors with the file and the line or byte offset. Neither panics on any input, and
//! neither allocates more than [`decoded_limit`] of the file's size: with the file's own bytes, memory stays
//! under four times the file's size plus [`DECODE_SLACK`].

mod curves;
mod obj;
mod ply;
mod serialized;

pub use curves::{CurveFile, parse_curves};
pub use obj::parse_obj;
pub use ply::parse_ply;
pub use serialized::parse_serialized;

use crate::geometry::Mesh;
use crate::scene::error::{LoadError, MESH_FILE_LIMIT, read_file_limited};
use std::path::Path;

/// A mesh as read from a file.
#[derive(Clone, Debug)]
pub struct LoadedMesh {
    /// The triangles (empty for a point cloud). Positions past `file_vertices` are copies made where an OBJ
    /// vertex carries two different normals.
    pub mesh: Mesh,
    /// Number of vertices in the file: `mesh.positions[..file_vertices]` are exactly the file's vertices.
    pub file_vertices: usize,
    /// The file format, for messages ("OBJ", "PLY (binary little-endian)", ...).
    pub format: &'static str,
}

impl LoadedMesh {
    /// The file's vertices (without the copies made for split normals).
    pub fn vertices(&self) -> &[crate::geometry::Vec3] {
        &self.mesh.positions[..self.file_vertices]
    }
}

/// The mesh formats, by file extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    /// `.obj`
    Obj,
    /// `.ply`
    Ply,
    /// `.serialized` (Mitsuba's compressed format; the first mesh of the file)
    Serialized,
}

impl MeshFormat {
    /// The format of `path` by its extension (case-insensitive), or `None`.
    pub fn of_path(path: &Path) -> Option<Self> {
        match path.extension()?.to_str()?.to_ascii_lowercase().as_str() {
            "obj" => Some(Self::Obj),
            "ply" => Some(Self::Ply),
            "serialized" => Some(Self::Serialized),
            _ => None,
        }
    }
}

/// Bytes of decoded mesh (positions, normals, triangles) allowed per byte of file, beyond [`DECODE_SLACK`].
/// Real files decode to less than their size or a little more (a binary triangle of 13 bytes becomes 12, an
/// ASCII vertex of 20 bytes 16); only contrived ones exceed it, such as polygons of hundreds of one-byte
/// indices, each index a 12-byte triangle.
pub const DECODE_RATIO: u64 = 3;

/// Decoded bytes always allowed, whatever the file's size: 64 MiB.
pub const DECODE_SLACK: u64 = 64 << 20;

/// Most bytes a mesh file of `file_len` bytes may decode to: [`DECODE_RATIO`] × its size + [`DECODE_SLACK`].
pub fn decoded_limit(file_len: usize) -> u64 {
    (file_len as u64).saturating_mul(DECODE_RATIO).saturating_add(DECODE_SLACK)
}

/// Refuses a mesh that would decode to more than [`decoded_limit`] (checked before allocating it).
fn check_decoded_size(path: &Path, file_len: usize, decoded: u64) -> Result<(), LoadError> {
    let limit = decoded_limit(file_len);
    if decoded > limit {
        return Err(LoadError::file(
            path,
            format!(
                "would decode to {decoded} bytes of vertices and triangles, over the limit of {limit} bytes \
                 ({DECODE_RATIO} times the file's size plus {DECODE_SLACK}): faces with very many corners, or \
                 values stored in fewer bytes than they decode to"
            ),
        ));
    }
    Ok(())
}

/// Parses mesh data of a known format; `path` is only used in messages.
pub fn parse_mesh(bytes: &[u8], format: MeshFormat, path: &Path) -> Result<LoadedMesh, LoadError> {
    match format {
        MeshFormat::Obj => parse_obj(bytes, path),
        MeshFormat::Ply => parse_ply(bytes, path),
        // Compressed: its own bound, the default memory limit beyond the OBJ and PLY readers' one.
        MeshFormat::Serialized => parse_serialized(
            bytes,
            0,
            path,
            decoded_limit(bytes.len()).saturating_add(crate::settings::DEFAULT_MEMORY_LIMIT),
        ),
    }
}

/// Loads an OBJ, PLY or serialized file, chosen by extension.
pub fn load_mesh(path: &Path) -> Result<LoadedMesh, LoadError> {
    let Some(format) = MeshFormat::of_path(path) else {
        return Err(LoadError::file(path, "unknown mesh format: expected a .obj, .ply or .serialized file"));
    };
    let bytes = read_file_limited(path, MESH_FILE_LIMIT)?;
    parse_mesh(&bytes, format, path)
}
