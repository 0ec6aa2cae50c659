//! Stanford PLY: ASCII, binary little-endian and binary big-endian. The header and binary entries are read by
//! ply-rs-bw; ASCII lines are read here, to check that each holds exactly the values the header declares and
//! to report a bad value by line without echoing the line.
//!
//! Elements read: `vertex` (`x`, `y`, `z` of any scalar type; `nx`, `ny`, `nz` when all three are present;
//! texture coordinates `u`, `v` or `s`, `t`, or with a `texture_` prefix, as Mitsuba's reader accepts them),
//! `face` (list `vertex_indices` or `vertex_index`, polygons of any size fan-triangulated) and `tristrips` (list
//! `vertex_indices`, strips separated by −1, as in igea.ply). The other scalar properties of `vertex` and
//! `face` become mesh attributes by Mitsuba's rules ([`attribute_groups`]): colours, weights and other values
//! that its `mesh_attribute` texture reads (a value that is not finite reads zero, as a texture coordinate
//! does). Other elements and properties are read past and ignored. A file with only a `vertex` element is a
//! point cloud.
//!
//! Memory is bounded by the file's size: the element counts the header claims are checked against the bytes
//! that follow it before anything is allocated (every entry needs at least one byte per scalar in binary, two
//! in ASCII), so a 1 KB file claiming 10^12 vertices is refused at once; entries are decoded one at a time
//! straight into the mesh's arrays, never into a list per entry; a first pass over the faces counts the
//! triangles so every array is allocated once at its exact size; and a mesh that would decode to more than
//! [`super::decoded_limit`] of the file's size (polygons of hundreds of one-byte indices, each giving a
//! 12-byte triangle) is refused before it is allocated.

use super::{LoadedMesh, check_decoded_size};
use crate::geometry::{Mesh, MeshAttribute, Vec3};
use crate::scene::error::{LoadError, Position, line_col};
use crate::text::{plural, quote_bytes};
use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{ElementDef, Encoding, Header, Property, PropertyAccess, PropertyType, ScalarType};
use std::path::Path;

/// What is kept of one entry: a vertex's position and normal (bit i of `has` set when component i was
/// present), or a face's or strip's index list; and the entry's other scalars, in the header's order (the first
/// [`MAX_EXTRA`]), for its attributes.
#[derive(Clone, Debug, Default)]
struct Entry {
    p: [f64; 3],
    n: [f64; 3],
    t: [f64; 2],
    has: u8,
    list: Vec<i64>,
    extra: [f64; MAX_EXTRA],
    extra_count: usize,
}

/// Scalars of an entry beyond the position, normal and texture coordinates that are kept for attributes; the
/// rest are read past.
const MAX_EXTRA: usize = 16;

/// The slot (0–7: x, y, z, nx, ny, nz, u, v) a standard scalar property fills, under the names Mitsuba's reader
/// accepts; `None` for the other properties, which are kept for attributes.
fn standard_slot(name: &str) -> Option<usize> {
    Some(match name {
        "x" => 0,
        "y" => 1,
        "z" => 2,
        "nx" => 3,
        "ny" => 4,
        "nz" => 5,
        "u" | "s" | "texture_u" | "texture_s" => 6,
        "v" | "t" | "texture_v" | "texture_t" => 7,
        _ => return None,
    })
}

/// An attribute value as stored: a value that is not finite in 32 bits reads zero, as a texture coordinate does.
fn finite_or_zero(v: f64) -> f32 {
    let v = v as f32;
    if v.is_finite() { v } else { 0.0 }
}

/// A mesh attribute made of some of an element's extra scalars.
#[derive(Clone, Debug, PartialEq)]
struct AttributeGroup {
    /// `vertex_…` or `face_…`.
    name: String,
    /// Positions of its values among the entry's extra scalars.
    fields: Vec<usize>,
}

