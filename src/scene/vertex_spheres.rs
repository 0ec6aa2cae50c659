//! One sphere per vertex, the report's way of turning a scanned model into a scene of spheres, and the rule
//! that picks the sphere radius when the scene does not give one.
//!
//! The automatic radius:
//! - a mesh with triangles: [`MESH_RADIUS_FACTOR`] × the mean edge length (over all triangle edges). Spheres of
//!   half an edge would just touch along an average edge and leave gaps at the triangles' centres and along
//!   longer edges; a factor of 0.7 closes those on the three models without turning fine detail into blobs;
//! - a point cloud (no triangles): [`POINT_RADIUS_FACTOR`] × the mean distance from a point to its nearest
//!   neighbour, over at most [`NN_SAMPLE`] points spread evenly through the file. On a triangulated surface the
//!   nearest neighbour is closer than the average edge, hence the larger factor.
//!
//! The nearest neighbours are found in a k-d tree (Friedman, Bentley and Finkel 1977) over the distinct
//! points: O(n log n) to sort out duplicates and build, whatever the points, so a cloud of a million copies of
//! one point, or a tight cluster beside a far outlier (which made a uniform grid put every point in one cell),
//! costs no more than a spread-out one. Each query is exact unless it has examined [`NN_MAX_LEAVES`] leaves,
//! which only contrived inputs reach; it then keeps the nearest point found so far, so the work is bounded for
//! every input.
//!
//! Both are computed on the vertices as placed in the scene (after `to_world`), so they follow any scaling.

use crate::geometry::{Aabb, Mesh, Sphere, Vec3};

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

/// Most k-d tree leaves one nearest-neighbour query examines.
pub const NN_MAX_LEAVES: usize = 256;

/// Points per k-d tree leaf.
const LEAF: usize = 8;

/// A k-d tree node: a leaf over `pts[start..end]`, or a split at `value` along `axis` (points of the left child
/// have coordinate ≤ value, of the right child ≥ value).
enum KdNode {
    Leaf { start: u32, end: u32 },
    Split { axis: u8, value: f32, left: u32, right: u32 },
}

fn build_kd(pts: &mut [Vec3], start: usize, nodes: &mut Vec<KdNode>) -> u32 {
    let idx = nodes.len();
    nodes.push(KdNode::Leaf { start: start as u32, end: (start + pts.len()) as u32 });
    if pts.len() <= LEAF {
        return idx as u32;
    }
    let b = pts.iter().fold(Aabb::EMPTY, |b, &p| b.grow(p));
    let e = b.extent();
    let axis = if e.x >= e.y && e.x >= e.z {
        0
    } else if e.y >= e.z {
        1
    } else {
        2
    };
    let mid = pts.len() / 2;
    pts.select_nth_unstable_by(mid, |a, b| a[axis].total_cmp(&b[axis]));
    let value = pts[mid][axis];
    let (lo, hi) = pts.split_at_mut(mid);
    let left = build_kd(lo, start, nodes);
    let right = build_kd(hi, start + mid, nodes);
    nodes[idx] = KdNode::Split { axis: axis as u8, value, left, right };
    idx as u32
}

/// Distance from `q` to the nearest point of the tree other than `q` itself, and the points examined.
fn nearest_other(pts: &[Vec3], nodes: &[KdNode], q: Vec3, stack: &mut Vec<(u32, f32)>) -> (f32, u64) {
    let mut best = f32::INFINITY;
    let (mut leaves, mut work) = (0usize, 0u64);
    stack.clear();
    stack.push((0, 0.0));
    while let Some((i, plane)) = stack.pop() {
        if plane >= best {
            continue;
        }
        match nodes[i as usize] {
            KdNode::Leaf { start, end } => {
                for &p in &pts[start as usize..end as usize] {
                    let d = p.distance(q);
                    if d > 0.0 && d < best {
                        best = d;
                    }
                }
                work += u64::from(end - start);
                leaves += 1;
                if leaves >= NN_MAX_LEAVES && best.is_finite() {
                    break;
                }
            }
            KdNode::Split { axis, value, left, right } => {
                let diff = q[axis as usize] - value;
                let (near, far) = if diff < 0.0 { (left, right) } else { (right, left) };
                // The far side is at least |diff| away; pushed first, so the near side is searched first.
                stack.push((far, diff.abs()));
                stack.push((near, plane));
            }
        }
    }
    (best, work)
}

