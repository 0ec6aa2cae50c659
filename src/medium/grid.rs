//! Mitsuba's `gridvolume`: values on a regular grid over the unit cube of its local frame, read from a `.vol`
//! file (Mitsuba's binary volume format) and looked up with trilinear interpolation or the nearest voxel,
//! clamped at the edges (Dr.Jit's texture lookup: voxel `i` has its centre at `(i + 0.5) / res`).
//!
//! The file: the bytes `VOL`, the version 3, an `i32` encoding (1: `f32`, the only one read), the resolution
//! (three `i32`), the channel count (`i32`, 1 or 3), the bounding box (six `f32`, used with `use_grid_bbox`),
//! then the values, channels innermost and x fastest, little-endian.

use crate::geometry::Vec3;
use crate::texture::WrapMode;

/// A grid of values.
#[derive(Clone, Debug, PartialEq)]
pub struct VolumeGrid {
    /// Voxels along x, y and z.
    pub res: [usize; 3],
    /// Values per voxel (1 or 3).
    pub channels: usize,
    /// The values, channels innermost, then x, y and z.
    pub data: Vec<f32>,
    /// The largest value of any channel.
    pub max: f32,
    /// The bounding box the file gives (min, max).
    pub bbox: (Vec3, Vec3),
}

/// Header bytes before the values.
const HEADER: usize = 48;

