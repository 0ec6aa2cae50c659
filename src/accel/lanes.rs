//! Lanes of `f32` for the primitive tests that run on several primitives at once (`geometry::packs`): four in
//! an SSE register on the baseline path, eight in an AVX register on the AVX2 and AVX-512 paths. The tests are
//! written once over [`Lanes`], with the operations of the scalar tests in the same order and no fused
//! multiply-add, so every path gives the scalar test's answer bit for bit.

/// A register of `N` `f32` lanes and the operations the packed primitive tests use. Comparisons return a mask
/// (all bits set in a true lane), to be combined with `and`/`or` and read with [`Lanes::bits`].
pub trait Lanes: Copy {
    /// Lanes per register.
    const N: usize;

    /// Loads `N` floats from `p`.
    ///
    /// # Safety
    /// `p` must point to `N` readable floats aligned to `4·N` bytes, and the processor must support the
    /// register's instruction set (see the implementing type).
    unsafe fn load(p: *const f32) -> Self;

    /// `x` in every lane.
    ///
    /// # Safety
    /// The processor must support the register's instruction set.
    unsafe fn splat(x: f32) -> Self;

    /// Stores the lanes to `out[..N]`.
    fn store(self, out: &mut [f32]);

    /// Lane-wise `self − o`.
    fn sub(self, o: Self) -> Self;
    /// Lane-wise `self · o`.
    fn mul(self, o: Self) -> Self;
    /// Lane-wise minimum (SSE's `minps` rule: `o` where either is NaN).
    fn min(self, o: Self) -> Self;
    /// Lane-wise maximum (SSE's `maxps` rule: `o` where either is NaN).
    fn max(self, o: Self) -> Self;
    /// Lane-wise `self ≤ o` (false for NaN).
    fn le(self, o: Self) -> Self;
    /// Lane-wise `self < o` (false for NaN).
    fn lt(self, o: Self) -> Self;
    /// Lane-wise `self > o` (false for NaN).
    fn gt(self, o: Self) -> Self;
    /// Bitwise and of masks.
    fn and(self, o: Self) -> Self;
    /// Bitwise or of masks.
    fn or(self, o: Self) -> Self;
    /// Bit `k` set where lane `k` of the mask is.
    fn bits(self) -> u32;
}

/// Four lanes in an SSE register (every x86-64 processor has SSE2; elsewhere glam's portable form).
impl Lanes for glam::Vec4 {
    const N: usize = 4;

