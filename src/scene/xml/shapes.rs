//! Stage 3, shapes: `sphere`, `obj`, `ply`, `serialized`, `rectangle`, `cube`, `disk`, `cylinder`, `sdfgrid`
//! and `linearcurve`, each with its BSDF and area emitter (`shapegroup` and `instance` are in
//! [`super::instances`]).

use super::build::Builder;
use super::props::{Obj, Props};
use crate::geometry::{LinearCurves, SdfGrid};
use crate::geometry::{Mesh, Sphere, Vec3};
use crate::medium::VolumeGrid;
use crate::scene::error::{LoadError, MESH_FILE_LIMIT, read_file_limited};
use crate::scene::mesh_io::{LoadedMesh, MeshFormat, parse_mesh, parse_serialized};
use crate::scene::spectrum::SpectrumUse;
use crate::scene::vertex_spheres::{auto_radius, vertex_spheres};
use crate::scene::{CurvesObject, MeshObject, SdfGridObject, ShapeMedia, SpectrumParam, SphereObject};
use glam::{Affine3A, Mat3, Mat4, Vec3 as V3};

/// The shape plugins, for messages.
const SHAPE_TYPES: &str =
    "sphere, obj, ply, serialized, rectangle, cube, disk, cylinder, sdfgrid, linearcurve, shapegroup, instance, merge";

/// A mesh read from a file: its vertices first (`file_vertices` of them), and whether to load it as one sphere
/// per vertex (`raylab_spheres`, with `raylab_radius`).
struct FileMesh {
    mesh: Mesh,
    file_vertices: usize,
    as_spheres: bool,
    radius: Option<f32>,
}

/// What every shape plugin takes: its node, transform, BSDF node, area emission and orientation.
#[derive(Clone, Copy)]
struct Shape<'a> {
    node: &'a super::resolve::Node,
    to_world: Mat4,
    bsdf: Option<usize>,
    /// An area emitter's radiance, and the texture that multiplies it.
    radiance: Option<(Vec3, Option<u32>)>,
    flip: bool,
    /// The media on its two sides.
    media: ShapeMedia,
}