/// The attributes Mitsuba's PLY reader makes of an element's extra scalar properties `names` (in the header's
/// order), named with `kind` (`vertex_` or `face_`): `r`, `g`, `b` (and `a`), or `red`, `green`, `blue` (and
/// `alpha`), anywhere in the list, give `{kind}color`; then runs of consecutive properties sharing a prefix
/// and numbered by one of the sequences `x y z w`, `r g b a`, `0 1 2 3` or `1 2 3 4` after an underscore give
/// `{kind}{prefix}` (`{kind}{prefix}_color` for `r g b`), when the run has 1 or 3 of them; anything else is
/// read past (Mitsuba warns). So `color_0 color_1 color_2` is `vertex_color` and `weight_0` is `face_weight`.
fn attribute_groups(kind: &str, names: &[&str]) -> Vec<AttributeGroup> {
    const SEQUENCES: [[char; 4]; 4] =
        [['x', 'y', 'z', 'w'], ['r', 'g', 'b', 'a'], ['0', '1', '2', '3'], ['1', '2', '3', '4']];
    let mut groups = Vec::new();
    let find = |n: &str| names.iter().position(|&m| m == n);
    let bare = [["r", "g", "b", "a"], ["red", "green", "blue", "alpha"]]
        .into_iter()
        .find_map(|set| Some(([find(set[0])?, find(set[1])?, find(set[2])?], find(set[3]))));
    if let Some((rgb, alpha)) = bare {
        groups.push(AttributeGroup { name: format!("{kind}color"), fields: rgb.into_iter().chain(alpha).collect() });
    }
    let reserved = |n: &str| {
        matches!(n, "r" | "g" | "b" | "a") || (bare.is_some() && matches!(n, "red" | "green" | "blue" | "alpha"))
    };
    // The run being read: its prefix, sequence and fields.
    let mut run: Run = None;
    let mut seen: Vec<&str> = Vec::new();
    type Run<'a> = Option<(&'a str, usize, Vec<usize>)>;
    fn flush<'a>(run: &mut Run<'a>, seen: &mut Vec<&'a str>, groups: &mut Vec<AttributeGroup>, kind: &str) {
        if let Some((prefix, sequence, fields)) = run.take() {
            seen.push(prefix);
            if fields.len() == 1 || fields.len() == 3 {
                let color = if sequence == 1 { "_color" } else { "" };
                groups.push(AttributeGroup { name: format!("{kind}{prefix}{color}"), fields });
            }
        }
    }
    for (i, &name) in names.iter().enumerate() {
        if reserved(name) {
            continue;
        }
        let split = name.rsplit_once('_').and_then(|(prefix, post)| {
            let mut c = post.chars();
            let (Some(ch), None) = (c.next(), c.next()) else { return None };
            Some((prefix, ch))
        });
        let Some((prefix, ch)) = split else {
            flush(&mut run, &mut seen, &mut groups, kind);
            continue;
        };
        if run.as_ref().is_some_and(|(p, ..)| *p != prefix) {
            flush(&mut run, &mut seen, &mut groups, kind);
        }
        match &mut run {
            None if seen.contains(&prefix) => {}
            None => {
                if let Some(sequence) = SEQUENCES.iter().position(|s| s[0] == ch) {
                    run = Some((prefix, sequence, vec![i]));
                }
            }
            Some((_, sequence, fields)) => {
                if fields.len() < 4 && SEQUENCES[*sequence][fields.len()] == ch {
                    fields.push(i);
                } else {
                    // Out of sequence: the attribute is dropped.
                    seen.push(prefix);
                    run = None;
                }
            }
        }
    }
    flush(&mut run, &mut seen, &mut groups, kind);
    groups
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

impl Entry {
    fn set_scalar(&mut self, name: &str, v: f64) {
        let Some(slot) = standard_slot(name) else {
            if let Some(e) = self.extra.get_mut(self.extra_count) {
                *e = v;
                self.extra_count += 1;
            }
            return;
        };
        match slot {
            0..=2 => self.p[slot] = v,
            3..=5 => self.n[slot - 3] = v,
            _ => self.t[slot - 6] = v,
        }
        self.has |= 1 << slot;
    }
}

fn is_index_list(name: &str) -> bool {
    name == "vertex_indices" || name == "vertex_index"
}

