//! Ray files and hits files: the exchange format of `raylab trace` and of the Embree comparison kit
//! (`../shared/peers/embree/README.md`), so that two libraries can be timed on exactly the same rays.
//!
//! A ray file is little-endian: the 8-byte magic [`MAGIC`] (`"RAYS\0\0\0\1"`), a `u64` ray count `n`, then `n`
//! records of eight `f32`: `ox oy oz tmin dx dy dz tmax`. Directions are unit vectors, `0 ≤ tmin ≤ tmax`
//! (`tmax` may be `+inf`). A hits file is one `f32` per ray, the hit distance or `+inf` for a miss.
//!
//! Reading checks everything before a ray is traced: the magic, that the count is what the file's size holds
//! (before allocating anything for it), at most [`MAX_RAYS`] rays, and every record (finite origin, finite
//! unit direction, `tmin` finite and non-negative, `tmax` not below it). Errors name the file, the ray and
//! its byte offset.

use glam::Vec3;
use std::io::Read;
use std::path::Path;

/// The first eight bytes of a ray file.
pub const MAGIC: [u8; 8] = *b"RAYS\0\0\0\x01";

/// Bytes before the first record: the magic and the count.
pub const HEADER_BYTES: u64 = 16;

/// Bytes of one record.
pub const RECORD_BYTES: u64 = 32;

/// Most rays a file may hold: 2^27 (a 4 GiB file), far above the 307,200 of a 640×480 set, and a bound on the
/// memory a header can make `raylab trace` ask for.
pub const MAX_RAYS: u64 = 1 << 27;

/// Largest allowed difference between a direction's length and 1 (rounding a unit vector to `f32` moves its
/// length by about 10⁻⁷; a direction further off was not normalised).
pub const UNIT_TOLERANCE: f32 = 1e-4;

/// One ray of a ray file: `origin + t · dir` for `t` in `(t_min, t_max)`. Laid out as the file's record (32
/// bytes, with glam's unpadded `Vec3`; the tracer turns it into a [`crate::geometry::Ray`]).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct RayRecord {
    /// Where the ray starts.
    pub origin: Vec3,
    /// Start of the interval searched.
    pub t_min: f32,
    /// Unit direction.
    pub dir: Vec3,
    /// End of the interval searched (`+inf` for none).
    pub t_max: f32,
}

impl RayRecord {
    /// The record's eight numbers in file order.
    pub fn to_array(&self) -> [f32; 8] {
        let (o, d) = (self.origin, self.dir);
        [o.x, o.y, o.z, self.t_min, d.x, d.y, d.z, self.t_max]
    }

    /// A record from eight numbers in file order (unchecked; see [`RayRecord::check`]).
    pub fn from_array(a: [f32; 8]) -> Self {
        RayRecord { origin: Vec3::new(a[0], a[1], a[2]), t_min: a[3], dir: Vec3::new(a[4], a[5], a[6]), t_max: a[7] }
    }

    /// What is wrong with the record, if anything (see the module documentation).
    pub fn check(&self) -> Result<(), String> {
        if !self.origin.is_finite() {
            return Err(format!("origin {} is not finite", show(self.origin)));
        }
        if !self.dir.is_finite() {
            return Err(format!("direction {} is not finite", show(self.dir)));
        }
        let len = self.dir.length();
        if (len - 1.0).abs() > UNIT_TOLERANCE {
            return Err(format!(
                "direction {} has length {len}, not 1 (the format's directions are unit vectors)",
                show(self.dir)
            ));
        }
        if !(self.t_min.is_finite() && self.t_min >= 0.0) {
            return Err(format!("tmin {} is not a finite number >= 0", self.t_min));
        }
        if self.t_max.is_nan() || self.t_max < self.t_min {
            return Err(format!("tmax {} is below tmin {} (or not a number)", self.t_max, self.t_min));
        }
        Ok(())
    }
}

fn show(v: Vec3) -> String {
    format!("({}, {}, {})", v.x, v.y, v.z)
}

/// A ray file or hits file that cannot be read, or written.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {message}")]
pub struct RayFileError {
    /// The file, as given.
    pub path: String,
    /// What is wrong.
    pub message: String,
}

impl RayFileError {
    fn new(path: &Path, message: impl Into<String>) -> Self {
        RayFileError { path: crate::text::quote(&path.to_string_lossy()), message: message.into() }
    }
}

