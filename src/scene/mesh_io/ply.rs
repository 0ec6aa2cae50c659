//! Stanford PLY through ply-rs-bw: ASCII, binary little-endian and binary big-endian.
//!
//! Elements read: `vertex` (`x`, `y`, `z` of any scalar type; `nx`, `ny`, `nz` when all three are present),
//! `face` (list `vertex_indices` or `vertex_index`, polygons of any size fan-triangulated) and `tristrips` (list
//! `vertex_indices`, strips separated by −1, as in igea.ply). Other elements and properties (colours, texture
//! coordinates, edges, ...) are read past and ignored. A file with only a `vertex` element is a point cloud.
//!
//! Before anything is allocated, the element counts the header claims are checked against the bytes that
//! follow it (every element needs at least one byte per scalar in binary, two in ASCII), so a 1 KB file
//! claiming 10^12 vertices is refused at once; ply-rs-bw then grows its buffers only as data is actually read.

use super::LoadedMesh;
use crate::geometry::{Mesh, Vec3};
use crate::scene::error::{LoadError, Position, line_col};
use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{ElementDef, Encoding, Header, Property, PropertyAccess, PropertyType, ScalarType};
use std::path::Path;

/// A vertex as read: position and optional normal (bit i of `has` set when component i was present).
#[derive(Clone, Copy, Debug, Default)]
struct Vertex {
    p: [f64; 3],
    n: [f64; 3],
    has: u8,
}

fn scalar(p: &Property) -> Option<f64> {
    Some(match *p {
        Property::Char(v) => v.into(),
        Property::UChar(v) => v.into(),
        Property::Short(v) => v.into(),
        Property::UShort(v) => v.into(),
        Property::Int(v) => v.into(),
        Property::UInt(v) => v.into(),
        Property::Float(v) => v.into(),
        Property::Double(v) => v,
        _ => return None,
    })
}

impl PropertyAccess for Vertex {
    fn new() -> Self {
        Self::default()
    }
    fn set_property(&mut self, name: &str, property: Property) {
        let (slot, bit) = match name {
            "x" => (&mut self.p[0], 0),
            "y" => (&mut self.p[1], 1),
            "z" => (&mut self.p[2], 2),
            "nx" => (&mut self.n[0], 3),
            "ny" => (&mut self.n[1], 4),
            "nz" => (&mut self.n[2], 5),
            _ => return,
        };
        if let Some(v) = scalar(&property) {
            *slot = v;
            self.has |= 1 << bit;
        }
    }
}

/// The index list of a `face` or `tristrips` element.
#[derive(Clone, Debug, Default)]
struct IndexList(Vec<i64>);

impl PropertyAccess for IndexList {
    fn new() -> Self {
        Self::default()
    }
    fn set_property(&mut self, name: &str, property: Property) {
        if name != "vertex_indices" && name != "vertex_index" {
            return;
        }
        self.0 = match property {
            Property::ListChar(v) => v.into_iter().map(i64::from).collect(),
            Property::ListUChar(v) => v.into_iter().map(i64::from).collect(),
            Property::ListShort(v) => v.into_iter().map(i64::from).collect(),
            Property::ListUShort(v) => v.into_iter().map(i64::from).collect(),
            Property::ListInt(v) => v.into_iter().map(i64::from).collect(),
            Property::ListUInt(v) => v.into_iter().map(i64::from).collect(),
            _ => return,
        };
    }
}

/// An element that is read past.
#[derive(Clone, Copy, Debug)]
struct Skip;

impl PropertyAccess for Skip {
    fn new() -> Self {
        Skip
    }
}

/// Smallest number of bytes one entry of `e` can take.
fn min_entry_bytes(e: &ElementDef, encoding: Encoding) -> u64 {
    let size = |t: &ScalarType| match t {
        ScalarType::Char | ScalarType::UChar => 1,
        ScalarType::Short | ScalarType::UShort => 2,
        ScalarType::Int | ScalarType::UInt | ScalarType::Float => 4,
        ScalarType::Double => 8,
    };
    e.properties
        .values()
        .map(|p| match (&p.data_type, encoding) {
            // In ASCII every value is at least one digit and one separator.
            (_, Encoding::Ascii) => 2,
            (PropertyType::Scalar(t), _) => size(t),
            (PropertyType::List(count, _), _) => size(count),
        })
        .sum()
}