impl PropertyAccess for Entry {
    fn new() -> Self {
        Self::default()
    }
    fn set_property(&mut self, name: &str, property: Property) {
        if let Some(v) = scalar(&property) {
            return self.set_scalar(name, v);
        }
        if !is_index_list(name) {
            return;
        }
        self.list = match property {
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

fn size_of(t: &ScalarType) -> u64 {
    match t {
        ScalarType::Char | ScalarType::UChar => 1,
        ScalarType::Short | ScalarType::UShort => 2,
        ScalarType::Int | ScalarType::UInt | ScalarType::Float => 4,
        ScalarType::Double => 8,
    }
}

fn type_name(t: &ScalarType) -> &'static str {
    match t {
        ScalarType::Char => "char",
        ScalarType::UChar => "uchar",
        ScalarType::Short => "short",
        ScalarType::UShort => "ushort",
        ScalarType::Int => "int",
        ScalarType::UInt => "uint",
        ScalarType::Float => "float",
        ScalarType::Double => "double",
    }
}

/// Smallest number of bytes one entry of `e` can take.
fn min_entry_bytes(e: &ElementDef, encoding: Encoding) -> u64 {
    e.properties
        .values()
        .map(|p| match (&p.data_type, encoding) {
            // In ASCII every value is at least one digit and one separator.
            (_, Encoding::Ascii) => 2,
            (PropertyType::Scalar(t), _) => size_of(t),
            (PropertyType::List(count, _), _) => size_of(count),
        })
        .sum()
}

/// The kinds of element read.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Vertex,
    Face,
    Strips,
    Other,
}

fn kind_of(e: &ElementDef) -> Kind {
    match e.name.as_str() {
        "vertex" => Kind::Vertex,
        "face" => Kind::Face,
        "tristrips" => Kind::Strips,
        _ => Kind::Other,
    }
}

/// Where the reader is in the data: a byte offset and, for ASCII, the line.
#[derive(Clone, Copy)]
struct Cursor {
    offset: usize,
    line: u32,
}

/// Reads the entries of one element one at a time.
struct Reader<'a> {
    bytes: &'a [u8],
    path: &'a Path,
    encoding: Encoding,
    at: Cursor,
}

impl Reader<'_> {
    /// An error about entry `k` of `e`, which starts at `at`.
    fn error(&self, at: Cursor, e: &ElementDef, k: usize, what: impl std::fmt::Display) -> LoadError {
        let position = match self.encoding {
            Encoding::Ascii => Position::Line(at.line),
            _ => Position::Byte(at.offset as u64),
        };
        LoadError::at(self.path, position, format!("{} entry {k}: {what}", e.name))
    }

    /// Reads entry `k` of `e` into `out`; returns where the entry started.
    fn next(&mut self, e: &ElementDef, k: usize, out: &mut Entry) -> Result<Cursor, LoadError> {
        let start = self.at;
        match self.encoding {
            Encoding::Ascii => {
                let rest = &self.bytes[start.offset..];
                let Some(len) = rest.iter().position(|&b| b == b'\n').or((!rest.is_empty()).then_some(rest.len()))
                else {
                    return Err(self.error(start, e, k, "the file ends here"));
                };
                let line = &rest[..len];
                let line = line.strip_suffix(b"\r").unwrap_or(line);
                self.at =
                    Cursor { offset: start.offset + (len + 1).min(rest.len()), line: start.line.saturating_add(1) };
                *out = Entry::default();
                read_ascii_entry(line, e, out).map_err(|m| self.error(start, e, k, m))?;
            }
            encoding => {
                let mut rest = &self.bytes[start.offset..];
                let before = rest.len();
                let parser = Parser::<Entry>::new();
                let entry = match encoding {
                    Encoding::BinaryBigEndian => parser.read_big_endian_element(&mut rest, e),
                    _ => parser.read_little_endian_element(&mut rest, e),
                };
                *out = entry.map_err(|err| {
                    let what = if err.kind() == std::io::ErrorKind::UnexpectedEof {
                        "the file ends inside this entry".to_string()
                    } else {
                        crate::text::one_line(&err.to_string()).into_owned()
                    };
                    self.error(start, e, k, what)
                })?;
                self.at = Cursor { offset: start.offset + (before - rest.len()), line: start.line };
            }
        }
        Ok(start)
    }
}

