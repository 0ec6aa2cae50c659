//! Triangles stored eight to a pack, one coordinate of the eight in each row (structure of arrays), and
//! the test that intersects a ray with several of them at once: Wald, Benthin and Boulos, "Getting Rid of
//! Packets" (IEEE RT 2008), and Embree's `Triangle4`/`Triangle8` leaves. A pack is tested four lanes at a time
//! on the baseline path and eight at a time on the AVX paths ([`Lanes`]).
//!
//! The packed test answers exactly as [`Triangle::intersect`] does, lane by lane: the single-precision filter
//! is the scalar test's own operations in the same order, and a lane that passes it is finished by the scalar
//! test's exact part (`Triangle::finish`) with the same inputs. Spheres are not packed: their scalar test
//! is a few vector operations already, and packing them measured slower (BENCHMARKS.md, "Leaf packs").

use super::{Ray, Triangle};
use crate::accel::lanes::Lanes;

/// Primitives per pack.
pub const PACK: usize = 8;

/// The cost of a triangle tested in a pack relative to a traversal step, for the SAH: a pack's test costs
/// about as much as one scalar test and takes up to eight, so leaves may grow (the value chosen by
/// measurement: BENCHMARKS.md, "Leaf packs").
pub const PACKED_TRIANGLE_COST: f32 = 0.3;

/// Eight triangles, vertex `j` coordinate `axis` of every lane in row `3·j + axis`. Unused lanes hold zeros
/// and are never tested (the callers' lane masks exclude them).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
pub struct TrianglePack {
    rows: [[f32; PACK]; 9],
}

/// Where a packed test reports to: the `t_max` of the next lane's test, and each hit.
pub trait LaneSink {
    /// The interval's end for the next test (it only ever falls).
    fn limit(&self) -> f32;
    /// A hit of primitive `id` at `t` with surface parameters `u`, `v`, below [`LaneSink::limit`]; returns true
    /// to stop testing.
    fn hit(&mut self, id: u32, t: f32, u: f32, v: f32) -> bool;
}

impl TrianglePack {
    /// The packs of `tris`, eight to a pack after `lead` empty lanes (`lead < PACK`), the last one padded.
    pub fn pack(tris: &[Triangle], lead: usize) -> Vec<TrianglePack> {
        use rayon::prelude::*;
        (0..(lead + tris.len()).div_ceil(PACK))
            .into_par_iter()
            .map(|q| {
                let mut p = TrianglePack { rows: [[0.0; PACK]; 9] };
                for lane in 0..PACK {
                    let Some(t) = (q * PACK + lane).checked_sub(lead).and_then(|i| tris.get(i)) else { continue };
                    for (j, v) in t.v.iter().enumerate() {
                        for axis in 0..3 {
                            p.rows[3 * j + axis][lane] = v[axis];
                        }
                    }
                }
                p
            })
            .collect()
    }

    /// Tests the lanes set in `lanes` (bit `k` for lane `k`, primitive `base + k`) in ascending order, each with the `t_max` the sink
    /// gives at that moment, and reports every hit to it; stops when the sink says so.
    /// Returns whether it stopped.
    ///
    /// # Safety
    /// The processor must support the instruction set of `L` (see [`Lanes`]).
    #[inline(always)]
    pub unsafe fn intersect<L: Lanes>(
        &self,
        ray: &Ray,
        t_min: f32,
        lanes: u32,
        base: u32,
        sink: &mut impl LaneSink,
    ) -> bool {
        let [kx, ky, kz] = ray.axes.map(usize::from);
        let [sx, sy, sz] = ray.shear;
        let o = ray.origin.to_array();
        for chunk in 0..PACK / L::N {
            let want = (lanes >> (chunk * L::N)) & ((1 << L::N) - 1);
            if want == 0 {
                continue;
            }
            // SAFETY: the lanes' instruction set is the caller's (see the function's contract).
            let (ox, oy, oz, sx, sy) =
                unsafe { (L::splat(o[kx]), L::splat(o[ky]), L::splat(o[kz]), L::splat(sx), L::splat(sy)) };
            // Vertex j as the scalar test shears it: (x, y) and its offset from the origin along kz. (Functions,
            // not closures: a closure is compiled without the caller's target features, so its intrinsics would
            // not be inlined.)
            let at = chunk * L::N;
            // SAFETY: as above.
            let ((ax, ay, az), (bx, by, bz), (cx, cy, cz)) = unsafe {
                (
                    self.shear::<L>(0, at, [kx, ky, kz], [ox, oy, oz], sx, sy),
                    self.shear::<L>(1, at, [kx, ky, kz], [ox, oy, oz], sx, sy),
                    self.shear::<L>(2, at, [kx, ky, kz], [ox, oy, oz], sx, sy),
                )
            };
            let u = cx.mul(by).sub(cy.mul(bx));
            let v = ax.mul(cy).sub(ay.mul(cx));
            let w = bx.mul(ay).sub(by.mul(ax));
            // SAFETY: as above.
            let zero = unsafe { L::splat(0.0) };
            let negative = u.lt(zero).or(v.lt(zero)).or(w.lt(zero));
            let positive = u.gt(zero).or(v.gt(zero)).or(w.gt(zero));
            let mut pass = want & !negative.and(positive).bits();
            if pass == 0 {
                continue;
            }
            let mut s = [[0f32; 8]; 9];
            for (out, x) in s.iter_mut().zip([ax, ay, bx, by, cx, cy, az, bz, cz]) {
                x.store(out);
            }
            while pass != 0 {
                // Masked so that the compiler knows the index is in the lanes' range.
                let k = pass.trailing_zeros() as usize & (PACK - 1);
                pass &= pass - 1;
                let sheared = [s[0][k], s[1][k], s[2][k], s[3][k], s[4][k], s[5][k]];
                if let Some(h) = Triangle::finish(sheared, [s[6][k], s[7][k], s[8][k]], sz, t_min, sink.limit())
                    && sink.hit(base + (chunk * L::N + k) as u32, h.t, h.u, h.v)
                {
                    return true;
                }
            }
        }
        false
    }

