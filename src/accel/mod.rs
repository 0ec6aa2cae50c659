//! Acceleration structures: the ways to find the nearest hit among many primitives.
//!
//! One small interface, in the spirit of pbrt's aggregates and madmann91/bvh: a structure is *built* from a
//! [`PrimitiveSet`] that exposes only count, bounds, centroid, clipped bounds and a per-primitive intersection,
//! and then answers two queries, [`Accelerator::closest_hit`] and the early-exit [`Accelerator::any_hit`] used
//! by shadow rays. Structures know nothing about spheres or triangles.
//!
//! Adding a structure means one new file with a type that implements [`Build`] and [`Accelerator`], and one
//! line in the `registry!` invocation below; the command line, the shared test suite and the benchmarks
//! find it through [`NAMES`] and [`build`].
//!
//! Hot loops are monomorphic: each structure is generic over the primitive set, and a renderer pays one dynamic
//! call per ray (through `Box<dyn Accelerator<P>>`). A wide (4/8-lane) BVH fits behind the same trait.

pub mod bvh;
mod grid;
mod kdtree;
pub mod lanes;
pub mod lbvh;
mod none;
mod packet_slab;
mod params;
pub mod simd;
mod slab;
mod stats;

pub use grid::UniformGrid;
pub use kdtree::KdTree;
pub use none::BruteForce;
pub use params::{AccelParams, ParamSpec, ParamsError};
pub use stats::{AccelStats, TraversalCounters};

use crate::geometry::{Aabb, Ray, Vec3};

/// A primitive hit: distance, primitive index and two surface parameters (barycentrics for triangles).
/// Sixteen bytes, as in tinybvh; everything else about the surface is reconstructed for the winner only.
/// Aligned to sixteen and written whole ([`Nearest::hit`]), so that a caller reading it as one 16-byte value
/// gets it forwarded from the store (four 4-byte stores cannot forward to one 16-byte load, and the load
/// waits until they reach the cache, on the path from one bounce of a path to the next).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(16))]
pub struct Hit {
    /// Ray parameter of the hit.
    pub t: f32,
    /// Index of the primitive in its [`PrimitiveSet`].
    pub prim: u32,
    /// First surface parameter (barycentric weight of the second vertex for triangles; 0 for spheres).
    pub u: f32,
    /// Second surface parameter (barycentric weight of the third vertex for triangles; 0 for spheres).
    pub v: f32,
}

/// One query of a group traced together ([`Accelerator::closest_hits`], [`Accelerator::any_hits`]): a ray and
/// its interval `(t_min, t_max)`.
#[derive(Clone, Copy, Debug)]
pub struct RayQuery {
    /// The ray.
    pub ray: Ray,
    /// Start of the interval.
    pub t_min: f32,
    /// End of the interval.
    pub t_max: f32,
}

/// What an acceleration structure may know about the primitives it indexes.
pub trait PrimitiveSet: Sync {
    /// Number of primitives; indices run from 0 to `len() - 1`.
    fn len(&self) -> usize;

    /// True when there are no primitives.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Bounding box of primitive `i`.
    fn bounds(&self, i: u32) -> Aabb;

    /// Representative point of primitive `i`, used to partition primitives when building.
    fn centroid(&self, i: u32) -> Vec3 {
        self.bounds(i).center()
    }

    /// Bounds of the part of primitive `i` inside `clip` (for the kd-tree's "perfect splits", Havran 2000).
    /// The default, the overlap of the primitive's box with `clip`, is conservative; primitive kinds may
    /// override it with a tighter answer.
    fn clipped_bounds(&self, i: u32, clip: &Aabb) -> Aabb {
        self.bounds(i).intersection(clip)
    }

    /// Intersection of the ray with primitive `i` in `(t_min, t_max)`, as `(t, u, v)`.
    ///
    /// What the structures rely on to answer exactly as brute force: the `t` reported for a given `t_min` does
    /// not depend on `t_max` (which only rejects `t ≥ t_max`), and the point `o + t·d` lies within the bounds
    /// of [`PrimitiveSet::bounds`] widened on each axis by [`crate::geometry::robust::PRIMITIVE_T_ERROR`] of
    /// `|dᵢ|·|t|` (the absolute part of the error being in the bounds' padding). The spheres and triangles of
    /// [`crate::geometry`] meet both within [`crate::geometry::SupportedRange`].
    fn intersect(&self, i: u32, ray: &Ray, t_min: f32, t_max: f32) -> Option<(f32, f32, f32)>;