/// Parses one ASCII value of type `t`; integers must fit their type, as a binary file's would.
fn ascii_value(tok: &[u8], t: &ScalarType) -> Result<f64, String> {
    let s = std::str::from_utf8(tok).map_err(|_| format!("{} is not a number", quote_bytes(tok)))?;
    let (lo, hi): (f64, f64) = match t {
        ScalarType::Float | ScalarType::Double => {
            return s.parse::<f64>().map_err(|_| format!("{} is not a number", quote_bytes(tok)));
        }
        ScalarType::Char => (i8::MIN.into(), i8::MAX.into()),
        ScalarType::UChar => (0.0, u8::MAX.into()),
        ScalarType::Short => (i16::MIN.into(), i16::MAX.into()),
        ScalarType::UShort => (0.0, u16::MAX.into()),
        ScalarType::Int => (i32::MIN.into(), i32::MAX.into()),
        ScalarType::UInt => (0.0, u32::MAX.into()),
    };
    let v: i64 = s.parse().map_err(|_| format!("{} is not an integer", quote_bytes(tok)))?;
    let v = v as f64;
    if v < lo || v > hi {
        return Err(format!("{} is out of range for type {} ({lo} to {hi})", quote_bytes(tok), type_name(t)));
    }
    Ok(v)
}

/// Reads one ASCII line holding exactly the values `e` declares.
fn read_ascii_entry(line: &[u8], e: &ElementDef, out: &mut Entry) -> Result<(), String> {
    let mut tokens = line.split(|b| b.is_ascii_whitespace()).filter(|t| !t.is_empty());
    let declared = e.properties.len();
    for (i, (name, p)) in e.properties.iter().enumerate() {
        let mut next = |what: &str| {
            tokens.next().ok_or_else(|| {
                format!(
                    "the line ends before {what} (property {} of {declared}: {})",
                    i + 1,
                    crate::text::shorten(name)
                )
            })
        };
        match &p.data_type {
            PropertyType::Scalar(t) => {
                let v = ascii_value(next("a value")?, t)?;
                out.set_scalar(name, v);
            }
            PropertyType::List(count_type, item_type) => {
                let count = ascii_value(next("a list length")?, count_type)?;
                if count < 0.0 {
                    return Err(format!("list length {count} is negative"));
                }
                let keep = is_index_list(name);
                if keep {
                    out.list.clear();
                }
                for _ in 0..count as u64 {
                    let v = ascii_value(next("the list's values")?, item_type)?;
                    if keep {
                        if v.fract() != 0.0 {
                            return Err(format!("vertex index {v} is not an integer"));
                        }
                        out.list.push(v as i64);
                    }
                }
            }
        }
    }
    let extra = tokens.count();
    if extra > 0 {
        return Err(format!(
            "{} after the {} the header declares",
            plural(extra as u64, "extra value", "extra values"),
            plural(declared as u64, "property", "properties")
        ));
    }
    Ok(())
}

/// The triangles of a face (a fan) or of a strip list, each checked against the `n` vertices; `emit` gets each
/// triangle. Strips are separated by −1; in each, triangle `j` is `(v_j, v_j+1, v_j+2)` with the first two
/// swapped on odd `j` so all keep the strip's orientation, and degenerate ones (two equal indices), which
/// strips use to turn corners, are dropped.
fn triangles(kind: Kind, list: &[i64], n: usize, mut emit: impl FnMut([u32; 3])) -> Result<(), String> {
    let check = |i: i64| -> Result<u32, String> {
        if i < 0 || i as u64 >= n as u64 {
            return Err(format!(
                "vertex index {i} is out of range (there {})",
                if n == 1 { "is 1 vertex".to_string() } else { format!("are {n} vertices") }
            ));
        }
        Ok(i as u32)
    };
    if kind == Kind::Face {
        if list.len() < 3 {
            return Err(format!("a face needs at least 3 vertices, found {}", list.len()));
        }
        let a = check(list[0])?;
        let mut b = check(list[1])?;
        for &c in &list[2..] {
            let c = check(c)?;
            emit([a, b, c]);
            b = c;
        }
        return Ok(());
    }
    for strip in list.split(|&i| i == -1) {
        // A strip of one or two vertices is legal and makes no triangle, but its indices must still be valid.
        for &i in strip {
            check(i)?;
        }
        for (j, w) in strip.windows(3).enumerate() {
            let (a, b, c) = (w[0] as u32, w[1] as u32, w[2] as u32);
            if a == b || b == c || a == c {
                continue;
            }
            emit(if j % 2 == 0 { [a, b, c] } else { [b, a, c] });
        }
    }
    Ok(())
}