    /// Lanes `at..at + N` of vertex `j`, sheared: `(x − sx·z, y − sy·z, z)` relative to the origin `o`, on the
    /// axes `k` (`[kx, ky, kz]`).
    ///
    /// # Safety
    /// The processor must support the instruction set of `L`.
    #[inline(always)]
    unsafe fn shear<L: Lanes>(&self, j: usize, at: usize, k: [usize; 3], o: [L; 3], sx: L, sy: L) -> (L, L, L) {
        // SAFETY: the caller's.
        let (rz, rx, ry) = unsafe {
            (self.row::<L>(3 * j + k[2], at), self.row::<L>(3 * j + k[0], at), self.row::<L>(3 * j + k[1], at))
        };
        let pz = rz.sub(o[2]);
        (rx.sub(o[0]).sub(sx.mul(pz)), ry.sub(o[1]).sub(sy.mul(pz)), pz)
    }

    /// Lanes `at..at + N` of row `r`.
    ///
    /// # Safety
    /// The processor must support the instruction set of `L`.
    #[inline(always)]
    unsafe fn row<L: Lanes>(&self, r: usize, at: usize) -> L {
        debug_assert!(at + L::N <= PACK && at.is_multiple_of(L::N));
        // SAFETY: a row holds PACK floats and is 32-byte aligned, so lanes `at..at + N` (`at` a multiple of N,
        // N = 4 or 8) are in bounds and aligned to 4·N bytes; the instruction set is the caller's.
        unsafe { L::load(self.rows[r].as_ptr().add(at)) }
    }
}

/// The triangles of a primitive set in its leaf order, eight to a pack, aligned to the set's numbering (spheres
/// first, then triangles): pack `p − sphere_count / 8` holds primitives `8p..8p + 8`, its lanes for spheres
/// empty. Made with the counts they were made for (packs that do not match their primitives are not used).
#[derive(Clone, Debug, Default)]
pub struct Packs {
    /// The triangles, eight to a pack.
    pub triangles: Vec<TrianglePack>,
    /// Number of spheres before the triangles.
    pub sphere_count: usize,
    /// Number of triangles packed.
    pub triangle_count: usize,
}

impl Packs {
    /// The packs of `tris`, numbered after `spheres` spheres.
    pub fn new(spheres: usize, tris: &[Triangle]) -> Self {
        Packs { triangles: TrianglePack::pack(tris, spheres % PACK), sphere_count: spheres, triangle_count: tris.len() }
    }

    /// The vertices of primitive `prim` (a triangle of the set these packs were made for), as packed: the
    /// triangle's own values. A hit's pack was just tested, so these reads are cache hits where the triangle
    /// array's would often not be.
    #[inline(always)]
    pub fn vertices(&self, prim: u32) -> Option<[super::Vec3; 3]> {
        let slot = (prim as usize).checked_sub(self.sphere_count / PACK * PACK)?;
        let rows = &self.triangles.get(slot / PACK)?.rows;
        let lane = slot % PACK;
        Some(std::array::from_fn(|j| super::Vec3::new(rows[3 * j][lane], rows[3 * j + 1][lane], rows[3 * j + 2][lane])))
    }

    /// Whether these are the packs of a set of `spheres` spheres and `triangles` triangles.
    #[inline(always)]
    pub fn matches(&self, spheres: usize, triangles: usize) -> bool {
        self.sphere_count == spheres && self.triangle_count == triangles
    }