impl Builder<'_> {
    pub(super) fn shape(&mut self, o: Obj) -> Result<(), LoadError> {
        let ty = self.node_type(o.node)?;
        let node = self.r.node(o.node);
        match ty {
            "sphere" | "obj" | "ply" | "serialized" | "rectangle" | "cube" | "disk" | "cylinder" | "sdfgrid"
            | "linearcurve" => {}
            // Built only through the instances that use it.
            "shapegroup" => return Ok(()),
            "instance" => return self.instance(o),
            "merge" => return self.merge(o),
            _ => {
                return self.unsupported(node.error(format!(
                    "unsupported shape type {ty} (supported: {SHAPE_TYPES})",
                    ty = crate::text::quote(ty)
                )));
            }
        }
        let mut p = Props::new(self.r, o.node)?;
        let to_world = self.instance_to_world * p.transform("to_world")?.unwrap_or(Mat4::IDENTITY);
        if to_world.determinant().abs() < 1e-30 {
            return Err(node.error("the shape's to_world is not invertible"));
        }
        let bsdfs = p.objects("bsdf");
        let bsdf = self.at_most_one(bsdfs, "bsdf on a shape")?.map(|b| b.node);
        let emitters = p.objects("emitter");
        let emitter = self.at_most_one(emitters, "emitter on a shape")?;
        let radiance = match emitter {
            None => None,
            Some(e) => self.area_emitter(e)?,
        };
        let flip = p.bool("flip_normals")?.unwrap_or(false);
        let media = self.shape_media(&mut p)?;

        let shape = Shape { node, to_world, bsdf, radiance, flip, media };
        if ty == "sphere" {
            return self.sphere(p, &shape);
        }
        if ty == "sdfgrid" {
            return self.sdf_grid(p, o, &shape);
        }
        if ty == "linearcurve" {
            return self.linear_curves(p, o, &shape);
        }
        self.mesh_shape(p, ty, o, &shape)
    }

    /// A `sphere` shape.
    fn sphere(&mut self, mut p: Props, s: &Shape) -> Result<(), LoadError> {
        let Shape { node, to_world, bsdf, radiance, flip, media } = *s;
        let center = p.vec3("center", "point")?.unwrap_or(Vec3::ZERO);
        let radius = p.float("radius")?.unwrap_or(1.0);
        self.finish(&p)?;
        if radius <= 0.0 {
            return Err(node.error("sphere radius must be positive"));
        }
        if flip {
            self.unsupported(node.error("flip_normals on a sphere is not supported (its normals face out)"))?;
        }
        let lin = Mat3::from_mat4(to_world);
        let scales = [lin.x_axis.length(), lin.y_axis.length(), lin.z_axis.length()];
        let (lo, hi) = scales.iter().fold((f32::INFINITY, 0f32), |(a, b), &s| (a.min(s), b.max(s)));
        // Mitsuba warns about a non-uniform scale or a shear and renders a sphere of the radius its to_world
        // gives the local x axis, its texture coordinates still taken through the full inverse (sphere.cpp).
        let uniform = hi - lo <= 1e-3 * hi;
        if !uniform {
            let e = node.error("a sphere's to_world must scale uniformly (lenient: as Mitsuba, the x axis's scale)");
            self.unsupported(e)?;
        }
        let scale = if uniform { (scales[0] + scales[1] + scales[2]) / 3.0 } else { scales[0] };
        let c = to_world.transform_point3(center.into());
        let material = self.material(bsdf, radiance, media)?;
        let sphere = Sphere::new(c.into(), radius * scale);
        if !sphere.center.is_finite() || !sphere.radius.is_finite() {
            return Err(node.error("the sphere is not finite"));
        }
        // The local frame: the inverse of the linear part at unit scale (a rotation's transpose, up to
        // rounding). A frame within rounding of the world's is the world's, so that such spheres shade as
        // unrotated ones.
        let to_local = (lin / scale).inverse();
        let to_local =
            if to_local.is_finite() && !to_local.abs_diff_eq(Mat3::IDENTITY, 1e-6) { to_local } else { Mat3::IDENTITY };
        self.add_geometry(node, std::mem::size_of::<SphereObject>() as u64)?;
        self.scene.spheres.push(SphereObject { sphere, material, to_local });
        Ok(())
    }

    /// Refuses an area emitter on shape `s` (`what`, for the message), which neither raylab nor Mitsuba can
    /// sample on an SDF grid or a curve, and its `flip_normals`.
    fn neither_emitting_nor_flipped(&mut self, s: &Shape, what: &str) -> Result<(), LoadError> {
        if s.radiance.is_some() {
            return Err(s.node.error(format!("{what} cannot be an area emitter (nor can it in Mitsuba)")));
        }
        if s.flip {
            self.unsupported(s.node.error(format!("flip_normals on {what} is not supported")))?;
        }
        Ok(())
    }

    /// An `sdfgrid` shape: a one-channel grid volume file of signed distances over the unit cube of its frame.
    fn sdf_grid(&mut self, mut p: Props, o: Obj, s: &Shape) -> Result<(), LoadError> {
        let Shape { node, to_world, bsdf, media, .. } = *s;
        let Some((filename, fnode)) = p.string("filename")? else {
            return Err(node.error("an sdfgrid needs a filename (a one-channel grid volume file)"));
        };
        let smooth = match p.string("normals")? {
            None => true,
            Some((m, n)) => match m.as_str() {
                "smooth" => true,
                "analytic" => false,
                _ => return Err(n.error(format!("bad normals {} (smooth or analytic)", crate::text::quote(&m)))),
            },
        };
        self.finish(&p)?;
        self.neither_emitting_nor_flipped(s, "an sdfgrid")?;
        let path = self.find_named_file(o.node, fnode, &filename, "SDF grid", "")?;
        let (values, res) = match self.sdf_files.get(&path) {
            Some(f) => f.clone(),
            None => {
                let bytes = read_file_limited(&path, MESH_FILE_LIMIT)?;
                self.input_bytes += bytes.len() as u64;
                let vol = VolumeGrid::parse(&bytes).map_err(|e| LoadError::file(&path, e))?;
                if vol.channels != 1 {
                    let e = format!("an SDF grid has one channel, this file has {}", vol.channels);
                    return Err(LoadError::file(&path, e));
                }
                self.add_geometry(node, bytes.len() as u64)?;
                self.files.push(path.clone());
                let f: (std::sync::Arc<[f32]>, [usize; 3]) = (vol.data.into(), vol.res);
                self.sdf_files.insert(path, f.clone());
                f
            }
        };
        let grid = SdfGrid::new(res, values, Affine3A::from_mat4(to_world), smooth).map_err(|e| node.error(e))?;
        // Each copy (an instance) has voxels of its own; the samples are shared.
        let voxel_bytes = grid.voxel_count() as u64 * std::mem::size_of::<crate::geometry::ShapePrimitive>() as u64;
        self.add_geometry(node, voxel_bytes)?;
        let material = self.material(bsdf, None, media)?;
        self.scene.sdf_grids.push(SdfGridObject { grid, material });
        Ok(())
    }

    /// A `linearcurve` shape: the curves of a text file of control points (`x y z radius` per line, blank
    /// lines between curves), the positions under `to_world`, the radii as given (as in Mitsuba).
    fn linear_curves(&mut self, mut p: Props, o: Obj, s: &Shape) -> Result<(), LoadError> {
        let Shape { node, to_world, bsdf, media, .. } = *s;
        let Some((filename, fnode)) = p.string("filename")? else {
            return Err(node.error("a linearcurve needs a filename (a text file of x y z radius lines)"));
        };
        self.finish(&p)?;
        self.neither_emitting_nor_flipped(s, "a linearcurve")?;
        let path = self.find_named_file(o.node, fnode, &filename, "curve", "")?;
        let bytes = read_file_limited(&path, MESH_FILE_LIMIT)?;
        self.input_bytes += bytes.len() as u64;
        let text = std::str::from_utf8(&bytes).map_err(|_| LoadError::file(&path, "a curve file must be text"))?;
        let (mut points, curves) = crate::scene::mesh_io::parse_curves(text, &path)?;
        for q in &mut points {
            let w = to_world.transform_point3(V3::new(q[0], q[1], q[2]));
            if !w.is_finite() {
                return Err(node.error("the curve's to_world takes a control point to infinity"));
            }
            (q[0], q[1], q[2]) = (w.x, w.y, w.z);
        }
        let curves = LinearCurves::new(points, &curves).map_err(|e| LoadError::file(&path, e))?;
        let bytes = curves.segment_count() as u64
            * (std::mem::size_of::<crate::geometry::ShapePrimitive>() + 2 * std::mem::size_of::<[f32; 4]>()) as u64;
        self.add_geometry(node, bytes)?;
        self.files.push(path);
        let material = self.material(bsdf, None, media)?;
        self.scene.curves.push(CurvesObject { curves, material });
        Ok(())
    }

    /// A shape made of triangles (`obj`, `ply`, `serialized`, `rectangle`, `cube`, `disk`, `cylinder`), or of
    /// one sphere per vertex of a mesh file.
    fn mesh_shape(&mut self, mut p: Props, ty: &str, o: Obj, s: &Shape) -> Result<(), LoadError> {
        let Shape { node, to_world, bsdf, radiance, flip, media } = *s;
        let (mut mesh, file_vertices, as_spheres, radius) = match ty {
            "rectangle" => (rectangle(), 4, false, None),
            "cube" => (cube(), 24, false, None),
            "disk" => {
                let m = super::primitives::disk();
                let n = m.positions.len();
                (m, n, false, None)
            }
            "cylinder" => {
                let p0 = p.vec3("p0", "point")?.unwrap_or(Vec3::ZERO);
                let p1 = p.vec3("p1", "point")?.unwrap_or(Vec3::new(0.0, 0.0, 1.0));
                let radius = p.float("radius")?.unwrap_or(1.0);
                let Some(m) = super::primitives::cylinder(p0, p1, radius) else {
                    return Err(node.error("a cylinder needs a positive radius and p0 different from p1"));
                };
                let n = m.positions.len();
                (m, n, false, None)
            }
            _ => match self.file_mesh(&mut p, ty, o)? {
                Some(f) => (f.mesh, f.file_vertices, f.as_spheres, f.radius),
                None => return self.finish(&p),
            },
        };
        self.finish(&p)?;
        transform_mesh(&mut mesh, to_world, flip);
        if !mesh.positions.iter().all(|v| v.is_finite()) {
            return Err(node.error("the shape's to_world moves vertices out of floating-point range"));
        }

        if as_spheres {
            if radiance.is_some() {
                let e = node.error("an area emitter on a mesh loaded as spheres is not supported");
                self.unsupported(e)?;
            }
            let points = &mesh.positions[..file_vertices];
            let radius = match radius {
                // In the file's units, scaled like the vertices.
                Some(r) => r * Mat3::from_mat4(to_world).determinant().abs().cbrt(),
                None => match auto_radius(&mesh, points) {
                    Some(rule) => rule.radius(),
                    None => return Err(node.error("cannot choose a sphere radius: give raylab_radius")),
                },
            };
            if !(radius > 0.0 && radius.is_finite()) {
                return Err(node.error(format!("the sphere radius {radius} is not a positive finite number")));
            }
            let material = self.material(bsdf, None, media)?;
            self.add_geometry(node, (points.len() * std::mem::size_of::<SphereObject>()) as u64)?;
            let spheres = vertex_spheres(points, radius);
            self.scene.spheres.extend(spheres.into_iter().map(|sphere| SphereObject::new(sphere, material)));
            return Ok(());
        }
        if mesh.indices.is_empty() {
            return Err(node.error("the mesh has no faces (a point cloud): load it with raylab_spheres=true"));
        }
        let v = mesh.positions.len() as u64;
        let bytes = v * 16
            + mesh.normals.as_ref().map_or(0, |_| v * 16)
            + mesh.uvs.as_ref().map_or(0, |_| v * 8)
            + mesh.indices.len() as u64 * 12
            + mesh.attributes.iter().map(|a| a.values.len() as u64 * 4).sum::<u64>();
        self.add_geometry(node, bytes)?;
        let material = self.material(bsdf, radiance, media)?;
        self.scene.meshes.push(MeshObject { mesh, material });
        Ok(())
    }

    /// The mesh of an `obj`, `ply` or `serialized` shape, with the file's normals or Mitsuba's computed ones;
    /// `None` when `--lenient` skips an unreadable file.
    fn file_mesh(&mut self, p: &mut Props, ty: &str, o: Obj) -> Result<Option<FileMesh>, LoadError> {
        let node = self.r.node(o.node);
        let Some((filename, fnode)) = p.string("filename")? else {
            return Err(node.error(format!("a {ty} shape needs a filename", ty = crate::text::quote(ty))));
        };
        let face_normals = p.bool("face_normals")?.unwrap_or(false);
        // Mitsuba flips v for OBJ files by default (their v runs up the image), not for PLY; serialized
        // meshes take no such option.
        let flip_tex_coords =
            if ty == "serialized" { false } else { p.bool("flip_tex_coords")?.unwrap_or(ty == "obj") };
        let shape_index = match p.int("shape_index")? {
            Some(i) if ty != "serialized" => {
                return Err(node.error(format!("shape_index ({i}) is a property of serialized shapes only")));
            }
            Some(i) if (0..=i64::from(u32::MAX)).contains(&i) => i as u32,
            Some(i) => return Err(node.error(format!("shape_index {i} must not be negative"))),
            None => 0,
        };
        let as_spheres = p.bool("raylab_spheres")?.unwrap_or(false);
        let radius = p.float("raylab_radius")?;
        if radius.is_some() && !as_spheres {
            return Err(node.error("raylab_radius needs raylab_spheres=true"));
        }
        if radius.is_some_and(|r| r <= 0.0) {
            return Err(node.error("raylab_radius must be positive"));
        }
        let loaded = match ty {
            "serialized" => self.load_serialized(o.node, fnode, &filename, shape_index),
            "obj" => self.load_mesh_file(o.node, fnode, &filename, MeshFormat::Obj),
            _ => self.load_mesh_file(o.node, fnode, &filename, MeshFormat::Ply),
        };
        let loaded = match loaded {
            Ok(m) => m,
            Err(e) if self.lenient => {
                self.warnings.push(e);
                return Ok(None);
            }
            Err(e) => return Err(e),
        };
        let mut mesh = loaded.mesh;
        if flip_tex_coords && let Some(uvs) = &mut mesh.uvs {
            for uv in uvs.iter_mut() {
                uv.y = 1.0 - uv.y;
            }
        }
        if face_normals {
            mesh.normals = None;
        } else if mesh.normals.is_none() && !as_spheres && !mesh.indices.is_empty() {
            let normals = smooth_normals(&mesh);
            // A mesh whose computed normals are its faces' (flat pieces: walls, boxes) shades the same
            // without them, and each hit saves their interpolation.
            if !matches_face_normals(&mesh, &normals) {
                mesh.normals = Some(normals);
            }
        }
        Ok(Some(FileMesh { mesh, file_vertices: loaded.file_vertices, as_spheres, radius }))
    }

    /// Mesh `shape_index` of a `.serialized` file, decompressed within what is left of the memory budget.
    fn load_serialized(
        &mut self,
        shape: usize,
        fnode: &super::resolve::Node,
        filename: &str,
        shape_index: u32,
    ) -> Result<LoadedMesh, LoadError> {
        let path = self.find_named_file(shape, fnode, filename, "mesh", "")?;
        let key = (path.clone(), shape_index);
        if let Some(m) = self.serialized.get(&key) {
            return Ok(m.clone());
        }
        let bytes = read_file_limited(&path, MESH_FILE_LIMIT)?;
        // One file often holds every mesh of a scene: its bytes count once towards the budget.
        if !self.files.contains(&path) {
            self.input_bytes += bytes.len() as u64;
            self.files.push(path.clone());
        }
        let m = parse_serialized(&bytes, shape_index, &path, self.geometry_budget_left())?;
        self.serialized.insert(key, m.clone());
        Ok(m)
    }

    fn load_mesh_file(
        &mut self,
        shape: usize,
        fnode: &super::resolve::Node,
        filename: &str,
        format: MeshFormat,
    ) -> Result<LoadedMesh, LoadError> {
        let path = self.find_named_file(
            shape,
            fnode,
            filename,
            "mesh",
            "; for the report's models run `raylab models fetch` or pass --models DIR",
        )?;
        if let Some(m) = self.meshes.get(&path) {
            return Ok(m.clone());
        }
        // The shape's type picks the reader, as in Mitsuba, whatever the extension.
        let bytes = read_file_limited(&path, MESH_FILE_LIMIT)?;
        self.input_bytes += bytes.len() as u64;
        let m = parse_mesh(&bytes, format, &path)?;
        self.files.push(path.clone());
        self.meshes.insert(path, m.clone());
        Ok(m)
    }

    /// The radiance of an `area` emitter attached to a shape, and the texture that multiplies it.
    fn area_emitter(&mut self, o: Obj) -> Result<Option<(Vec3, Option<u32>)>, LoadError> {
        let ty = self.node_type(o.node)?;
        if ty != "area" {
            let e = self
                .r
                .node(o.at)
                .error(format!("an emitter inside a shape must be 'area', found {ty}", ty = crate::text::quote(ty)));
            self.unsupported(e)?;
            return Ok(None);
        }
        let mut p = Props::new(self.r, o.node)?;
        let l = self.spectrum(&mut p, "radiance", SpectrumUse::Emission)?;
        if p.has("to_world") {
            return Err(self.r.node(o.node).error("an area emitter takes its shape's transform, not a to_world"));
        }
        self.finish(&p)?;
        Ok(Some(match l {
            // Evaluated at the surface's texture coordinates (meshes; spheres refuse it).
            Some(SpectrumParam::Texture(t)) => (Vec3::ONE, Some(t)),
            l => (self.constant_emission(l, "radiance", self.r.node(o.node))?, None),
        }))
    }
}