/// The ray count a file of `file_len` bytes starting with `header` holds, checked against its size and
/// [`MAX_RAYS`] (the only allocation that follows is of that size).
pub fn check_header(header: &[u8], file_len: u64) -> Result<u64, String> {
    if header.len() < 8 || file_len < 8 {
        return Err(format!("file too short for the magic ({file_len} bytes; a ray file starts with 16)"));
    }
    if header[..8] != MAGIC {
        return Err(format!(
            "not a ray file: the magic is {} (expected 52 41 59 53 00 00 00 01, \"RAYS\\0\\0\\0\\1\")",
            header[..8].iter().map(|b| format!("{b:02x}")).collect::<Vec<_>>().join(" ")
        ));
    }
    if header.len() < 16 || file_len < HEADER_BYTES {
        return Err(format!("file too short for the ray count ({file_len} bytes; the header is 16)"));
    }
    let n = u64::from_le_bytes(header[8..16].try_into().expect("eight bytes"));
    if n == 0 {
        return Err("the file holds no rays (count 0)".into());
    }
    if n > MAX_RAYS {
        return Err(format!("ray count {n} is over the limit of {MAX_RAYS}"));
    }
    let need = HEADER_BYTES + n * RECORD_BYTES;
    if file_len != need {
        let held = (file_len - HEADER_BYTES) as f64 / RECORD_BYTES as f64;
        return Err(format!(
            "ray count {n} needs {need} bytes, the file has {file_len} ({} records){}",
            if held.fract() == 0.0 { format!("{held}") } else { format!("{held:.2}") },
            if file_len < need { ": truncated" } else { ": unexpected bytes after the rays" }
        ));
    }
    Ok(n)
}

/// Parses a whole ray file held in memory; `path` is only used in messages.
pub fn parse_rays(bytes: &[u8], path: &Path) -> Result<Vec<RayRecord>, RayFileError> {
    let n = check_header(bytes, bytes.len() as u64).map_err(|m| RayFileError::new(path, m))?;
    let mut rays = Vec::with_capacity(n as usize);
    for (i, rec) in bytes[HEADER_BYTES as usize..].chunks_exact(RECORD_BYTES as usize).enumerate() {
        let mut a = [0f32; 8];
        for (x, b) in a.iter_mut().zip(rec.chunks_exact(4)) {
            *x = f32::from_le_bytes(b.try_into().expect("four bytes"));
        }
        let r = RayRecord::from_array(a);
        r.check().map_err(|m| {
            let offset = HEADER_BYTES + i as u64 * RECORD_BYTES;
            RayFileError::new(path, format!("ray {i} (byte offset {offset}): {m}"))
        })?;
        rays.push(r);
    }
    Ok(rays)
}

/// Reads and checks a ray file (see the module documentation). The header is checked against the file's size
/// before the rays are read, so a header claiming more rays than the file holds allocates nothing.
pub fn read_rays(path: &Path) -> Result<Vec<RayRecord>, RayFileError> {
    let err = |m: String| RayFileError::new(path, m);
    let mut f = std::fs::File::open(path).map_err(|e| err(format!("cannot open: {e}")))?;
    let meta = f.metadata().map_err(|e| err(format!("cannot read: {e}")))?;
    if !meta.is_file() {
        return Err(err("is not a regular file".into()));
    }
    let len = meta.len();
    let mut header = [0u8; HEADER_BYTES as usize];
    let got = read_up_to(&mut f, &mut header).map_err(|e| err(format!("cannot read: {e}")))?;
    check_header(&header[..got], len).map_err(err)?;
    let mut bytes = Vec::with_capacity(len as usize);
    bytes.extend_from_slice(&header);
    f.take(len - HEADER_BYTES).read_to_end(&mut bytes).map_err(|e| err(format!("cannot read: {e}")))?;
    if bytes.len() as u64 != len {
        return Err(err(format!("the file changed while being read ({} of {len} bytes)", bytes.len())));
    }
    parse_rays(&bytes, path)
}

/// Fills as much of `buf` as the reader has.
fn read_up_to(r: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match r.read(&mut buf[got..])? {
            0 => break,
            k => got += k,
        }
    }
    Ok(got)
}

/// The bytes of a ray file holding `rays`.
pub fn encode_rays(rays: &[RayRecord]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_BYTES as usize + rays.len() * RECORD_BYTES as usize);
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&(rays.len() as u64).to_le_bytes());
    for r in rays {
        for x in r.to_array() {
            out.extend_from_slice(&x.to_le_bytes());
        }
    }
    out
}