/// Parses a PLY file.
pub fn parse_ply(bytes: &[u8], path: &Path) -> Result<LoadedMesh, LoadError> {
    let mut rest: &[u8] = bytes;
    let header: Header = Parser::<Entry>::new()
        .read_header(&mut rest)
        .map_err(|e| LoadError::file(path, format!("bad PLY header: {}", ply_message(&e.to_string()))))?;
    let header_len = bytes.len() - rest.len();
    let header_line = line_col(bytes, header_len).0;
    let header_err = |msg: String| LoadError::at(path, Position::Line(header_line.saturating_sub(1).max(1)), msg);
    let layout = Layout::of(&header, rest.len()).map_err(header_err)?;
    let format = match header.encoding {
        Encoding::Ascii => "PLY (ASCII)",
        Encoding::BinaryLittleEndian => "PLY (binary little-endian)",
        Encoding::BinaryBigEndian => "PLY (binary big-endian)",
    };
    let mut reader =
        Reader { bytes, path, encoding: header.encoding, at: Cursor { offset: header_len, line: header_line } };
    let (vertices, faces) = read_vertices(&header, &layout, &mut reader)?;
    let Triangles { indices, attributes: face_attributes } = read_triangles(&header, &layout, &mut reader, &faces)?;
    let attributes = (layout.vertex_groups.into_iter().zip(vertices.attributes))
        .chain(layout.face_groups.into_iter().zip(face_attributes))
        .map(|(g, values)| MeshAttribute { name: g.name, dim: g.fields.len(), values })
        .collect();
    let (has_normals, has_uvs) = (layout.has_normals, layout.has_uvs);
    let mesh = Mesh {
        positions: vertices.positions,
        normals: has_normals.then_some(vertices.normals),
        indices,
        uvs: has_uvs.then_some(vertices.uvs),
        attributes,
    };
    Ok(LoadedMesh { mesh, file_vertices: layout.vertices, format })
}

/// What the header says the file holds, checked before anything is read: the vertex count, which optional
/// vertex properties are present, and the attribute groups of the vertices and faces.
struct Layout {
    vertices: usize,
    has_normals: bool,
    has_uvs: bool,
    vertex_groups: Vec<AttributeGroup>,
    face_groups: Vec<AttributeGroup>,
}