impl VolumeGrid {
    /// Parses a `.vol` file's bytes.
    pub fn parse(bytes: &[u8]) -> Result<Self, String> {
        if bytes.len() < HEADER || &bytes[..3] != b"VOL" {
            return Err("not a Mitsuba volume file (it does not start with VOL and a 48-byte header)".into());
        }
        if bytes[3] != 3 {
            return Err(format!("volume file version {} (only version 3 is read)", bytes[3]));
        }
        let int = |at: usize| i32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]);
        let float = |at: usize| f32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]);
        let encoding = int(4);
        if encoding != 1 {
            return Err(format!("volume encoding {encoding} (only 1, 32-bit floats, is read)"));
        }
        let (x, y, z, channels) = (int(8), int(12), int(16), int(20));
        if x <= 0 || y <= 0 || z <= 0 {
            return Err(format!("volume resolution {x} × {y} × {z} is not positive"));
        }
        if channels != 1 && channels != 3 {
            return Err(format!("{channels} channels (1 or 3 are read)"));
        }
        let count = (x as u64) * (y as u64) * (z as u64) * (channels as u64);
        let need = count.saturating_mul(4).saturating_add(HEADER as u64);
        if need != bytes.len() as u64 {
            return Err(format!(
                "the header declares {x} × {y} × {z} voxels of {channels} channel(s), {need} bytes, but the file has {}",
                bytes.len()
            ));
        }
        let data: Vec<f32> =
            bytes[HEADER..].chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
        if let Some(i) = data.iter().position(|v| !v.is_finite()) {
            return Err(format!("value {i} is not finite"));
        }
        let max = data.iter().fold(0.0f32, |m, &v| m.max(v));
        let bbox = (Vec3::new(float(24), float(28), float(32)), Vec3::new(float(36), float(40), float(44)));
        Ok(VolumeGrid { res: [x as usize, y as usize, z as usize], channels: channels as usize, data, max, bbox })
    }

    /// The value at local point `p` (the unit cube spans the grid): trilinear between voxel centres, or the
    /// nearest voxel, the voxels beyond the grid's faces given by `wrap` (Mitsuba's `wrap_mode`: clamped,
    /// repeated or mirrored, as Dr.Jit's texture lookup); a one-channel grid in all three channels.
    pub fn eval(&self, p: Vec3, nearest: bool, wrap: WrapMode) -> Vec3 {
        let [rx, ry, rz] = self.res;
        let at = |ix: usize, iy: usize, iz: usize| -> Vec3 {
            let i = ((iz * ry + iy) * rx + ix) * self.channels;
            if self.channels == 1 {
                Vec3::splat(self.data[i])
            } else {
                Vec3::new(self.data[i], self.data[i + 1], self.data[i + 2])
            }
        };
        let coord = |v: f32, r: usize| v * r as f32 - 0.5;
        // Saturating casts: a point far outside the grid stays at the clamped edge (or wraps from there).
        let index = |i: f32, r: usize| wrap.wrap(i as i64, r as i64);
        if nearest {
            let idx = |v: f32, r: usize| index((v * r as f32).floor(), r);
            return at(idx(p.x, rx), idx(p.y, ry), idx(p.z, rz));
        }
        let split = |v: f32, r: usize| {
            let x = coord(v, r);
            let f = x.floor();
            (index(f, r), index(f + 1.0, r), x - f)
        };
        let (x0, x1, fx) = split(p.x, rx);
        let (y0, y1, fy) = split(p.y, ry);
        let (z0, z1, fz) = split(p.z, rz);
        let lerp = |a: Vec3, b: Vec3, t: f32| a * (1.0 - t) + b * t;
        let plane = |z: usize| lerp(lerp(at(x0, y0, z), at(x1, y0, z), fx), lerp(at(x0, y1, z), at(x1, y1, z), fx), fy);
        lerp(plane(z0), plane(z1), fz)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(res: [i32; 3], channels: i32, values: &[f32]) -> Vec<u8> {
        let mut b = b"VOL".to_vec();
        b.push(3);
        for v in [1, res[0], res[1], res[2], channels] {
            b.extend(v.to_le_bytes());
        }
        for v in [0f32, 0.0, 0.0, 1.0, 1.0, 1.0].iter().chain(values) {
            b.extend(v.to_le_bytes());
        }
        b
    }

    #[test]
    fn values_are_read_and_interpolated_between_voxel_centres() {
        // 2 × 1 × 1, one channel: 1 at x = 0.25, 3 at x = 0.75, clamped beyond.
        let g = VolumeGrid::parse(&file([2, 1, 1], 1, &[1.0, 3.0])).unwrap();
        assert_eq!((g.res, g.channels, g.max), ([2, 1, 1], 1, 3.0));
        let clamp = WrapMode::Clamp;
        for (x, want) in [(0.0, 1.0), (0.25, 1.0), (0.5, 2.0), (0.625, 2.5), (0.75, 3.0), (1.0, 3.0)] {
            assert!((g.eval(Vec3::new(x, 0.5, 0.5), false, clamp).x - want).abs() < 1e-6, "at {x}");
        }
        assert_eq!(g.eval(Vec3::new(0.49, 0.5, 0.5), true, clamp), Vec3::ONE);
        assert_eq!(g.eval(Vec3::new(0.51, 0.5, 0.5), true, clamp), Vec3::splat(3.0));
        let rgb = VolumeGrid::parse(&file([1, 1, 1], 3, &[0.1, 0.2, 0.3])).unwrap();
        assert!((rgb.eval(Vec3::splat(0.3), false, clamp) - Vec3::new(0.1, 0.2, 0.3)).abs().max_element() < 1e-6);
    }

    /// Beyond the grid's faces: the edge voxel (clamp), the grid again (repeat), or the grid reflected (mirror),
    /// interpolated across the face as inside.
    #[test]
    fn wrap_modes_continue_the_grid_beyond_its_faces() {
        let g = VolumeGrid::parse(&file([2, 1, 1], 1, &[1.0, 3.0])).unwrap();
        let at = |x: f32, wrap| g.eval(Vec3::new(x, 0.5, 0.5), false, wrap).x;
        let cases = [
            (WrapMode::Clamp, [(1.0, 3.0), (1.25, 3.0), (-0.25, 1.0)]),
            (WrapMode::Repeat, [(1.0, 2.0), (1.25, 1.0), (-0.25, 3.0)]),
            (WrapMode::Mirror, [(1.0, 3.0), (1.25, 3.0), (-0.25, 1.0)]),
        ];
        for (wrap, points) in cases {
            for (x, want) in points {
                assert!((at(x, wrap) - want).abs() < 1e-6, "{wrap:?} at {x}: {}", at(x, wrap));
            }
        }
        assert_eq!(at(1.75, WrapMode::Mirror), 1.0);
        assert_eq!(g.eval(Vec3::new(1.3, 0.5, 0.5), true, WrapMode::Repeat), Vec3::ONE);
        assert_eq!(g.eval(Vec3::new(1e30, 0.5, 0.5), false, WrapMode::Clamp), Vec3::splat(3.0));
    }

    #[test]
    fn bad_files_are_errors() {
        let ok = file([2, 2, 2], 1, &[0.0; 8]);
        assert!(VolumeGrid::parse(&ok).is_ok());
        assert!(VolumeGrid::parse(&ok[..40]).unwrap_err().contains("48-byte header"));
        assert!(VolumeGrid::parse(&ok[..ok.len() - 4]).unwrap_err().contains("but the file has"));
        let mut huge = ok.clone();
        huge[8..12].copy_from_slice(&i32::MAX.to_le_bytes());
        assert!(VolumeGrid::parse(&huge).unwrap_err().contains("but the file has"));
        let mut nan = ok.clone();
        nan[48..52].copy_from_slice(&f32::NAN.to_le_bytes());
        assert!(VolumeGrid::parse(&nan).unwrap_err().contains("not finite"));
        let mut enc = ok;
        enc[4] = 2;
        assert!(VolumeGrid::parse(&enc).unwrap_err().contains("encoding 2"));
    }
}
