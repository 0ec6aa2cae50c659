//! Geometric primitives and the ray queries on them.
//!
//! Everything here is plain data plus the two questions a renderer asks of it: where does a ray first meet
//! this shape, and what are its bounds. Surface detail (normals, barycentrics) is reconstructed only for the
//! winning hit (the two-phase hit of Tungsten and tinybvh).

mod aabb;
mod curve;
mod mesh;
pub mod packs;
mod ray;
pub mod robust;
mod sdf_grid;
mod shapes;
mod sphere;
mod triangle;

pub use aabb::Aabb;
pub use curve::{CurvePoint, LinearCurves};
pub use mesh::{Mesh, MeshAttribute};
pub use ray::{Ray, offset_ray_origin};
pub use robust::SupportedRange;
pub use sdf_grid::SdfGrid;
pub use shapes::{ShapeKind, ShapePrimitive};
pub use sphere::Sphere;
pub use triangle::Triangle;

/// The vector type used for all geometry: glam's 16-byte aligned SIMD `Vec3A`.
pub type Vec3 = glam::Vec3A;

/// Reproducible floats in `[−1, 1)` for the unit tests (xorshift64 from `seed`, the top 24 bits).
#[cfg(test)]
pub(crate) fn test_uniform(mut seed: u64) -> impl FnMut() -> f32 {
    move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
    }
}