    /// The cost of testing one primitive relative to one traversal step, for a structure's cost model (the SAH's
    /// intersection cost). The default, 1, is that of primitives tested one at a time.
    fn relative_test_cost(&self) -> f32 {
        1.0
    }

    /// Whether structures should hand this set the primitives of several leaves at once, through
    /// [`PrimitiveSet::intersect_masked`], rather than one leaf at a time nearest first: true for sets that
    /// test several primitives in one go (it is only asked while the primitives are in a structure's leaf
    /// order). The default is false.
    #[inline(always)]
    fn batches_leaves(&self) -> bool {
        false
    }

    /// Tests primitives `first + j` for the bits `j` set in `mask` (`first` a multiple of 8, so that sets may
    /// keep their primitives in packs of eight), offering each hit to `best` in ascending order of `j` (each
    /// tested below `best`'s limit at that moment); for `ANY`, stops at the first hit.
    /// Returns whether a hit was taken. `L` is the SIMD width of the calling traversal path, for sets that
    /// test several primitives at once; the answer must be that of [`PrimitiveSet::intersect`] on each. The
    /// default tests them one by one.
    ///
    /// # Safety
    /// The processor must support the instruction set of `L` (see [`lanes::Lanes`]): the traversal calls it only
    /// from the entry point of the SIMD path `L` belongs to.
    #[inline(always)]
    unsafe fn intersect_masked<L: lanes::Lanes, const ANY: bool>(
        &self,
        first: u32,
        mask: u64,
        ray: &Ray,
        t_min: f32,
        best: &mut Nearest,
    ) -> bool {
        intersect_each::<Self, ANY>(self, first, mask, ray, t_min, best)
    }
}

/// [`PrimitiveSet::intersect_masked`] one primitive at a time.
#[inline(always)]
pub fn intersect_each<P: PrimitiveSet + ?Sized, const ANY: bool>(
    prims: &P,
    first: u32,
    mut mask: u64,
    ray: &Ray,
    t_min: f32,
    best: &mut Nearest,
) -> bool {
    let mut taken = false;
    while mask != 0 {
        let id = first + mask.trailing_zeros();
        mask &= mask - 1;
        taken |= test_primitive::<P, ANY>(prims, id, ray, t_min, best);
        if ANY && taken {
            return true;
        }
    }
    taken
}

/// Tests primitive `id` below `best`'s limit and offers its hit to `best`; returns whether the hit was taken
/// (for `ANY`, whether there was one: the query can stop).
#[inline(always)]
pub fn test_primitive<P: PrimitiveSet + ?Sized, const ANY: bool>(
    prims: &P,
    id: u32,
    ray: &Ray,
    t_min: f32,
    best: &mut Nearest,
) -> bool {
    match prims.intersect(id, ray, t_min, best.limit()) {
        Some(h) => best.offer(id, h) || ANY,
        None => false,
    }
}

/// A built acceleration structure over a primitive set `P`.
///
/// Both queries take the primitive set (the structure stores indices, not primitives) and a counter block that
/// the caller owns per thread, so counting costs an add to a local.
///
/// **Exactness.** Every structure answers exactly as brute force ([`BruteForce`], the `none` structure) does,
/// for every interval `(t_min, t_max)` with `t_min ≤ t_max`, neither NaN; a negative `t_min` is supported (the
/// part of the line behind the origin is searched as well). Exactly: the same primitive and the same `t` for
/// closest hits, the same answer for any-hit queries. Box, cell and plane tests are widened by
/// [`crate::geometry::robust::T_SLACK`] so that rounding never culls a primitive whose test reports a hit in
/// the interval, and **ties** are broken by one rule: of primitives reported at exactly the same `t`, the one
/// of lowest index wins (the first one brute force meets; see [`Nearest`]). This holds within
/// [`crate::geometry::SupportedRange`].
pub trait Accelerator<P: PrimitiveSet + ?Sized>: Send + Sync {
    /// The registry name (`"bvh"`, ...).
    fn name(&self) -> &'static str;