/// Parses a PLY file.
pub fn parse_ply(bytes: &[u8], path: &Path) -> Result<LoadedMesh, LoadError> {
    let mut rest: &[u8] = bytes;
    let header: Header = Parser::<Skip>::new()
        .read_header(&mut rest)
        .map_err(|e| LoadError::file(path, format!("bad PLY header: {}", one_line(&e.to_string()))))?;
    let header_len = bytes.len() - rest.len();
    let encoding = header.encoding;
    let format = match encoding {
        Encoding::Ascii => "PLY (ASCII)",
        Encoding::BinaryLittleEndian => "PLY (binary little-endian)",
        Encoding::BinaryBigEndian => "PLY (binary big-endian)",
    };
    let header_err = |msg: String| {
        let (line, _) = line_col(bytes, header_len);
        LoadError::at(path, Position::Line(line.saturating_sub(1).max(1)), msg)
    };

    // Refuse impossible counts before reading (and so before allocating) anything.
    let mut needed: u64 = 0;
    for e in header.elements.values() {
        let per = min_entry_bytes(e, encoding);
        if per == 0 && e.count > 0 {
            return Err(header_err(format!("element '{}' has {} entries but no properties", e.name, e.count)));
        }
        needed = needed.saturating_add(per.saturating_mul(e.count as u64));
    }
    if needed > rest.len() as u64 {
        return Err(header_err(format!(
            "the header declares elements needing at least {needed} bytes, but only {} bytes follow it \
             (truncated file or impossible counts)",
            rest.len()
        )));
    }
    let Some(vdef) = header.elements.get("vertex") else {
        return Err(header_err("no 'vertex' element".into()));
    };
    for c in ["x", "y", "z"] {
        match vdef.properties.get(c).map(|p| &p.data_type) {
            Some(PropertyType::Scalar(_)) => {}
            _ => return Err(header_err(format!("the 'vertex' element has no scalar property '{c}'"))),
        }
    }
    let has_normals = ["nx", "ny", "nz"]
        .iter()
        .all(|c| matches!(vdef.properties.get(*c).map(|p| &p.data_type), Some(PropertyType::Scalar(_))));

    let mut vertices: Vec<Vertex> = Vec::new();
    let mut faces: Vec<IndexList> = Vec::new();
    let mut strips: Vec<IndexList> = Vec::new();
    // Where each element's data starts, so a bad entry found after reading can be pointed at.
    let mut starts = std::collections::HashMap::new();
    for e in header.elements.values() {
        starts.insert(e.name.clone(), bytes.len() - rest.len());
        let result = match e.name.as_str() {
            "vertex" => Parser::<Vertex>::new().read_payload_for_element(&mut rest, e, &header).map(|v| vertices = v),
            "face" | "tristrips" => {
                if !e.properties.values().any(|p| {
                    (p.name == "vertex_indices" || p.name == "vertex_index")
                        && matches!(p.data_type, PropertyType::List(_, ref t) if !matches!(t, ScalarType::Float | ScalarType::Double))
                }) {
                    return Err(header_err(format!("element '{}' has no integer list 'vertex_indices'", e.name)));
                }
                let lists = Parser::<IndexList>::new().read_payload_for_element(&mut rest, e, &header);
                lists.map(|l| if e.name == "face" { faces = l } else { strips = l })
            }
            _ => Parser::<Skip>::new().read_payload_for_element(&mut rest, e, &header).map(|_| ()),
        };
        if let Err(err) = result {
            let offset = bytes.len() - rest.len();
            let position = match encoding {
                // The reader has consumed the bad line: report the line of its last byte.
                Encoding::Ascii => Position::Line(line_col(bytes, offset.saturating_sub(1)).0),
                _ => Position::Byte(offset as u64),
            };
            return Err(LoadError::at(
                path,
                position,
                format!("cannot read element '{}': {}", e.name, one_line(&err.to_string())),
            ));
        }
    }
    // An entry of an element: its line in ASCII, else the element's start (entries vary in size).
    let entry = |element: &str, k: usize, what: String| {
        let start = starts.get(element).copied().unwrap_or(header_len);
        match encoding {
            Encoding::Ascii => {
                let (l, _) = line_col(bytes, start);
                LoadError::at(path, Position::Line(l.saturating_add(k.min(u32::MAX as usize) as u32)), what)
            }
            _ => LoadError::at(
                path,
                Position::Byte(start as u64),
                format!("in the '{element}' data starting here: {what}"),
            ),
        }
    };

    let n = vertices.len();
    let mut positions = Vec::with_capacity(n);
    let mut normals = Vec::with_capacity(if has_normals { n } else { 0 });
    for (i, v) in vertices.iter().enumerate() {
        let p = Vec3::new(v.p[0] as f32, v.p[1] as f32, v.p[2] as f32);
        if !p.is_finite() {
            return Err(entry("vertex", i, format!("vertex {i} has a coordinate that is not finite: {:?}", v.p)));
        }
        positions.push(p);
        if has_normals {
            let nv = Vec3::new(v.n[0] as f32, v.n[1] as f32, v.n[2] as f32);
            normals.push(if nv.is_finite() { nv.normalize_or_zero() } else { Vec3::ZERO });
        }
    }
    let check = |i: i64, element: &str, k: usize| -> Result<u32, LoadError> {
        if i < 0 || i as usize >= n {
            let what = format!("{element} entry {k} uses vertex index {i}, out of range (there are {n} vertices)");
            return Err(entry(element, k, what));
        }
        Ok(i as u32)
    };
    let mut indices: Vec<[u32; 3]> = Vec::new();
    for (k, f) in faces.iter().enumerate() {
        let f = &f.0;
        if f.len() < 3 {
            return Err(entry("face", k, format!("face {k} has {} vertices; a face needs at least 3", f.len())));
        }
        let a = check(f[0], "face", k)?;
        let mut b = check(f[1], "face", k)?;
        for &c in &f[2..] {
            let c = check(c, "face", k)?;
            indices.push([a, b, c]);
            b = c;
        }
    }
    for (k, s) in strips.iter().enumerate() {
        decode_strip(&s.0, &mut indices, |i| check(i, "tristrips", k))?;
    }
    let mesh = Mesh { positions, normals: has_normals.then_some(normals), indices, uvs: None };
    Ok(LoadedMesh { mesh, file_vertices: n, format })
}

