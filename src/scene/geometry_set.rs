use crate::accel::Nearest;
use crate::accel::lanes::Lanes;
use crate::accel::{Hit, PrimitiveSet};
use crate::geometry::packs::{LaneSink, Packs};
use crate::geometry::{
    Aabb, LinearCurves, Mesh, Ray, SdfGrid, ShapeKind, ShapePrimitive, Sphere, Triangle, Vec3, offset_ray_origin,
};
use crate::texture::{MeshPoint, TexPoint};
use glam::Vec2;

/// The primitives of a scene in the flat form the acceleration structures index: spheres first (indices
/// `0..spheres.len()`), then triangles, then the primitives of the other shapes (voxels of signed distance
/// grids, segments of curves). Triangles are stored with their vertices copied out of the meshes, so
/// the intersection loop reads one contiguous record; the meshes are kept for shading normals.
#[derive(Clone, Debug, Default)]
pub struct Geometry {
    /// The spheres.
    pub spheres: Vec<Sphere>,
    /// Material of each sphere.
    pub sphere_materials: Vec<u32>,
    /// The triangles, world space.
    pub triangles: Vec<Triangle>,
    /// For each triangle: (mesh index, face index within the mesh).
    pub triangle_sources: Vec<(u32, u32)>,
    /// The meshes, for interpolated normals.
    pub meshes: Vec<Mesh>,
    /// Material of each mesh.
    pub mesh_materials: Vec<u32>,
    /// The light each sphere is (an emitting sphere), or [`crate::light::NO_LIGHT`]; empty when no sphere
    /// emits.
    pub sphere_lights: Vec<u32>,
    /// The light each mesh is, or [`crate::light::NO_LIGHT`].
    pub mesh_lights: Vec<u32>,
    /// Each sphere's local frame ([`crate::scene::SphereObject::to_local`]), for its texture coordinates and
    /// tangent; empty when every sphere's frame is the world's.
    pub sphere_frames: Vec<glam::Mat3>,
    /// The spheres and triangles again, eight to a pack, for the traversal to test a leaf's primitives at once;
    /// made by [`Geometry::reorder`] (laying the primitives out in a structure's leaf order) and used only while
    /// they match the primitives' counts. Whoever changes the primitives after that rebuilds them with
    /// [`Geometry::pack`] (or reorders again), as they rebuild the structure.
    pub packs: Packs,
    /// When the triangles are tested in packs (see [`Geometry::packs_triangles`]); applied when they are packed.
    pub pack_policy: PackPolicy,
    /// Each triangle's unit geometric normal ([`Triangle::normal`]), made by [`Geometry::store_normals`] for
    /// the renderers (not part of a structure's build) and dropped by [`Geometry::reorder`]; used while it
    /// matches the triangles' count: a hit's interaction then loads it instead of computing it, and the next
    /// ray, whose frame and origin wait on it, starts that much sooner (a cross product, a square root and a
    /// division on the path from one bounce to the next).
    pub triangle_normals: Vec<Vec3>,
    /// The signed distance grids, in the world.
    pub sdf_grids: Vec<SdfGrid>,
    /// Material of each grid.
    pub sdf_materials: Vec<u32>,
    /// The linear curves, in the world.
    pub curves: Vec<LinearCurves>,
    /// Material of each set of curves.
    pub curve_materials: Vec<u32>,
    /// The primitives after the triangles: the voxels the grids' surfaces pass through, the curves' segments.
    pub shapes: Vec<ShapePrimitive>,
}

/// When a [`Geometry`]'s triangles are tested in packs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PackPolicy {
    /// For sets of triangles only, at least [`PACKED_MIN_TRIANGLES`] of them.
    #[default]
    Auto,
    /// For every set of triangles only (the tests use it on small scenes).
    Always,
    /// Never.
    Never,
}

/// Fewest triangles for which a set is tested in packs (see [`Geometry::packs_triangles`]).
pub const PACKED_MIN_TRIANGLES: usize = 1024;

