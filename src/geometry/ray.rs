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
        // The other two axes in cyclic order from a table, and the components from an array rather than by
        // `Vec3A`'s index operator (a branch per component): this runs for every ray.
        const NEXT: [[usize; 2]; 3] = [[1, 2], [2, 0], [0, 1]];
        let [mut kx, mut ky] = NEXT[kz];
        let d = dir.to_array();
        // Swap to preserve the winding, so that the sign of the edge functions is consistent.
        if d[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        // The reciprocal of the dominant component is the reciprocal direction's: one division fewer.
        let inv_dir = dir.recip();
        let sz = inv_dir.to_array()[kz];
        let len2 = dir.length_squared();
        Ray {
            origin,
            dir,
            inv_dir,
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
    #[cfg(target_arch = "x86_64")]
    {
        // The same steps on all three coordinates at once: every ray spawned takes this, and Rust's saturating
        // float-to-int casts cost about seven instructions a coordinate in the scalar form.
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is part of the x86_64 baseline.
        unsafe {
            let (pv, nv): (__m128, __m128) = (p.into(), n.into());
            let of = _mm_mul_ps(nv, _mm_set1_ps(INT_SCALE));
            // `as i32` semantics for a unit normal: truncation, NaN lanes zero.
            let of = _mm_and_si128(_mm_cvttps_epi32(of), _mm_castps_si128(_mm_cmpord_ps(of, of)));
            // Away from zero: add the offset to the bits of positive coordinates, subtract it from negative ones
            // (conditional negation, `(of ^ m) - m` with `m` all ones where p < 0).
            let neg = _mm_castps_si128(_mm_cmplt_ps(pv, _mm_setzero_ps()));
            let delta = _mm_sub_epi32(_mm_xor_si128(of, neg), neg);
            let moved = _mm_castsi128_ps(_mm_add_epi32(_mm_castps_si128(pv), delta));
            let abs = _mm_andnot_ps(_mm_set1_ps(-0.0), pv);
            let small = _mm_cmplt_ps(abs, _mm_set1_ps(ORIGIN));
            let near = _mm_add_ps(pv, _mm_mul_ps(_mm_set1_ps(FLOAT_SCALE), nv));
            Vec3::from(_mm_or_ps(_mm_and_ps(small, near), _mm_andnot_ps(small, moved)))
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let of = n * INT_SCALE;
        let step = |p: f32, of: f32, n: f32| -> f32 {
            let i = of as i32;
            let bits = p.to_bits() as i32;
            let moved = f32::from_bits((if p < 0.0 { bits.wrapping_sub(i) } else { bits.wrapping_add(i) }) as u32);
            if p.abs() < ORIGIN { p + FLOAT_SCALE * n } else { moved }
        };
        Vec3::new(step(p.x, of.x, n.x), step(p.y, of.y, n.y), step(p.z, of.z, n.z))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The per-coordinate form of the offset, as Wächter and Binder give it.
    fn offset_reference(p: Vec3, n: Vec3) -> Vec3 {
        let step = |p: f32, n: f32| -> f32 {
            let i = (n * 256.0) as i32;
            let bits = p.to_bits() as i32;
            let moved = f32::from_bits((if p < 0.0 { bits.wrapping_sub(i) } else { bits.wrapping_add(i) }) as u32);
            if p.abs() < 1.0 / 32.0 { p + (1.0 / 65536.0) * n } else { moved }
        };
        Vec3::new(step(p.x, n.x), step(p.y, n.y), step(p.z, n.z))
    }

    #[test]
    fn the_offset_is_the_per_coordinate_rule_bit_for_bit() {
        let mut state = 0x1234_5678_9abc_def0u64;
        let mut rnd = || {
            state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            (state >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
        };
        let scales = [0.0, 1e-3, 0.03, 1.0, 1e3, 1e6];
        for k in 0..20_000 {
            let s = scales[k % scales.len()];
            let p = Vec3::new(rnd() * s, rnd() * s, rnd() * s);
            let n = Vec3::new(rnd(), rnd(), rnd()).normalize_or(Vec3::Z);
            let (a, b) = (offset_ray_origin(p, n), offset_reference(p, n));
            assert_eq!([a.x.to_bits(), a.y.to_bits(), a.z.to_bits()], [b.x.to_bits(), b.y.to_bits(), b.z.to_bits()]);
        }
        let signed_zero = Vec3::new(-0.0, 0.0, -0.0);
        let n = Vec3::new(-1.0, 0.0, 0.0);
        assert_eq!(offset_ray_origin(signed_zero, n).to_array(), offset_reference(signed_zero, n).to_array());
        let nan = Vec3::new(f32::NAN, 1.0, 2.0);
        let (a, b) = (offset_ray_origin(Vec3::ONE, nan), offset_reference(Vec3::ONE, nan));
        assert_eq!(a.y.to_bits(), b.y.to_bits());
        assert_eq!(a.z.to_bits(), b.z.to_bits());
    }
}