/// Decodes triangle strips separated by −1: in each strip, triangle `j` is `(v_j, v_j+1, v_j+2)`, with the first
/// two swapped on odd `j` so all triangles keep the strip's orientation. Degenerate triangles (two equal
/// indices), which strips use to turn corners, are dropped.
fn decode_strip(
    list: &[i64],
    out: &mut Vec<[u32; 3]>,
    check: impl Fn(i64) -> Result<u32, LoadError>,
) -> Result<(), LoadError> {
    for strip in list.split(|&i| i == -1) {
        for (j, w) in strip.windows(3).enumerate() {
            let (a, b, c) = (check(w[0])?, check(w[1])?, check(w[2])?);
            if a == b || b == c || a == c {
                continue;
            }
            out.push(if j % 2 == 0 { [a, b, c] } else { [b, a, c] });
        }
        // A strip of one or two vertices is legal and makes no triangle, but its indices must still be valid.
        if strip.len() < 3 {
            for &i in strip {
                check(i)?;
            }
        }
    }
    Ok(())
}

/// ply-rs-bw's message on one line, without its own line counter (relative to the element, so misleading next
/// to ours), at most 300 characters.
fn one_line(s: &str) -> String {
    let mut t = s.split_whitespace().collect::<Vec<_>>().join(" ");
    if let Some(rest) = t.strip_prefix("Line ")
        && let Some((n, after)) = rest.split_once(": ")
        && n.chars().all(|c| c.is_ascii_digit())
    {
        t = after.to_string();
    }
    if t.len() > 300 {
        let mut cut = 300;
        while !t.is_char_boundary(cut) {
            cut -= 1;
        }
        t.truncate(cut);
        t.push_str("...");
    }
    t
}