/// What the physically based integrators need to know about a hit, in Mitsuba's terms: the geometric normal
/// as the shape defines it (outward for spheres, by the winding for triangles), the shading normal, texture
/// coordinates and a tangent, reconstructed once for the winning primitive.
#[derive(Clone, Copy, Debug)]
pub struct Interaction {
    /// Hit position.
    pub p: Vec3,
    /// Geometric normal, unit length, not turned towards the ray.
    pub ng: Vec3,
    /// Shading normal, unit length (the geometric one where the mesh has no normals).
    pub ns: Vec3,
    /// Texture coordinates.
    pub uv: Vec2,
    /// Derivative of the position along `u` (a tangent, for anisotropic BSDFs), as Mitsuba 3 defines it (for a
    /// sphere of radius `r`, `2πr` times the unit azimuthal tangent); zero when the surface has no texture
    /// coordinates.
    pub dpdu: Vec3,
    /// Derivative of the position along `v`, alike (a sphere's `πr` times the unit polar tangent, towards the
    /// local −z pole); zero when the surface has no texture coordinates. With `dpdu`, what a bump map
    /// differentiates its texture along.
    pub dpdv: Vec3,
    /// Where on its mesh the point lies ([`MeshPoint::NONE`] on a sphere), for textures of mesh attributes.
    pub mesh_point: MeshPoint,
    /// Material index.
    pub material: u32,
    /// The light this surface is, or [`crate::light::NO_LIGHT`].
    pub light: u32,
    /// The primitive hit.
    pub primitive: u32,
    /// Which rays leaving the point cannot hit its primitive again.
    pub leaving: Leaving,
    /// Bound on the absolute error of `p` in each coordinate (see [`SurfacePoint::position_error`]).
    pub position_error: f32,
}

impl Interaction {
    /// Where textures are evaluated at this point.
    #[inline]
    pub fn tex_point(&self) -> TexPoint {
        TexPoint { uv: self.uv, on: self.mesh_point }
    }

    /// The origin for a ray leaving the surface in direction `dir`: moved off the surface to the side `dir`
    /// goes to, by the position error and then the ulp offset of Wächter and Binder (Ray Tracing Gems, ch. 6).
    #[inline]
    pub fn spawn_origin(&self, dir: Vec3) -> Vec3 {
        let n = if dir.dot(self.ng) >= 0.0 { self.ng } else { -self.ng };
        offset_ray_origin(self.p + n * self.position_error, n)
    }

    /// A ray leaving the surface along `dir` (from [`Interaction::spawn_origin`]), marked as leaving its
    /// primitive when it cannot hit it again (a triangle, or a sphere left outward).
    #[inline(always)]
    pub fn spawn_ray(&self, dir: Vec3) -> Ray {
        self.ray_from(self.spawn_origin(dir), dir)
    }

    /// A ray from `origin` (a [`Interaction::spawn_origin`]) along `dir` (any length), marked as leaving this
    /// primitive when it cannot hit it again (a triangle, or a sphere left outward).
    #[inline(always)]
    pub fn ray_from(&self, origin: Vec3, dir: Vec3) -> Ray {
        let leaves = match self.leaving {
            Leaving::Any => true,
            Leaving::Outward => dir.dot(self.ng) > 0.0,
            Leaving::None => false,
        };
        if leaves { Ray::leaving(origin, dir, self.primitive) } else { Ray::new(origin, dir) }
    }
}

/// Which rays leaving a surface point cannot meet its primitive again, so that their test of it can be skipped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Leaving {
    /// Every ray: a triangle is flat.
    Any,
    /// Rays leaving outward: a sphere (or a curve's segment) is convex.
    Outward,
    /// None: a voxel's piece of a signed distance surface may curve back into the ray.
    None,
}

/// Mitsuba's texture coordinates of the point of a sphere in unit direction `l` from its centre, in the sphere's
/// local frame: u along the azimuth about the local z axis, v from the local +z pole.
#[inline]
pub fn sphere_uv(l: Vec3) -> Vec2 {
    let phi = l.y.atan2(l.x);
    let u = if phi < 0.0 { phi + 2.0 * std::f32::consts::PI } else { phi } * (0.5 * std::f32::consts::FRAC_1_PI);
    Vec2::new(u, l.z.clamp(-1.0, 1.0).acos() * std::f32::consts::FRAC_1_PI)
}

/// What shading needs to know about a hit, reconstructed once for the winning primitive.
#[derive(Clone, Copy, Debug)]
pub struct SurfacePoint {
    /// Hit position.
    pub position: Vec3,
    /// Geometric normal, unit length, facing against the incoming ray.
    pub normal: Vec3,
    /// Shading normal (interpolated where the mesh has normals), facing the same side as `normal`.
    pub shading_normal: Vec3,
    /// True when the ray arrived from the outside (the side the geometric normal points to).
    pub front_face: bool,
    /// Material index.
    pub material: u32,
    /// Bound on the absolute error of `position` in each coordinate: rounding in the reconstruction scales with
    /// the magnitude of the primitive's coordinates, not of the hit point, so a point near the origin on a
    /// large triangle is as uncertain as the triangle's vertices (pbrt-v3, section 3.9).
    pub position_error: f32,
    /// The primitive hit.
    pub primitive: u32,
    /// True for a primitive of the shapes after the triangles (a voxel of a signed distance grid may curve back
    /// into a ray leaving it), whose test a ray leaving it never skips.
    pub curved: bool,
}