impl Layout {
    /// The layout of `header`, with `available` bytes after it; an error message for a header that cannot
    /// describe a mesh, or whose counts need more bytes than follow it (refused before anything is allocated).
    fn of(header: &Header, available: usize) -> Result<Layout, String> {
        let mut needed: u64 = 0;
        for e in header.elements.values() {
            let per = min_entry_bytes(e, header.encoding);
            if per == 0 && e.count > 0 {
                return Err(format!("element '{}' has {} entries but no properties", e.name, e.count));
            }
            needed = needed.saturating_add(per.saturating_mul(e.count as u64));
        }
        if needed > available as u64 {
            return Err(format!(
                "the header declares elements needing at least {needed} bytes, but only {available} bytes follow \
                 it (truncated file or impossible counts)"
            ));
        }
        let Some(vdef) = header.elements.get("vertex") else {
            return Err("no 'vertex' element".into());
        };
        let scalar_property =
            |c: &str| matches!(vdef.properties.get(c).map(|p| &p.data_type), Some(PropertyType::Scalar(_)));
        if let Some(c) = ["x", "y", "z"].into_iter().find(|c| !scalar_property(c)) {
            return Err(format!("the 'vertex' element has no scalar property '{c}'"));
        }
        for e in header.elements.values().filter(|e| matches!(kind_of(e), Kind::Face | Kind::Strips)) {
            let integer_list = e.properties.values().any(|p| {
                let integer = |t: &ScalarType| !matches!(t, ScalarType::Float | ScalarType::Double);
                is_index_list(&p.name) && matches!(p.data_type, PropertyType::List(_, ref t) if integer(t))
            });
            if !integer_list {
                return Err(format!("element '{}' has no integer list 'vertex_indices'", e.name));
            }
        }
        let groups_of = |kind: &str, e: &ElementDef| {
            let scalars = e.properties.values().filter(|p| matches!(p.data_type, PropertyType::Scalar(_)));
            let names: Vec<&str> =
                scalars.filter(|p| standard_slot(&p.name).is_none()).take(MAX_EXTRA).map(|p| p.name.as_str()).collect();
            attribute_groups(kind, &names)
        };
        Ok(Layout {
            vertices: vdef.count,
            has_normals: ["nx", "ny", "nz"].iter().all(|c| scalar_property(c)),
            // Texture coordinates under any of the names Mitsuba's reader accepts.
            has_uvs: [("u", "v"), ("texture_u", "texture_v"), ("s", "t"), ("texture_s", "texture_t")]
                .iter()
                .any(|(u, v)| scalar_property(u) && scalar_property(v)),
            vertex_groups: groups_of("vertex_", vdef),
            face_groups: header.elements.get("face").map_or_else(Vec::new, |f| groups_of("face_", f)),
        })
    }
}

/// Scalars per entry of the groups `g`.
fn dims(g: &[AttributeGroup]) -> u64 {
    g.iter().map(|g| g.fields.len() as u64).sum()
}

/// A mesh's vertex arrays, as read.
struct Vertices {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    uvs: Vec<glam::Vec2>,
    attributes: Vec<Vec<f32>>,
}

/// Where the file's elements start, the triangles its faces make, and the bytes the mesh decodes to so far.
struct Faces {
    starts: Vec<Cursor>,
    triangles: u64,
    decoded: u64,
}

/// The first pass: every entry checked and the triangles counted; the vertices, allocated at their exact count,
/// are filled on the way. Where each element starts is remembered for the second pass.
fn read_vertices(header: &Header, layout: &Layout, reader: &mut Reader) -> Result<(Vertices, Faces), LoadError> {
    let n = layout.vertices;
    let mut v = Vertices {
        positions: Vec::new(),
        normals: Vec::new(),
        uvs: Vec::new(),
        attributes: vec![Vec::new(); layout.vertex_groups.len()],
    };
    let mut faces = Faces { starts: Vec::new(), triangles: 0, decoded: 0 };
    let mut entry = Entry::default();
    for e in header.elements.values() {
        faces.starts.push(reader.at);
        let kind = kind_of(e);
        if kind == Kind::Vertex {
            let per_vertex = std::mem::size_of::<Vec3>() as u64 * if layout.has_normals { 2 } else { 1 }
                + if layout.has_uvs { 8 } else { 0 }
                + 4 * dims(&layout.vertex_groups);
            faces.decoded += n as u64 * per_vertex;
            check_decoded_size(reader.path, reader.bytes.len(), faces.decoded)?;
            for (values, g) in v.attributes.iter_mut().zip(&layout.vertex_groups) {
                values.reserve_exact(n * g.fields.len());
            }
            v.positions.reserve_exact(n);
            v.normals.reserve_exact(if layout.has_normals { n } else { 0 });
            v.uvs.reserve_exact(if layout.has_uvs { n } else { 0 });
        }
        for k in 0..e.count {
            let at = reader.next(e, k, &mut entry)?;
            match kind {
                Kind::Vertex => {
                    let p = Vec3::new(entry.p[0] as f32, entry.p[1] as f32, entry.p[2] as f32);
                    if !p.is_finite() {
                        let [x, y, z] = entry.p;
                        let what = format!("a coordinate is not finite (or too large for 32 bits): {x}, {y}, {z}");
                        return Err(reader.error(at, e, k, what));
                    }
                    v.positions.push(p);
                    if layout.has_normals {
                        let nv = Vec3::new(entry.n[0] as f32, entry.n[1] as f32, entry.n[2] as f32);
                        v.normals.push(if nv.is_finite() { nv.normalize_or_zero() } else { Vec3::ZERO });
                    }
                    if layout.has_uvs {
                        let t = glam::Vec2::new(entry.t[0] as f32, entry.t[1] as f32);
                        v.uvs.push(if t.is_finite() { t } else { glam::Vec2::ZERO });
                    }
                    for (values, g) in v.attributes.iter_mut().zip(&layout.vertex_groups) {
                        values.extend(g.fields.iter().map(|&f| finite_or_zero(entry.extra[f])));
                    }
                }
                Kind::Face | Kind::Strips => {
                    triangles(kind, &entry.list, n, |_| faces.triangles += 1).map_err(|m| reader.error(at, e, k, m))?;
                }
                Kind::Other => {}
            }
        }
    }
    faces.decoded += faces.triangles * (12 + 4 * dims(&layout.face_groups));
    check_decoded_size(reader.path, reader.bytes.len(), faces.decoded)?;
    Ok((v, faces))
}

