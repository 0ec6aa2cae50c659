//! Random numbers that depend only on (pixel, sample, seed), so an image is the same whatever the thread count
//! or tile order.

/// PCG32 (O'Neill 2014): small state, good statistical quality, cheap to seed per sample.
#[derive(Clone, Debug)]
pub struct Rng {
    state: u64,
    inc: u64,
}

/// SplitMix64 finaliser (Steele, Lea and Flood 2014), to turn structured indices into well-mixed seeds.
#[inline]
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl Rng {
    /// The stream for one sample of one pixel under `seed`.
    #[inline]
    pub fn for_sample(pixel: u64, sample: u32, seed: u64) -> Self {
        let a = mix64(pixel ^ mix64(seed.wrapping_add(0x9e37_79b9_7f4a_7c15)));
        let b = mix64(a ^ u64::from(sample).wrapping_mul(0xd6e8_feb8_6659_fd93));
        let mut r = Rng { state: 0, inc: (mix64(b ^ 0x5851_f42d_4c95_7f2d) << 1) | 1 };
        r.next_u32();
        r.state = r.state.wrapping_add(b);
        r.next_u32();
        r
    }

    /// Next 32 random bits.
    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// Uniform in `[0, 1)`.
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        // 24 random mantissa bits: exactly representable, never 1.0.
        (self.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }
}

/// Position of sample `index` of `count` inside the pixel: stratified on a near-square grid of
/// `ceil(√count)` columns, jittered within its stratum by `(jx, jy)` in `[0, 1)²`.
#[inline]
pub fn stratified_offset(index: u32, count: u32, jx: f32, jy: f32) -> (f32, f32) {
    Strata::new(count).offset(index, jx, jy)
}

/// The stratum grid of [`stratified_offset`] for one sample count, computed once for many samples (the
/// square root and divisions are a visible part of a camera sample's cost otherwise).
#[derive(Clone, Copy, Debug)]
pub struct Strata {
    cols: u32,
    inv_cols: f32,
    inv_rows: f32,
}

impl Strata {
    /// The grid for `count` samples.
    pub fn new(count: u32) -> Self {
        let cols = (count as f32).sqrt().ceil().max(1.0) as u32;
        let rows = count.div_ceil(cols).max(1);
        Strata { cols, inv_cols: 1.0 / cols as f32, inv_rows: 1.0 / rows as f32 }
    }

    /// Position of sample `index` inside the pixel, jittered within its stratum by `(jx, jy)` in `[0, 1)²`.
    #[inline]
    pub fn offset(&self, index: u32, jx: f32, jy: f32) -> (f32, f32) {
        let cy = index / self.cols;
        let cx = index - cy * self.cols;
        ((cx as f32 + jx) * self.inv_cols, (cy as f32 + jy) * self.inv_rows)
    }
}