impl SurfacePoint {
    /// The origin for a ray leaving the surface to the side of the geometric normal (`outward`, as reflection
    /// and shadow rays do) or through it (refraction): moved off the surface by the position error bound, then
    /// by the ulp-scaled offset of Wächter and Binder (Ray Tracing Gems, ch. 6).
    #[inline]
    pub fn spawn_origin(&self, outward: bool) -> Vec3 {
        let n = if outward { self.normal } else { -self.normal };
        offset_ray_origin(self.position + n * self.position_error, n)
    }

    /// A ray from `origin` (an outward [`SurfacePoint::spawn_origin`]) along `dir` that skips this primitive
    /// when it cannot hit it again: hit from outside (a sphere is convex, a triangle flat) and leaving to the
    /// side of the geometric normal. Otherwise (inside a sphere, or a shading normal bending the direction
    /// below the surface) it is a plain ray.
    #[inline]
    pub fn leaving_ray(&self, origin: Vec3, dir: Vec3) -> Ray {
        let flat_or_convex = !self.curved;
        let prim =
            if flat_or_convex && self.front_face && dir.dot(self.normal) > 0.0 { self.primitive } else { Ray::NO_PRIM };
        Ray::leaving(origin, dir, prim)
    }
}

impl Geometry {
    /// A set of bare primitives, as structures and their tests take them: every sphere and triangle of material
    /// 0, the triangles belonging to one mesh without normals, nothing emitting.
    pub fn from_primitives(spheres: Vec<Sphere>, triangles: Vec<Triangle>) -> Self {
        Geometry {
            sphere_materials: vec![0; spheres.len()],
            spheres,
            triangle_sources: (0..triangles.len() as u32).map(|f| (0, f)).collect(),
            triangles,
            meshes: vec![Mesh::default()],
            mesh_materials: vec![0],
            ..Default::default()
        }
    }

    /// Number of primitives.
    pub fn primitive_count(&self) -> usize {
        self.spheres.len() + self.triangles.len() + self.shapes.len()
    }

    /// The index of primitive `prim` within its shape, Mitsuba's `prim_index`: a triangle's face in its mesh, a
    /// curve segment's place among its shape's, 0 for a sphere; for a voxel its cell's index in the grid, x
    /// fastest (Mitsuba counts only the voxels the surface passes through, in the same order).
    pub fn index_in_shape(&self, prim: u32) -> u32 {
        let ns = self.spheres.len() as u32;
        if prim < ns {
            return 0;
        }
        let i = (prim - ns) as usize;
        match self.triangle_sources.get(i) {
            Some(&(_, face)) => face,
            None => match self.shapes[i - self.triangles.len()].kind {
                ShapeKind::Voxel { grid, cell } => self.sdf_grids[grid as usize].cell_index(cell),
                ShapeKind::Segment { segment, .. } => segment,
            },
        }
    }

    /// Appends a signed distance grid (of material `material`) and the voxels its surface passes through.
    pub fn push_sdf_grid(&mut self, grid: SdfGrid, material: u32) {
        let gi = self.sdf_grids.len() as u32;
        self.shapes.extend(grid.voxels(gi));
        self.sdf_grids.push(grid);
        self.sdf_materials.push(material);
    }

    /// Appends a set of linear curves (of material `material`) and their segments.
    pub fn push_curves(&mut self, curves: LinearCurves, material: u32) {
        let ci = self.curves.len() as u32;
        self.shapes.extend(curves.primitives(ci));
        self.curves.push(curves);
        self.curve_materials.push(material);
    }

    /// Appends the triangles of `mesh` (of material `material`), their vertices copied out, and keeps the mesh
    /// for shading normals.
    pub fn push_mesh(&mut self, mesh: Mesh, material: u32) {
        let mi = self.meshes.len() as u32;
        for f in 0..mesh.indices.len() {
            self.triangles.push(mesh.triangle(f));
            self.triangle_sources.push((mi, f as u32));
        }
        self.meshes.push(mesh);
        self.mesh_materials.push(material);
    }