    #[inline(always)]
    unsafe fn load(p: *const f32) -> Self {
        // SAFETY: the caller's (four readable floats).
        unsafe { glam::Vec4::from_slice(std::slice::from_raw_parts(p, 4)) }
    }
    #[inline(always)]
    unsafe fn splat(x: f32) -> Self {
        glam::Vec4::splat(x)
    }
    #[inline(always)]
    fn store(self, out: &mut [f32]) {
        self.write_to_slice(&mut out[..4]);
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        self - o
    }
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        self * o
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        glam::Vec4::min(self, o)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        glam::Vec4::max(self, o)
    }
    #[inline(always)]
    fn le(self, o: Self) -> Self {
        bitwise::mask(self.cmple(o))
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Self {
        bitwise::mask(self.cmplt(o))
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Self {
        bitwise::mask(self.cmpgt(o))
    }
    #[inline(always)]
    fn and(self, o: Self) -> Self {
        bitwise::and(self, o)
    }
    #[inline(always)]
    fn or(self, o: Self) -> Self {
        bitwise::or(self, o)
    }
    #[inline(always)]
    fn bits(self) -> u32 {
        bitwise::bits(self)
    }
}

/// The bitwise operations on four-lane masks glam does not offer: SSE2 on x86-64, arrays elsewhere.
#[cfg(target_arch = "x86_64")]
mod bitwise {
    use std::arch::x86_64::*;

    // SAFETY (every block): SSE2 is part of x86-64.
    #[inline(always)]
    pub(super) fn mask(m: glam::BVec4A) -> glam::Vec4 {
        let m: __m128 = m.into();
        m.into()
    }
    #[inline(always)]
    pub(super) fn and(a: glam::Vec4, b: glam::Vec4) -> glam::Vec4 {
        unsafe { _mm_and_ps(a.into(), b.into()).into() }
    }
    #[inline(always)]
    pub(super) fn or(a: glam::Vec4, b: glam::Vec4) -> glam::Vec4 {
        unsafe { _mm_or_ps(a.into(), b.into()).into() }
    }
    #[inline(always)]
    pub(super) fn bits(m: glam::Vec4) -> u32 {
        unsafe { _mm_movemask_ps(m.into()) as u32 }
    }
}

/// The bitwise operations on four-lane masks, lane by lane.
#[cfg(not(target_arch = "x86_64"))]
mod bitwise {
    fn lanes(a: glam::Vec4) -> [u32; 4] {
        a.to_array().map(f32::to_bits)
    }
    fn from(x: [u32; 4]) -> glam::Vec4 {
        glam::Vec4::from_array(x.map(f32::from_bits))
    }
    pub(super) fn mask(m: glam::BVec4A) -> glam::Vec4 {
        let b = m.bitmask();
        from([0, 1, 2, 3].map(|i| if b >> i & 1 == 1 { u32::MAX } else { 0 }))
    }
    pub(super) fn and(a: glam::Vec4, b: glam::Vec4) -> glam::Vec4 {
        let (a, b) = (lanes(a), lanes(b));
        from([0, 1, 2, 3].map(|i| a[i] & b[i]))
    }
    pub(super) fn or(a: glam::Vec4, b: glam::Vec4) -> glam::Vec4 {
        let (a, b) = (lanes(a), lanes(b));
        from([0, 1, 2, 3].map(|i| a[i] | b[i]))
    }
    pub(super) fn bits(m: glam::Vec4) -> u32 {
        lanes(m).iter().enumerate().map(|(i, x)| (x >> 31) << i).sum()
    }
}

/// Eight lanes in an AVX register, for the AVX2 and AVX-512 paths. Values of this type exist only where the
/// processor has AVX (they are made by the `unsafe` [`Lanes::load`] and [`Lanes::splat`]), so its other
/// operations are safe; like the slab test's `WideRay8`, it is inlined into the entry points compiled with AVX.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug)]
pub struct Avx8(std::arch::x86_64::__m256);

#[cfg(target_arch = "x86_64")]
mod avx_impl {
    use super::*;
    use std::arch::x86_64::*;

    // SAFETY (every block below): a value of `Avx8` exists only where AVX is available (see the type).
    impl Lanes for Avx8 {
        const N: usize = 8;

        #[inline(always)]
        unsafe fn load(p: *const f32) -> Self {
            // SAFETY: the caller's (eight floats, 32-byte aligned; AVX available).
            unsafe { Avx8(_mm256_load_ps(p)) }
        }
        #[inline(always)]
        unsafe fn splat(x: f32) -> Self {
            // SAFETY: the caller's.
            unsafe { Avx8(_mm256_set1_ps(x)) }
        }
        #[inline(always)]
        fn store(self, out: &mut [f32]) {
            let out = &mut out[..8];
            unsafe { _mm256_storeu_ps(out.as_mut_ptr(), self.0) }
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            unsafe { Avx8(_mm256_sub_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            unsafe { Avx8(_mm256_mul_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn min(self, o: Self) -> Self {
            unsafe { Avx8(_mm256_min_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn max(self, o: Self) -> Self {
            unsafe { Avx8(_mm256_max_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn le(self, o: Self) -> Self {
            unsafe { Avx8(_mm256_cmp_ps::<_CMP_LE_OQ>(self.0, o.0)) }
        }
        #[inline(always)]
        fn lt(self, o: Self) -> Self {
            unsafe { Avx8(_mm256_cmp_ps::<_CMP_LT_OQ>(self.0, o.0)) }
        }
        #[inline(always)]
        fn gt(self, o: Self) -> Self {
            unsafe { Avx8(_mm256_cmp_ps::<_CMP_GT_OQ>(self.0, o.0)) }
        }
        #[inline(always)]
        fn and(self, o: Self) -> Self {
            unsafe { Avx8(_mm256_and_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn or(self, o: Self) -> Self {
            unsafe { Avx8(_mm256_or_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn bits(self) -> u32 {
            unsafe { _mm256_movemask_ps(self.0) as u32 }
        }
    }
}