    /// Nearest hit with `t` in `(t_min, t_max)`, or `None`.
    fn closest_hit(
        &self,
        prims: &P,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        counters: &mut TraversalCounters,
    ) -> Option<Hit>;

    /// Whether any primitive is hit with `t` in `(t_min, t_max)`; may stop at the first one found.
    fn any_hit(&self, prims: &P, ray: &Ray, t_min: f32, t_max: f32, counters: &mut TraversalCounters) -> bool;

    /// The nearest hits of a group of queries, `out[i]` for `queries[i]`, each exactly what
    /// [`Accelerator::closest_hit`] answers. Meant for coherent rays (camera rays of neighbouring pixels, shadow
    /// rays towards one light), which a structure may trace together as packets; the default traces them one
    /// by one.
    fn closest_hits(&self, prims: &P, queries: &[RayQuery], out: &mut [Option<Hit>], counters: &mut TraversalCounters) {
        for (q, o) in queries.iter().zip(out) {
            *o = self.closest_hit(prims, &q.ray, q.t_min, q.t_max, counters);
        }
    }

    /// Whether each query of a group hits anything, `out[i]` for `queries[i]`, each exactly what
    /// [`Accelerator::any_hit`] answers (see [`Accelerator::closest_hits`]).
    fn any_hits(&self, prims: &P, queries: &[RayQuery], out: &mut [bool], counters: &mut TraversalCounters) {
        for (q, o) in queries.iter().zip(out) {
            *o = self.any_hit(prims, &q.ray, q.t_min, q.t_max, counters);
        }
    }

    /// Build-time statistics of the structure (size, shape, cost).
    fn stats(&self) -> AccelStats;

    /// Checks the structure's invariants against the primitives it was built over: every primitive reachable,
    /// child bounds inside parent bounds, leaves (or cells) covering their primitives. Run by the shared test
    /// suite after every build; returns a description of the first violation.
    fn validate(&self, prims: &P) -> Result<(), String>;

    /// The primitive order the structure's leaves would like the primitive data stored in (each index once),
    /// or `None`. A caller that reorders its primitive set accordingly then calls
    /// [`Accelerator::remap_primitives`], so leaves read primitives from contiguous memory.
    fn leaf_order(&self) -> Option<Vec<u32>> {
        None
    }

    /// Tells the structure that primitive `i` is now primitive `new_id[i]`.
    fn remap_primitives(&mut self, new_id: &[u32]) {
        let _ = new_id;
    }
}

/// The nearest hit of a closest-hit query so far, with the tie rule every structure shares: a hit replaces the
/// best one when it is nearer, or exactly as near and of lower primitive index. Primitive tests accept only
/// `t < limit`; [`Nearest::limit`] is the query's `t_max` until a hit is found, then the float after the best
/// distance, so that equally near primitives are still offered.
#[derive(Clone, Copy, Debug)]
pub struct Nearest {
    /// Distance of the best hit, or the query's `t_max` before any hit.
    pub t: f32,
    /// Primitive of the best hit (`u32::MAX` before any), then its surface parameters.
    prim: u32,
    u: f32,
    v: f32,
    limit: f32,
}

impl Nearest {
    /// No hit yet, in an interval ending at `t_max`.
    #[inline(always)]
    pub fn new(t_max: f32) -> Self {
        Self { t: t_max, prim: u32::MAX, u: 0.0, v: 0.0, limit: t_max }
    }

    /// The `t_max` to pass to the next primitive test.
    #[inline(always)]
    pub fn limit(&self) -> f32 {
        self.limit
    }

    /// Primitive of the best hit (`u32::MAX` before any).
    #[inline(always)]
    pub fn prim(&self) -> u32 {
        self.prim
    }