    /// Bounds of everything.
    pub fn bounds(&self) -> Aabb {
        (0..self.primitive_count() as u32).fold(Aabb::EMPTY, |b, i| b.union(&PrimitiveSet::bounds(self, i)))
    }

    /// Reorders the primitives to follow `order` (a permutation of all primitive indices, as given by
    /// [`crate::accel::Accelerator::leaf_order`]): spheres among spheres, triangles among triangles and the
    /// other shapes' primitives among theirs, each kind in the order it appears in `order`, so the primitives
    /// of a leaf sit side by side in memory.
    /// Returns `new_id`, where `new_id[old] = new`.
    pub fn reorder(&mut self, order: &[u32]) -> Vec<u32> {
        // One serial sweep numbers the primitives (sequential reads, writes within a table that stays in cache)
        // and records which old primitive each new slot takes; the copies that follow are parallel gathers.
        let ns = self.spheres.len() as u32;
        let nst = ns + self.triangles.len() as u32;
        let mut new_id = vec![0u32; order.len()];
        let mut old_of_new = vec![0u32; order.len()];
        let (mut next_sphere, mut next_triangle, mut next_shape) = (0u32, ns, nst);
        for &old in order {
            let slot = if old < ns {
                &mut next_sphere
            } else if old < nst {
                &mut next_triangle
            } else {
                &mut next_shape
            };
            new_id[old as usize] = *slot;
            old_of_new[*slot as usize] = old;
            *slot += 1;
        }
        let (sphere_olds, rest) = old_of_new.split_at(ns as usize);
        let (triangle_olds, shape_olds) = rest.split_at(self.triangles.len());
        self.shapes = gather(&self.shapes, shape_olds, |&o| (o - nst) as usize);
        let tri = |old: &u32| (*old - ns) as usize;
        self.spheres = gather(&self.spheres, sphere_olds, |&o| o as usize);
        self.sphere_materials = gather(&self.sphere_materials, sphere_olds, |&o| o as usize);
        if !self.sphere_lights.is_empty() {
            self.sphere_lights = gather(&self.sphere_lights, sphere_olds, |&o| o as usize);
        }
        if !self.sphere_frames.is_empty() {
            self.sphere_frames = gather(&self.sphere_frames, sphere_olds, |&o| o as usize);
        }
        self.triangles = gather(&self.triangles, triangle_olds, tri);
        self.triangle_sources = gather(&self.triangle_sources, triangle_olds, tri);
        self.triangle_normals.clear();
        self.pack();
        new_id
    }

    /// Whether structures should test this set's triangles in packs, whole nodes' leaves at once: by default
    /// ([`PackPolicy::Auto`]) for sets of triangles only, at least [`PACKED_MIN_TRIANGLES`] of them. A few
    /// large triangles (a Cornell box) overlap along most rays, and there testing one leaf at a time, nearest
    /// first, saves more tests than packs save time (BENCHMARKS.md, "Leaf packs").
    #[inline(always)]
    pub fn packs_triangles(&self) -> bool {
        let enough = match self.pack_policy {
            PackPolicy::Auto => self.triangles.len() >= PACKED_MIN_TRIANGLES,
            PackPolicy::Always => !self.triangles.is_empty(),
            PackPolicy::Never => false,
        };
        enough && self.spheres.is_empty() && self.shapes.is_empty()
    }

    /// Rebuilds [`Geometry::packs`] from the primitives (empty when [`Geometry::packs_triangles`] is false).
    pub fn pack(&mut self) {
        self.packs =
            if self.packs_triangles() { Packs::new(self.spheres.len(), &self.triangles) } else { Packs::default() };
    }

    /// Fills [`Geometry::triangle_normals`] from the triangles as they now are.
    pub fn store_normals(&mut self) {
        use rayon::prelude::*;
        self.triangle_normals = self.triangles.par_iter().map(Triangle::normal).collect();
    }