/// Mitsuba's rectangle: [−1, 1]² in the z = 0 plane, facing +z, with texture coordinates ((x + 1)/2, (y + 1)/2).
fn rectangle() -> Mesh {
    let mut m = Mesh::default();
    let v = |x, y| Vec3::new(x, y, 0.0);
    m.push_quad(v(-1.0, -1.0), v(1.0, -1.0), v(1.0, 1.0), v(-1.0, 1.0));
    m.uvs = Some(m.positions.iter().map(|p| glam::Vec2::new((p.x + 1.0) * 0.5, (p.y + 1.0) * 0.5)).collect());
    m
}

/// Mitsuba's cube: [−1, 1]³, faces pointing outwards, each face mapped onto [0, 1]² in texture space as
/// Mitsuba maps it (four vertices a face, so 24 in all).
fn cube() -> Mesh {
    // Per face, its corners as sign triples, counter-clockwise seen from outside, taking the texture
    // coordinates (0, 1), (1, 1), (1, 0), (0, 0) in this order.
    const FACES: [[[i8; 3]; 4]; 6] = [
        [[1, -1, -1], [1, -1, 1], [-1, -1, 1], [-1, -1, -1]],
        [[1, 1, -1], [-1, 1, -1], [-1, 1, 1], [1, 1, 1]],
        [[1, -1, -1], [1, 1, -1], [1, 1, 1], [1, -1, 1]],
        [[1, -1, 1], [1, 1, 1], [-1, 1, 1], [-1, -1, 1]],
        [[-1, -1, 1], [-1, 1, 1], [-1, 1, -1], [-1, -1, -1]],
        [[1, 1, -1], [1, -1, -1], [-1, -1, -1], [-1, 1, -1]],
    ];
    let corner_uv = [(0.0, 1.0), (1.0, 1.0), (1.0, 0.0), (0.0, 0.0)];
    let mut m = Mesh::default();
    let mut uvs = Vec::with_capacity(24);
    for face in FACES {
        let base = m.positions.len() as u32;
        for (c, &(u, v)) in face.iter().zip(&corner_uv) {
            m.positions.push(Vec3::new(c[0].into(), c[1].into(), c[2].into()));
            uvs.push(glam::Vec2::new(u, v));
        }
        m.indices.push([base, base + 1, base + 2]);
        m.indices.push([base + 3, base, base + 2]);
    }
    m.uvs = Some(uvs);
    m
}

