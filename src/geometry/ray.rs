use super::Vec3;

/// A ray `origin + t * dir`, with the per-ray constants the box and triangle tests reuse.
#[derive(Clone, Copy, Debug)]
pub struct Ray {
    /// Where the ray starts.
    pub origin: Vec3,
    /// Direction; need not be normalised (distances are in units of its length).
    pub dir: Vec3,
    /// Component-wise reciprocal of `dir` (infinite where a component is zero).
    pub inv_dir: Vec3,
    /// `1 / |dir|²`, which the sphere test would otherwise divide by twice per primitive.
    pub(crate) inv_len2: f32,
    /// `|dir|`, so that the sphere test takes `|dir|·√Δ` instead of `√(|dir|²·Δ)`, a product that overflows or
    /// underflows for long or short directions.
    pub(crate) len: f32,
    /// Watertight triangle test constants (Woop, Benthin and Wald 2013): `[Sx, Sy, Sz]`.
    pub(crate) shear: [f32; 3],
    /// Axis permutation for the watertight test: `[kx, ky, kz]`, `kz` the dominant axis.
    pub(crate) axes: [u8; 3],
    /// A primitive the ray starts on and moves away from, so that it cannot hit it again, or [`Ray::NO_PRIM`];
    /// primitive sets may skip its test (see [`Ray::leaving`]).
    pub leaves_prim: u32,
}

impl Ray {
    /// A ray from `origin` along `dir` (which must not be the zero vector; the queries are exact for the range
    /// of [`crate::geometry::SupportedRange`]).
    #[inline]
    pub fn new(origin: Vec3, dir: Vec3) -> Self {
        let a = dir.abs();
        let kz = if a.x >= a.y && a.x >= a.z {
            0
        } else if a.y >= a.z {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        // Swap to preserve the winding, so that the sign of the edge functions is consistent.
        // (Indexed as an array: a `Vec3A` indexed by a run-time axis is a chain of branches.)
        let d = dir.to_array();
        if d[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        let sz = 1.0 / d[kz];
        let len2 = dir.length_squared();
        Ray {
            origin,
            dir,
            inv_dir: dir.recip(),
            inv_len2: 1.0 / len2,
            len: len2.sqrt(),
            shear: [d[kx] * sz, d[ky] * sz, sz],
            axes: [kx as u8, ky as u8, kz as u8],
            leaves_prim: Self::NO_PRIM,
        }
    }

    /// [`Ray::leaves_prim`] of a ray that starts on no primitive.
    pub const NO_PRIM: u32 = u32::MAX;

    /// A ray leaving primitive `prim`, which the caller guarantees it cannot hit again: it starts on a sphere
    /// or triangle and moves to the outer side of the sphere or off the triangle's plane. Skipping that one
    /// test is exact, and for shadow rays it is a test saved per ray: the primitive a ray starts on lies in
    /// the first leaf it enters (the idea of the primitive-ID test of Woo et al. 1996, used beside the origin
    /// offset rather than instead of it).
    #[inline]
    pub fn leaving(origin: Vec3, dir: Vec3, prim: u32) -> Self {
        Ray { leaves_prim: prim, ..Ray::new(origin, dir) }
    }

    /// The point at parameter `t`.
    #[inline]
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + self.dir * t
    }
}

/// Moves a surface point off the surface along `n` (the side the new ray leaves from) so that the new ray does
/// not hit the surface it starts on. The offset is a fixed number of units in the last place of each
/// coordinate, so it scales with the magnitude of the point and works for scenes of any size: Wächter and
/// Binder, "A Fast and Robust Method for Avoiding Self-Intersection", Ray Tracing Gems (2019), ch. 6.
#[inline]
pub fn offset_ray_origin(p: Vec3, n: Vec3) -> Vec3 {
    const ORIGIN: f32 = 1.0 / 32.0;
    const FLOAT_SCALE: f32 = 1.0 / 65536.0;
    const INT_SCALE: f32 = 256.0;
    let of = n * INT_SCALE;
    let step = |p: f32, of: f32, n: f32| -> f32 {
        let i = of as i32;
        let bits = p.to_bits() as i32;
        let moved = f32::from_bits((if p < 0.0 { bits.wrapping_sub(i) } else { bits.wrapping_add(i) }) as u32);
        if p.abs() < ORIGIN { p + FLOAT_SCALE * n } else { moved }
    };
    Vec3::new(step(p.x, of.x, n.x), step(p.y, of.y, n.y), step(p.z, of.z, n.z))
}