    /// The surface at a hit, for the physically based integrators (see [`Interaction`]).
    pub fn interaction(&self, ray: &Ray, hit: &Hit) -> Interaction {
        let ns_count = self.spheres.len() as u32;
        const ERR: f32 = 8.0 * f32::EPSILON;
        if hit.prim < ns_count {
            let i = hit.prim as usize;
            let s = &self.spheres[i];
            let n = (ray.at(hit.t) - s.center).normalize_or(Vec3::Z);
            // Mitsuba's sphere parameterisation, in the sphere's local frame: u along the azimuth about the
            // local z axis, v from the local +z pole; the tangent is the local azimuthal direction taken back
            // to the world.
            let (l, frame) = match self.sphere_frames.get(i) {
                Some(m) => (m.mul_vec3a(n).normalize_or(Vec3::Z), Some(m)),
                None => (n, None),
            };
            let uv = sphere_uv(l);
            // Mitsuba's partials: dp/du = 2π·(−y, x, 0) and dp/dv = π·(z cos φ, z sin φ, −sin θ) on the unit
            // sphere (dp/dv = π·(1, 0, 0) at the poles), scaled by the radius and turned to the world.
            let rd = (l.x * l.x + l.y * l.y).sqrt();
            let polar = if rd > 0.0 { Vec3::new(l.z * l.x / rd, l.z * l.y / rd, -rd) } else { Vec3::X };
            let to_world = |t: Vec3| frame.map_or(t, |m| m.inverse().mul_vec3a(t));
            let tangent = Vec3::new(-l.y, l.x, 0.0) * (2.0 * std::f32::consts::PI * s.radius);
            return Interaction {
                p: s.center + n * s.radius,
                ng: n,
                ns: n,
                uv,
                dpdu: to_world(tangent),
                dpdv: to_world(polar * (std::f32::consts::PI * s.radius)),
                mesh_point: MeshPoint::NONE,
                material: self.sphere_materials[i],
                light: self.sphere_lights.get(i).copied().unwrap_or(crate::light::NO_LIGHT),
                primitive: hit.prim,
                leaving: Leaving::Outward,
                position_error: ERR * (s.center.abs().max_element() + s.radius),
            };
        }
        let i = (hit.prim - ns_count) as usize;
        if i >= self.triangles.len() {
            return self.shape_interaction(ray, hit, i - self.triangles.len());
        }
        let packed = if self.batches_leaves() { self.packs.vertices(hit.prim) } else { None };
        let tri = Triangle { v: packed.unwrap_or_else(|| self.triangles[i].v) };
        let (mesh_index, face) = self.triangle_sources[i];
        let mesh = &self.meshes[mesh_index as usize];
        let (b1, b2) = (hit.u, hit.v);
        let b0 = 1.0 - b1 - b2;
        let p = tri.v[0] * b0 + tri.v[1] * b1 + tri.v[2] * b2;
        let ng = match self.triangle_normals.get(i) {
            Some(&n) if self.triangle_normals.len() == self.triangles.len() => n,
            _ => tri.normal(),
        };
        let ns = mesh.shading_normal(face as usize, b1, b2).unwrap_or(ng);
        let (e1, e2) = (tri.v[1] - tri.v[0], tri.v[2] - tri.v[0]);
        let (uv, dpdu, dpdv) = match &mesh.uvs {
            Some(uvs) => {
                let [a, b, c] = mesh.indices[face as usize];
                let (ta, tb, tc) = (uvs[a as usize], uvs[b as usize], uvs[c as usize]);
                let uv = ta * b0 + tb * b1 + tc * b2;
                // dp/du and dp/dv from the triangle's uv parameterisation (pbrt-v4,
                // Triangle::InteractionFromIntersection; Mitsuba's mesh alike).
                let (d1, d2) = (tb - ta, tc - ta);
                let det = d1.x * d2.y - d1.y * d2.x;
                let (dpdu, dpdv) = if det.abs() > 1e-20 {
                    ((e1 * d2.y - e2 * d1.y) / det, (e2 * d1.x - e1 * d2.x) / det)
                } else {
                    (Vec3::ZERO, Vec3::ZERO)
                };
                let finite = |v: Vec3| if v.is_finite() { v } else { Vec3::ZERO };
                (uv, finite(dpdu), finite(dpdv))
            }
            None => (Vec2::new(b1, b2), Vec3::ZERO, Vec3::ZERO),
        };
        Interaction {
            p,
            ng,
            ns,
            uv,
            dpdu,
            dpdv,
            mesh_point: MeshPoint { mesh: mesh_index, face, bary: Vec2::new(b1, b2) },
            material: self.mesh_materials[mesh_index as usize],
            light: self.mesh_lights.get(mesh_index as usize).copied().unwrap_or(crate::light::NO_LIGHT),
            primitive: hit.prim,
            leaving: Leaving::Any,
            position_error: ERR * tri.v[0].abs().max(tri.v[1].abs()).max(tri.v[2].abs()).max_element(),
        }
    }