/// Mean distance from a point to its nearest other point (points at the same place are not neighbours), over
/// at most [`NN_SAMPLE`] evenly spread points, or `None` when there are fewer than two distinct points.
pub fn mean_nearest_neighbour(points: &[Vec3]) -> Option<f32> {
    nearest_neighbour_search(points).0
}

/// The points examined by [`mean_nearest_neighbour`] on `points` beyond sorting and building (the cost of its
/// queries), so tests can check that the search stays fast on any input without timing it.
pub fn nearest_neighbour_work(points: &[Vec3]) -> u64 {
    nearest_neighbour_search(points).1
}

fn nearest_neighbour_search(points: &[Vec3]) -> (Option<f32>, u64) {
    if points.len() < 2 || !points.iter().all(|p| p.is_finite()) {
        return (None, 0);
    }
    // The distinct points (-0 and +0 are one place), sorted so duplicates are neighbours.
    let key = |p: &Vec3| [p.x, p.y, p.z].map(|c| if c == 0.0 { 0.0f32 } else { c });
    let mut distinct: Vec<Vec3> = points.to_vec();
    distinct.sort_unstable_by(|a, b| {
        let (a, b) = (key(a), key(b));
        a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])).then(a[2].total_cmp(&b[2]))
    });
    distinct.dedup_by(|a, b| key(a) == key(b));
    if distinct.len() < 2 {
        return (None, 0);
    }
    let mut nodes = Vec::with_capacity(2 * distinct.len() / LEAF + 1);
    build_kd(&mut distinct, 0, &mut nodes);
    let step = points.len().div_ceil(NN_SAMPLE).max(1);
    let (mut sum, mut count, mut work) = (0f64, 0u64, 0u64);
    let mut stack = Vec::new();
    for i in (0..points.len()).step_by(step) {
        let (best, w) = nearest_other(&distinct, &nodes, points[i], &mut stack);
        work += w;
        if best.is_finite() {
            sum += f64::from(best);
            count += 1;
        }
    }
    ((count > 0).then(|| (sum / count as f64) as f32), work)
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
    fn duplicates_and_clusters_stay_exact_and_cheap() {
        // Every point twice, and a tight cluster far from a grid: the answer is the brute-force one.
        let mut pts: Vec<Vec3> = (0..30).map(|i| Vec3::new(i as f32, (i * 7 % 11) as f32, 0.0)).collect();
        pts.extend(pts.clone());
        pts.extend((0..50).map(|i| Vec3::new(1e6, 1e6 + i as f32 * 1e-3, 0.0)));
        let brute = pts
            .iter()
            .map(|&p| pts.iter().map(|&q| q.distance(p)).filter(|&d| d > 0.0).fold(f32::INFINITY, f32::min))
            .map(f64::from)
            .sum::<f64>()
            / pts.len() as f64;
        let d = mean_nearest_neighbour(&pts).unwrap();
        assert!((f64::from(d) - brute).abs() < 1e-4 * brute, "{d} vs {brute}");
        let same = vec![Vec3::ONE; 100_000];
        assert_eq!(nearest_neighbour_search(&same), (None, 0));
    }

    #[test]
    fn degenerate_inputs() {
        assert_eq!(mean_nearest_neighbour(&[]), None);
        assert_eq!(mean_nearest_neighbour(&[Vec3::ONE, Vec3::ONE]), None);
        assert_eq!(mean_edge_length(&Mesh::default()), None);
    }
}
