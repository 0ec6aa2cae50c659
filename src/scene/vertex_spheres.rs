//! One sphere per vertex, the report's way of turning a scanned model into a scene of spheres, and the rule
//! that picks the sphere radius when the scene does not give one.
//!
//! The automatic radius:
//! - a mesh with triangles: [`MESH_RADIUS_FACTOR`] × the mean edge length (over all triangle edges). Spheres of
//!   half an edge would just touch along an average edge and leave gaps at the triangles' centres and along
//!   longer edges; a factor of 0.7 closes those on the three models without turning fine detail into blobs;
//! - a point cloud (no triangles): [`POINT_RADIUS_FACTOR`] × the mean distance from a point to its nearest
//!   neighbour, found with a uniform grid (exact nearest neighbours, over at most [`NN_SAMPLE`] points spread
//!   evenly through the file). On a triangulated surface the nearest neighbour is closer than the average
//!   edge, hence the larger factor.
//!
//! Both are computed on the vertices as placed in the scene (after `to_world`), so they follow any scaling.

use crate::geometry::{Aabb, Mesh, Sphere, Vec3};
use std::collections::HashMap;

/// Radius of a mesh's vertex spheres relative to its mean edge length.
pub const MESH_RADIUS_FACTOR: f32 = 0.7;

/// Radius of a point cloud's vertex spheres relative to its mean nearest-neighbour distance.
pub const POINT_RADIUS_FACTOR: f32 = 0.9;

/// Most points whose nearest neighbour is looked up when estimating a point cloud's spacing.
pub const NN_SAMPLE: usize = 20_000;

/// How an automatic radius was chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RadiusRule {
    /// [`MESH_RADIUS_FACTOR`] × this mean edge length.
    MeanEdge(f32),
    /// [`POINT_RADIUS_FACTOR`] × this mean nearest-neighbour distance.
    NearestNeighbour(f32),
}

impl RadiusRule {
    /// The radius the rule gives.
    pub fn radius(&self) -> f32 {
        match *self {
            RadiusRule::MeanEdge(d) => MESH_RADIUS_FACTOR * d,
            RadiusRule::NearestNeighbour(d) => POINT_RADIUS_FACTOR * d,
        }
    }
}

impl std::fmt::Display for RadiusRule {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            RadiusRule::MeanEdge(d) => write!(f, "{MESH_RADIUS_FACTOR} x mean edge length {d:.4e}"),
            RadiusRule::NearestNeighbour(d) => {
                write!(f, "{POINT_RADIUS_FACTOR} x mean nearest-neighbour distance {d:.4e}")
            }
        }
    }
}

/// Mean length of the triangle edges of `mesh` (an edge shared by two triangles counts twice, which weighs
/// nothing differently on a closed or nearly closed surface), or `None` without triangles of positive size.
pub fn mean_edge_length(mesh: &Mesh) -> Option<f32> {
    let mut sum = 0f64;
    let mut count = 0u64;
    for &[a, b, c] in &mesh.indices {
        let (a, b, c) = (mesh.positions[a as usize], mesh.positions[b as usize], mesh.positions[c as usize]);
        for d in [a.distance(b), b.distance(c), c.distance(a)] {
            sum += f64::from(d);
            count += 1;
        }
    }
    let mean = (sum / count.max(1) as f64) as f32;
    (count > 0 && mean > 0.0 && mean.is_finite()).then_some(mean)
}