    /// The surface at a hit found by an acceleration structure over this set.
    pub fn surface(&self, ray: &Ray, hit: &Hit) -> SurfacePoint {
        let ns = self.spheres.len() as u32;
        // A few units of rounding in the largest coordinate involved (γ₇ of pbrt's bounds, rounded up).
        const ERR: f32 = 8.0 * f32::EPSILON;
        let (position, outward, shading, material, position_error) = if hit.prim < ns {
            let s = &self.spheres[hit.prim as usize];
            // Re-project onto the sphere: the hit distance carries rounding error, the centre and radius don't.
            let n = (ray.at(hit.t) - s.center).normalize_or(Vec3::Z);
            let err = ERR * (s.center.abs().max_element() + s.radius);
            (s.center + n * s.radius, n, n, self.sphere_materials[hit.prim as usize], err)
        } else if (hit.prim - ns) as usize >= self.triangles.len() {
            let si = self.shape_interaction(ray, hit, (hit.prim - ns) as usize - self.triangles.len());
            (si.p, si.ng, si.ns, si.material, si.position_error)
        } else {
            let i = (hit.prim - ns) as usize;
            let tri = &self.triangles[i];
            let (mesh, face) = self.triangle_sources[i];
            let p = tri.v[0] * (1.0 - hit.u - hit.v) + tri.v[1] * hit.u + tri.v[2] * hit.v;
            let n = tri.normal();
            let sn = self.meshes[mesh as usize].shading_normal(face as usize, hit.u, hit.v).unwrap_or(n);
            let err = ERR * tri.v[0].abs().max(tri.v[1].abs()).max(tri.v[2].abs()).max_element();
            (p, n, sn, self.mesh_materials[mesh as usize], err)
        };
        let front_face = outward.dot(ray.dir) < 0.0;
        let normal = if front_face { outward } else { -outward };
        let shading_normal = if shading.dot(normal) < 0.0 { -shading } else { shading };
        let curved = hit.prim >= ns + self.triangles.len() as u32;
        SurfacePoint {
            position,
            normal,
            shading_normal,
            front_face,
            material,
            position_error,
            primitive: hit.prim,
            curved,
        }
    }
}

impl PrimitiveSet for Geometry {
    #[inline]
    fn len(&self) -> usize {
        self.primitive_count()
    }

    #[inline]
    fn bounds(&self, i: u32) -> Aabb {
        let ns = self.spheres.len() as u32;
        if i < ns {
            return self.spheres[i as usize].bounds();
        }
        match self.triangles.get((i - ns) as usize) {
            Some(t) => t.bounds(),
            None => self.shapes[(i - ns) as usize - self.triangles.len()].bounds,
        }
    }

    #[inline]
    fn centroid(&self, i: u32) -> Vec3 {
        let ns = self.spheres.len() as u32;
        if i < ns {
            return self.spheres[i as usize].center;
        }
        match self.triangles.get((i - ns) as usize) {
            Some(t) => (t.v[0] + t.v[1] + t.v[2]) * (1.0 / 3.0),
            None => self.shapes[(i - ns) as usize - self.triangles.len()].bounds.center(),
        }
    }

    fn clipped_bounds(&self, i: u32, clip: &Aabb) -> Aabb {
        let ns = self.spheres.len() as u32;
        if i < ns {
            return self.spheres[i as usize].bounds().intersection(clip);
        }
        match self.triangles.get((i - ns) as usize) {
            Some(t) => clip_triangle(t, clip),
            None => PrimitiveSet::bounds(self, i).intersection(clip),
        }
    }

    #[inline(always)]
    fn intersect(&self, i: u32, ray: &Ray, t_min: f32, t_max: f32) -> Option<(f32, f32, f32)> {
        if i == ray.leaves_prim {
            return None;
        }
        let ns = self.spheres.len() as u32;
        if i < ns {
            // SAFETY-free fast path: indices come from a structure built over this set, so they are in range;
            // the bounds check stays (it is predictable and cheap next to the sphere test).
            self.spheres[i as usize].intersect(ray, t_min, t_max).map(|t| (t, 0.0, 0.0))
        } else {
            match self.triangles.get((i - ns) as usize) {
                Some(t) => t.intersect(ray, t_min, t_max).map(|h| (h.t, h.u, h.v)),
                None => self.intersect_shape((i - ns) as usize - self.triangles.len(), ray, t_min, t_max),
            }
        }
    }