/// Vertex normals for a mesh file without them, as Mitsuba computes them: each face's unit normal added to
/// its corners weighted by the corner's interior angle (Thürmer and Wüthrich, "Computing Vertex Normals from
/// Polygonal Facets", JGT 1998).
fn smooth_normals(mesh: &Mesh) -> Vec<Vec3> {
    let mut n = vec![Vec3::ZERO; mesh.positions.len()];
    for &[a, b, c] in &mesh.indices {
        let p = [a, b, c].map(|i| mesh.positions[i as usize]);
        let Some(face) = (p[1] - p[0]).cross(p[2] - p[0]).try_normalize() else { continue };
        for (k, &i) in [a, b, c].iter().enumerate() {
            let e1 = (p[(k + 1) % 3] - p[k]).normalize_or_zero();
            let e2 = (p[(k + 2) % 3] - p[k]).normalize_or_zero();
            let angle = e1.dot(e2).clamp(-1.0, 1.0).acos();
            n[i as usize] += face * angle;
        }
    }
    n.into_iter().map(|v| v.try_normalize().unwrap_or(Vec3::X)).collect()
}

/// Whether every vertex normal equals the normal of every face using the vertex (to rounding).
fn matches_face_normals(mesh: &Mesh, normals: &[Vec3]) -> bool {
    mesh.indices.iter().all(|&[a, b, c]| {
        let p = [a, b, c].map(|i| mesh.positions[i as usize]);
        let Some(face) = (p[1] - p[0]).cross(p[2] - p[0]).try_normalize() else { return true };
        [a, b, c].iter().all(|&i| normals[i as usize].dot(face) > 1.0 - 1e-6)
    })
}

/// Applies `m` to positions and (by the inverse transpose) normals; a mirroring transform or `flip` reverses
/// the winding so the geometric normal keeps facing the same side as the shading normals.
fn transform_mesh(mesh: &mut Mesh, m: Mat4, flip: bool) {
    for p in &mut mesh.positions {
        *p = m.transform_point3(V3::from(*p)).into();
    }
    let normal_m = Mat3::from_mat4(m).inverse().transpose();
    if let Some(ns) = &mut mesh.normals {
        for n in ns.iter_mut() {
            let t: Vec3 = (normal_m * V3::from(*n)).normalize_or_zero().into();
            *n = if flip { -t } else { t };
        }
    }
    if (Mat3::from_mat4(m).determinant() < 0.0) != flip {
        for t in &mut mesh.indices {
            t.swap(1, 2);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cube_faces_point_outwards() {
        let m = cube();
        for i in 0..m.indices.len() {
            let t = m.triangle(i);
            let c = (t.v[0] + t.v[1] + t.v[2]) / 3.0;
            assert!(t.normal().dot(c) > 0.0, "triangle {i}");
        }
    }
}