/// A mesh's triangles and their face attributes, as read.
struct Triangles {
    indices: Vec<[u32; 3]>,
    attributes: Vec<Vec<f32>>,
}

/// The second pass: the triangles, into an array of the exact size, each with its face's attributes (a
/// polygon's for each triangle of its fan; zeros for a strip's, which has none).
fn read_triangles(
    header: &Header,
    layout: &Layout,
    reader: &mut Reader,
    faces: &Faces,
) -> Result<Triangles, LoadError> {
    let count = faces.triangles as usize;
    let mut indices: Vec<[u32; 3]> = Vec::new();
    indices.reserve_exact(count);
    let mut attributes: Vec<Vec<f32>> = vec![Vec::new(); layout.face_groups.len()];
    for (values, g) in attributes.iter_mut().zip(&layout.face_groups) {
        values.reserve_exact(count * g.fields.len());
    }
    let mut entry = Entry::default();
    for (e, &start) in header.elements.values().zip(&faces.starts) {
        let kind = kind_of(e);
        if !matches!(kind, Kind::Face | Kind::Strips) {
            continue;
        }
        reader.at = start;
        for k in 0..e.count {
            let at = reader.next(e, k, &mut entry)?;
            let emit = |t| {
                indices.push(t);
                for (values, g) in attributes.iter_mut().zip(&layout.face_groups) {
                    let face = kind == Kind::Face;
                    values.extend(g.fields.iter().map(|&f| if face { finite_or_zero(entry.extra[f]) } else { 0.0 }));
                }
            };
            triangles(kind, &entry.list, layout.vertices, emit).map_err(|m| reader.error(at, e, k, m))?;
        }
    }
    Ok(Triangles { indices, attributes })
}

/// ply-rs-bw's message for a bad header, on one line: without its own line counter (relative to the
/// element, so misleading next to ours) and without the Rust debug dumps of its grammar's errors.
fn ply_message(s: &str) -> String {
    let mut t = s.split_whitespace().collect::<Vec<_>>().join(" ");
    if let Some(rest) = t.strip_prefix("Line ")
        && let Some((n, after)) = rest.split_once(": ")
        && n.chars().all(|c| c.is_ascii_digit())
    {
        t = after.to_string();
    }
    // "Couldn't parse line. String: '...' Error: ParseError { location: LineCol { ... }, expected: ... }"
    if let Some(i) = t.find(" Error: ParseError") {
        t.truncate(i);
        t.push_str(" (not a valid PLY header line)");
    }
    crate::text::one_line(&t).into_owned()
}