/// Mean distance from a point to its nearest other point (points at the same place are not neighbours), over
/// at most [`NN_SAMPLE`] evenly spread points, or `None` when there are fewer than two distinct points.
pub fn mean_nearest_neighbour(points: &[Vec3]) -> Option<f32> {
    let bounds = points.iter().fold(Aabb::EMPTY, |b, &p| b.grow(p));
    if points.len() < 2 || bounds.is_empty() {
        return None;
    }
    let e = bounds.extent();
    let longest = e.max_element();
    if !(longest > 0.0 && longest.is_finite()) {
        return None;
    }
    // Cell size: the spacing the points would have if spread evenly over the box's non-flat dimensions.
    let dims: Vec<f32> = [e.x, e.y, e.z].into_iter().filter(|&d| d > longest * 1e-6).collect();
    let measure: f64 = dims.iter().map(|&d| f64::from(d)).product();
    let h = ((measure / points.len() as f64).powf(1.0 / dims.len() as f64) as f32).max(longest * 1e-6);
    let cell = |p: Vec3| {
        let q = ((p - bounds.min) / h).floor();
        (q.x as i32, q.y as i32, q.z as i32)
    };
    let mut grid: HashMap<(i32, i32, i32), Vec<u32>> = HashMap::new();
    for (i, &p) in points.iter().enumerate() {
        grid.entry(cell(p)).or_default().push(i as u32);
    }
    let max_ring = ((longest / h).ceil() as i32).clamp(1, 64);
    let step = points.len().div_ceil(NN_SAMPLE).max(1);
    let (mut sum, mut count) = (0f64, 0u64);
    for i in (0..points.len()).step_by(step) {
        let p = points[i];
        let (cx, cy, cz) = cell(p);
        let mut best = f32::INFINITY;
        for ring in 0..=max_ring {
            // Visit the shell of cells at Chebyshev distance `ring`.
            for dx in -ring..=ring {
                for dy in -ring..=ring {
                    for dz in -ring..=ring {
                        if dx.abs().max(dy.abs()).max(dz.abs()) != ring {
                            continue;
                        }
                        let Some(list) = grid.get(&(cx + dx, cy + dy, cz + dz)) else { continue };
                        for &j in list {
                            let d = points[j as usize].distance(p);
                            if d > 0.0 && d < best {
                                best = d;
                            }
                        }
                    }
                }
            }
            // Every point not yet visited is at least `ring * h` away.
            if best <= ring as f32 * h {
                break;
            }
        }
        if best.is_finite() {
            sum += f64::from(best);
            count += 1;
        }
    }
    (count > 0).then(|| (sum / count as f64) as f32)
}

/// The automatic radius rule for the vertices `points` of `mesh` (see the module documentation), or `None`
/// when the points have no spacing to measure (fewer than two distinct points).
pub fn auto_radius(mesh: &Mesh, points: &[Vec3]) -> Option<RadiusRule> {
    if let Some(d) = mean_edge_length(mesh) {
        return Some(RadiusRule::MeanEdge(d));
    }
    mean_nearest_neighbour(points).map(RadiusRule::NearestNeighbour)
}

/// One sphere of `radius` at every point.
pub fn vertex_spheres(points: &[Vec3], radius: f32) -> Vec<Sphere> {
    points.iter().map(|&p| Sphere::new(p, radius)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_neighbour_of_a_grid() {
        let pts: Vec<Vec3> =
            (0..20).flat_map(|i| (0..20).map(move |j| Vec3::new(i as f32 * 0.5, j as f32 * 0.5, 0.0))).collect();
        let d = mean_nearest_neighbour(&pts).unwrap();
        assert!((d - 0.5).abs() < 1e-5, "{d}");
    }

    #[test]
    fn nearest_neighbour_sparse_outlier() {
        let mut pts = vec![Vec3::ZERO, Vec3::new(0.01, 0.0, 0.0)];
        pts.push(Vec3::new(100.0, 0.0, 0.0));
        let d = mean_nearest_neighbour(&pts).unwrap();
        let expect = (0.01 + 0.01 + (100.0 - 0.01)) / 3.0;
        assert!((d - expect).abs() < 1e-3, "{d} vs {expect}");
    }

    #[test]
    fn degenerate_inputs() {
        assert_eq!(mean_nearest_neighbour(&[]), None);
        assert_eq!(mean_nearest_neighbour(&[Vec3::ONE, Vec3::ONE]), None);
        assert_eq!(mean_edge_length(&Mesh::default()), None);
    }
}
