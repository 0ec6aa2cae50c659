//! The primitives of the shapes other than spheres and triangles: what the acceleration structures index of
//! them (their bounds) and which part of which shape each one is.

use super::Aabb;

/// A primitive of a signed distance grid or a curve, with its world bounds.
#[derive(Clone, Copy, Debug)]
pub struct ShapePrimitive {
    /// Its bounds in the world.
    pub bounds: Aabb,
    /// Which part of which shape.
    pub kind: ShapeKind,
}

/// Which part of which shape a [`ShapePrimitive`] is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShapeKind {
    /// The voxel of lowest corner `cell` (in samples) of SDF grid `grid` ([`super::SdfGrid`]).
    Voxel {
        /// The grid, an index into the geometry's grids.
        grid: u32,
        /// The voxel's lowest corner.
        cell: [u32; 3],
    },
    /// Segment `segment` of the curves `curves` ([`super::LinearCurves`]).
    Segment {
        /// The curves, an index into the geometry's curve sets.
        curves: u32,
        /// The segment within them.
        segment: u32,
    },
}