    /// Triangles tested in packs cost less each (see [`Geometry::packs_triangles`]).
    fn relative_test_cost(&self) -> f32 {
        if self.packs_triangles() { crate::geometry::packs::PACKED_TRIANGLE_COST } else { 1.0 }
    }

    /// When the triangles are packed ([`Geometry::pack`] packs them only if [`Geometry::packs_triangles`] said so
    /// then) and the packs still match the primitives. Asked once per query, so the cheapest test comes first.
    #[inline(always)]
    fn batches_leaves(&self) -> bool {
        !self.packs.triangles.is_empty() && self.spheres.is_empty() && self.packs.matches(0, self.triangles.len())
    }

    /// Spheres one at a time, triangles through their packs ([`Packs::intersect`]) when more than one is asked
    /// for.
    #[inline(always)]
    unsafe fn intersect_masked<L: Lanes, const ANY: bool>(
        &self,
        first: u32,
        mut mask: u64,
        ray: &Ray,
        t_min: f32,
        best: &mut Nearest,
    ) -> bool {
        let ns = self.spheres.len() as u32;
        let mut taken = false;
        if first < ns {
            // The spheres' part of the range (spheres come first, so a range holds at most one boundary).
            let below = ns - first;
            let spheres = if below >= 64 { mask } else { mask & ((1u64 << below) - 1) };
            taken = crate::accel::intersect_each::<Self, ANY>(self, first, spheres, ray, t_min, best);
            if ANY && taken {
                return true;
            }
            mask &= !spheres;
        }
        // A single triangle is tested on its own: a pack's test costs more than one scalar test.
        if mask & mask.wrapping_sub(1) == 0 || !self.packs.matches(self.spheres.len(), self.triangles.len()) {
            taken |= crate::accel::intersect_each::<Self, ANY>(self, first, mask, ray, t_min, best);
        } else {
            let skip = ray.leaves_prim.wrapping_sub(first);
            if skip < 64 {
                mask &= !(1u64 << skip);
            }
            let mut sink = Offer::<ANY> { best, taken };
            // SAFETY: the caller's (the processor has `L`'s instruction set).
            if unsafe { self.packs.intersect::<L, _>(first, mask, ray, t_min, &mut sink) } {
                return true;
            }
            taken = sink.taken;
        }
        if !ANY && taken {
            self.prefetch_surface(best.prim());
        }
        taken
    }
}

impl Geometry {
    /// The test of the other shapes' primitive `j`: out of line, so that the sphere and triangle tests' callers
    /// stay as small.
    #[cold]
    #[inline(never)]
    fn intersect_shape(&self, j: usize, ray: &Ray, t_min: f32, t_max: f32) -> Option<(f32, f32, f32)> {
        match self.shapes[j].kind {
            ShapeKind::Voxel { grid, cell } => {
                self.sdf_grids[grid as usize].intersect(cell, ray, t_min, t_max).map(|t| (t, 0.0, 0.0))
            }
            ShapeKind::Segment { curves, segment } => {
                self.curves[curves as usize].intersect(segment, ray, t_min, t_max).map(|(t, v)| (t, v, 0.0))
            }
        }
    }

    /// The surface at a hit of the other shapes' primitive `j`: for a voxel, as Mitsuba's `sdfgrid` defines it
    /// (no texture coordinates or tangents, the normals of [`SdfGrid::normals`]); for a curve segment, as its
    /// `linearcurve` ([`LinearCurves::surface`]).
    fn shape_interaction(&self, ray: &Ray, hit: &Hit, j: usize) -> Interaction {
        let p = ray.at(hit.t);
        let (ng, ns, uv, dpdu, dpdv, material, position_error, leaving) = match self.shapes[j].kind {
            ShapeKind::Voxel { grid: g, .. } => {
                let grid = &self.sdf_grids[g as usize];
                let (ng, ns) = grid.normals(p);
                // The root is refined to a millionth of a voxel; a ten-thousandth more is margin for the
                // rounding of the transforms and of the interpolant near it.
                let err = 8.0 * f32::EPSILON * p.abs().max_element() + 1e-4 * grid.voxel_extent();
                let material = self.sdf_materials[g as usize];
                (ng, ns, Vec2::ZERO, Vec3::ZERO, Vec3::ZERO, material, err, Leaving::None)
            }
            ShapeKind::Segment { curves: c, segment } => {
                let curves = &self.curves[c as usize];
                let s = curves.surface(segment, p, hit.u);
                // The entry is solved in double precision from single-precision inputs: the point is as
                // uncertain as a few ulps of the control points' coordinates and of the distance.
                let err = 8.0 * f32::EPSILON * (curves.magnitude(segment) + p.abs().max_element());
                let material = self.curve_materials[c as usize];
                // A segment is convex, so a ray leaving it outward cannot enter it again.
                (s.normal, s.normal, s.uv, s.dpdu, s.dpdv, material, err, Leaving::Outward)
            }
        };
        Interaction {
            p,
            ng,
            ns,
            uv,
            dpdu,
            dpdv,
            mesh_point: MeshPoint::NONE,
            material,
            light: crate::light::NO_LIGHT,
            primitive: hit.prim,
            leaving,
            position_error,
        }
    }