    /// The best hit, if any.
    #[inline(always)]
    pub fn hit(&self) -> Option<Hit> {
        let lanes = glam::Vec4::new(self.t, f32::from_bits(self.prim), self.u, self.v);
        // SAFETY: `Hit` is `repr(C)`, four 4-byte fields (each bit pattern valid) in 16 aligned bytes, as `Vec4`.
        (self.prim != u32::MAX).then_some(unsafe { std::mem::transmute::<glam::Vec4, Hit>(lanes) })
    }

    /// Offers a hit of primitive `prim` at `(t, u, v)`, with `t < self.limit()`; returns whether it became the
    /// best. (Such a `t` is at most the best distance, so it is better when smaller or of a lower index; before
    /// any hit the index is `u32::MAX`.)
    #[inline(always)]
    pub fn offer(&mut self, prim: u32, (t, u, v): (f32, f32, f32)) -> bool {
        let better = t < self.t || prim < self.prim;
        if better {
            (self.t, self.prim, self.u, self.v) = (t, prim, u, v);
            self.limit = crate::geometry::robust::next_up_finite(t);
        }
        better
    }
}

/// Construction of a structure from a primitive set, with its named parameters.
pub trait Build: Sized {
    /// Name used on the command line and in the registry.
    const NAME: &'static str;
    /// One line describing the structure, for `--help` and tables.
    const SUMMARY: &'static str;
    /// The parameters it accepts through `--accel-param`.
    const PARAMS: &'static [ParamSpec];

    /// Builds the structure. Reads its parameters from `params` (which reports unknown keys and bad values).
    fn build<P: PrimitiveSet + ?Sized>(prims: &P, params: &AccelParams) -> Result<Self, AccelError>;
}

/// Why a structure could not be built.
#[derive(Debug, thiserror::Error)]
pub enum AccelError {
    /// The name is not in the registry.
    #[error("unknown acceleration structure '{name}' (valid: {valid})")]
    Unknown {
        /// The name given.
        name: String,
        /// The registered names, comma separated.
        valid: String,
    },
    /// A parameter was unknown or malformed.
    #[error(transparent)]
    Params(#[from] ParamsError),
    /// The scene lies outside [`crate::geometry::SupportedRange`], where the queries are no longer exact.
    #[error("the scene is outside the supported range: {0}")]
    OutOfRange(String),
    /// The built structure failed its own validation (a bug, reported rather than rendered wrongly).
    #[error("acceleration structure '{name}' failed validation: {reason}")]
    Invalid {
        /// The structure.
        name: String,
        /// The first violation found.
        reason: String,
    },
}

/// Registers the acceleration structures: each entry is `module::Type`, implementing [`Build`] and
/// [`Accelerator`] for every primitive set.
macro_rules! registry {
    ($($module:ident :: $ty:ident),* $(,)?) => {
        /// Registered structure names, in registry order.
        pub const NAMES: &[&str] = &[$(<$module::$ty as Build>::NAME),*];

        /// One-line descriptions, in the order of [`NAMES`].
        pub const SUMMARIES: &[&str] = &[$(<$module::$ty as Build>::SUMMARY),*];

        /// The parameters a registered structure accepts, or `None` for an unknown name.
        pub fn params_of(name: &str) -> Option<&'static [ParamSpec]> {
            $(if name == <$module::$ty as Build>::NAME { return Some(<$module::$ty as Build>::PARAMS); })*
            None
        }

        /// Builds the structure registered as `name` over `prims`.
        pub fn build<P: PrimitiveSet + ?Sized + 'static>(
            name: &str,
            prims: &P,
            params: &AccelParams,
        ) -> Result<Box<dyn Accelerator<P>>, AccelError> {
            $(if name == <$module::$ty as Build>::NAME {
                params.check_known(name, <$module::$ty as Build>::PARAMS)?;
                return Ok(Box::new(<$module::$ty as Build>::build(prims, params)?));
            })*
            Err(AccelError::Unknown { name: name.to_string(), valid: NAMES.join(", ") })
        }
    };
}

registry! {
    none::BruteForce,
    grid::UniformGrid,
    kdtree::KdTree,
    bvh::Bvh,
    lbvh::Lbvh,
}