    /// Tests the triangles `first + j` for the bits `j` of `mask` (`first` a multiple of [`PACK`], every bit a
    /// triangle), a pack at a time, reporting to `sink`; stops when the sink says so and returns whether it did.
    ///
    /// # Safety
    /// The processor must support the instruction set of `L` (see [`Lanes`]).
    #[inline(always)]
    pub unsafe fn intersect<L: Lanes, S: LaneSink>(
        &self,
        first: u32,
        mut mask: u64,
        ray: &Ray,
        t_min: f32,
        sink: &mut S,
    ) -> bool {
        debug_assert_eq!(first as usize % PACK, 0);
        let mut p = first as usize / PACK;
        let offset = self.sphere_count / PACK;
        while mask != 0 {
            let lanes = (mask & 0xff) as u32;
            mask >>= PACK;
            // SAFETY: the caller's.
            if lanes != 0
                && unsafe { self.triangles[p - offset].intersect::<L>(ray, t_min, lanes, (p * PACK) as u32, sink) }
            {
                return true;
            }
            p += 1;
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Vec3;

    /// Collects a pack's hits, with a fixed limit.
    struct Collect(f32, Vec<(u32, f32, f32, f32)>);

    impl LaneSink for Collect {
        fn limit(&self) -> f32 {
            self.0
        }
        fn hit(&mut self, id: u32, t: f32, u: f32, v: f32) -> bool {
            self.1.push((id, t, u, v));
            false
        }
    }

    /// Lane by lane, the packed test on `L` reports exactly the scalar test's hits.
    fn agrees<L: Lanes>(tris: &[Triangle], rays: &[Ray]) {
        let packs = TrianglePack::pack(tris, 3);
        let mut hits = 0;
        for ray in rays {
            for (t_min, t_max) in [(0.0, f32::INFINITY), (-10.0, f32::INFINITY), (0.5, 2.0)] {
                let mut got = Collect(t_max, Vec::new());
                for (p, pack) in packs.iter().enumerate() {
                    let lanes = if p == 0 { 0xf8 } else { 0xff };
                    // SAFETY: `agrees` runs with lanes the processor has (SSE, or AVX under `agrees_avx`).
                    unsafe { pack.intersect::<L>(ray, t_min, lanes, (p * PACK) as u32, &mut got) };
                }
                let want: Vec<_> = tris
                    .iter()
                    .enumerate()
                    .filter_map(|(i, t)| t.intersect(ray, t_min, t_max).map(|h| ((i + 3) as u32, h.t, h.u, h.v)))
                    .collect();
                let bits = |v: &[(u32, f32, f32, f32)]| -> Vec<_> {
                    v.iter().map(|&(i, t, u, w)| (i, t.to_bits(), u.to_bits(), w.to_bits())).collect()
                };
                assert_eq!(bits(&got.1), bits(&want), "{ray:?} [{t_min}, {t_max}]");
                hits += want.len();
            }
        }
        assert!(hits > 100, "only {hits} hits compared");
    }

    fn scene() -> (Vec<Triangle>, Vec<Ray>) {
        let mut f = crate::geometry::test_uniform(0x2545_f491_4f6c_dd1d);
        let mut tris = Vec::new();
        for _ in 0..61 {
            let a = Vec3::new(f(), f(), f());
            tris.push(Triangle::new(a, a + Vec3::new(f(), f(), f()), a + Vec3::new(f(), f(), f())));
        }
        // Two triangles sharing an edge, and a degenerate one.
        tris.push(Triangle::new(Vec3::ZERO, Vec3::X, Vec3::Y));
        tris.push(Triangle::new(Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y));
        tris.push(Triangle::new(Vec3::ZERO, Vec3::X, Vec3::X * 2.0));
        let mut rays = vec![
            Ray::new(Vec3::new(0.5, 0.5, -1.0), Vec3::Z),
            Ray::new(Vec3::new(0.0, 0.0, -1.0), Vec3::Z),
            Ray::new(Vec3::new(0.25, 0.0, 1.0), -Vec3::Z),
        ];
        for _ in 0..300 {
            let o = Vec3::new(f(), f(), f()) * 3.0;
            rays.push(Ray::new(o, (Vec3::new(f(), f(), f()) * 0.5 - o).normalize()));
        }
        (tris, rays)
    }

    #[test]
    fn packed_triangles_answer_as_the_scalar_test_on_every_lane_width() {
        let (tris, rays) = scene();
        agrees::<glam::Vec4>(&tris, &rays);
        #[cfg(target_arch = "x86_64")]
        if crate::accel::simd::SimdPath::Avx2.is_available() {
            // SAFETY: AVX2 is available.
            unsafe { agrees_avx(&tris, &rays) };
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn agrees_avx(tris: &[Triangle], rays: &[Ray]) {
        agrees::<crate::accel::lanes::Avx8>(tris, rays);
    }
}