    /// Asks the cache for what [`Geometry::interaction`] reads of triangle primitive `prim` beyond its
    /// vertices (its source and normal) while the traversal goes on: on the path from one bounce to the next
    /// these would otherwise be cache misses in a large mesh. (The vertices come from the pack just tested.)
    #[inline(always)]
    fn prefetch_surface(&self, prim: u32) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
            let i = (prim as usize).wrapping_sub(self.spheres.len());
            if let Some(source) = self.triangle_sources.get(i) {
                // SAFETY: prefetching has no effect on memory and never faults; the pointers are in bounds.
                unsafe {
                    _mm_prefetch::<_MM_HINT_T0>((source as *const (u32, u32)).cast::<i8>());
                    if let Some(n) = self.triangle_normals.get(i) {
                        _mm_prefetch::<_MM_HINT_T0>((n as *const Vec3).cast::<i8>());
                    }
                }
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = prim;
    }
}

/// `src[at(&k)]` for every `k` of `keys`, in parallel. The reads jump about a large array (the primitives in
/// file order, read in a structure's leaf order), so each one asks the cache for the element
/// [`GATHER_AHEAD`] keys on: the processor's own reordering overlaps only the few reads its window holds.
fn gather<T: Copy + Send + Sync>(src: &[T], keys: &[u32], at: impl Fn(&u32) -> usize + Sync) -> Vec<T> {
    use rayon::prelude::*;
    keys.par_iter()
        .enumerate()
        .map(|(j, k)| {
            #[cfg(target_arch = "x86_64")]
            if let Some(ahead) = keys.get(j + GATHER_AHEAD).and_then(|a| src.get(at(a))) {
                // SAFETY: prefetching has no effect on memory and never faults; the pointer is in bounds.
                unsafe {
                    std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
                        (ahead as *const T).cast::<i8>(),
                    )
                };
            }
            src[at(k)]
        })
        .collect()
}

/// How many keys ahead [`gather`] prefetches.
const GATHER_AHEAD: usize = 16;

/// Hits of a pack offered to the nearest hit so far.
struct Offer<'a, const ANY: bool> {
    best: &'a mut Nearest,
    taken: bool,
}

impl<const ANY: bool> LaneSink for Offer<'_, ANY> {
    #[inline(always)]
    fn limit(&self) -> f32 {
        self.best.limit()
    }

    #[inline(always)]
    fn hit(&mut self, id: u32, t: f32, u: f32, v: f32) -> bool {
        self.taken |= self.best.offer(id, (t, u, v));
        ANY
    }
}

/// Exact bounds of the part of a triangle inside a box, by Sutherland–Hodgman clipping of the polygon against
/// the six planes (the "perfect splits" of Havran 2000, used by Wald and Havran 2006).
fn clip_triangle(tri: &Triangle, clip: &Aabb) -> Aabb {
    let mut poly: Vec<Vec3> = tri.v.to_vec();
    for axis in 0..3 {
        for (bound, keep_below) in [(clip.min[axis], false), (clip.max[axis], true)] {
            if poly.is_empty() {
                return Aabb::EMPTY;
            }
            let inside = |p: &Vec3| {
                if keep_below { p[axis] <= bound } else { p[axis] >= bound }
            };
            let mut out = Vec::with_capacity(poly.len() + 1);
            for j in 0..poly.len() {
                let a = poly[j];
                let b = poly[(j + 1) % poly.len()];
                let (ia, ib) = (inside(&a), inside(&b));
                if ia {
                    out.push(a);
                }
                if ia != ib {
                    let t = (bound - a[axis]) / (b[axis] - a[axis]);
                    let mut p = a + (b - a) * t;
                    p[axis] = bound;
                    out.push(p);
                }
            }
            poly = out;
        }
    }
    poly.iter().fold(Aabb::EMPTY, |b, &p| b.grow(p)).intersection(clip)
}