/// Writes `rays` to `path` atomically, after checking every record (a file this writes is one the reader
/// accepts).
pub fn write_rays(path: &Path, rays: &[RayRecord]) -> Result<(), RayFileError> {
    if rays.is_empty() || rays.len() as u64 > MAX_RAYS {
        return Err(RayFileError::new(path, format!("cannot write {} rays (1 to {MAX_RAYS})", rays.len())));
    }
    for (i, r) in rays.iter().enumerate() {
        r.check().map_err(|m| RayFileError::new(path, format!("ray {i} would be invalid: {m}")))?;
    }
    crate::atomic::write_atomic(path, &encode_rays(rays))
        .map_err(|e| RayFileError::new(path, format!("cannot write: {e}")))
}

/// The bytes of a hits file: one little-endian `f32` per ray.
pub fn encode_hits(t: &[f32]) -> Vec<u8> {
    t.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// Writes a hits file atomically.
pub fn write_hits(path: &Path, t: &[f32]) -> Result<(), RayFileError> {
    crate::atomic::write_atomic(path, &encode_hits(t))
        .map_err(|e| RayFileError::new(path, format!("cannot write: {e}")))
}

/// Reads a hits file of `expected` rays.
pub fn read_hits(path: &Path, expected: usize) -> Result<Vec<f32>, RayFileError> {
    let err = |m: String| RayFileError::new(path, m);
    let len = std::fs::metadata(path).map_err(|e| err(format!("cannot open: {e}")))?.len();
    if len != expected as u64 * 4 {
        return Err(err(format!("{len} bytes, expected {} (4 per ray for {expected} rays)", expected as u64 * 4)));
    }
    let bytes = std::fs::read(path).map_err(|e| err(format!("cannot read: {e}")))?;
    Ok(bytes.chunks_exact(4).map(|b| f32::from_le_bytes(b.try_into().expect("four bytes"))).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ray(i: usize) -> RayRecord {
        let d = Vec3::new(1.0, i as f32, -2.0).normalize();
        RayRecord {
            origin: Vec3::new(i as f32, 0.5, -0.25),
            t_min: 0.0,
            dir: d,
            t_max: if i.is_multiple_of(2) { f32::INFINITY } else { 3.5 },
        }
    }

    #[test]
    fn round_trip_and_header_checks() {
        let rays: Vec<RayRecord> = (0..5).map(ray).collect();
        let bytes = encode_rays(&rays);
        assert_eq!(bytes.len(), 16 + 5 * 32);
        assert_eq!(&bytes[..8], b"RAYS\0\0\0\x01");
        assert_eq!(parse_rays(&bytes, Path::new("r")).unwrap(), rays);
        let p = Path::new("r.rays");
        let e = |b: &[u8]| parse_rays(b, p).unwrap_err().to_string();
        assert!(e(&bytes[..4]).contains("too short"), "{}", e(&bytes[..4]));
        assert!(e(&bytes[..12]).contains("too short"));
        assert!(e(&bytes[..bytes.len() - 1]).contains("truncated"));
        let mut extra = bytes.clone();
        extra.push(0);
        assert!(e(&extra).contains("after the rays"));
        let mut magic = bytes.clone();
        magic[7] = 2;
        assert!(e(&magic).contains("not a ray file"));
        let mut huge = bytes.clone();
        huge[8..16].copy_from_slice(&1_000_000_000_000u64.to_le_bytes());
        assert!(e(&huge).contains("over the limit"));
        let mut zero = bytes[..16].to_vec();
        zero[8..16].copy_from_slice(&0u64.to_le_bytes());
        assert!(e(&zero).contains("no rays"));
    }

    #[test]
    fn bad_records_are_named() {
        let mut rays: Vec<RayRecord> = (0..3).map(ray).collect();
        for (field, value, expect) in [
            (0, f32::NAN, "origin"),
            (4, f32::NAN, "direction"),
            (5, 7.0, "length"),
            (3, -1.0, "tmin"),
            (3, f32::INFINITY, "tmin"),
            (7, f32::NAN, "tmax"),
        ] {
            let mut a = rays[1].to_array();
            a[field] = value;
            rays[2] = RayRecord::from_array(a);
            let msg = parse_rays(&encode_rays(&rays), Path::new("x.rays")).unwrap_err().to_string();
            assert!(msg.contains("ray 2 (byte offset 80)") && msg.contains(expect), "{msg}");
        }
    }
}
