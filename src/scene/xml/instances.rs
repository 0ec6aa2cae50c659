//! Stage 3, instancing: `shapegroup` (shapes built only through instances) and `instance` (a group's shapes
//! under one more transform); and `merge`, Mitsuba's grouping of meshes into fewer for its ray tracer, whose
//! shapes raylab builds as if they stood alone (the image is the same: each keeps its BSDF and emitter).
//!
//! raylab's acceleration structures hold world-space spheres and triangles, so an instance is flattened: each
//! shape of its group is built again with the instance's `to_world` applied after the shape's own, exactly as
//! a copy of the shape written out with the combined transform would be. Every copy counts against the
//! scene's memory budget ([`super::LoadOptions::memory_limit`]), so a scene of very many instances of a large
//! group is refused with a message rather than exhausting memory; mesh files are read once and shared between
//! the copies. Unlike Mitsuba, an emitting shape in a group is accepted (each copy emits) and groups may hold
//! instances of other groups (the transforms compose; reference cycles were refused when resolving).

use super::build::Builder;
use super::props::{Obj, Props};
use crate::scene::error::LoadError;
use glam::Mat4;

impl Builder<'_> {
    /// An `instance`: its group's shapes, transformed by its `to_world`.
    pub(super) fn instance(&mut self, o: Obj) -> Result<(), LoadError> {
        let node = self.r.node(o.node);
        let mut p = Props::new(self.r, o.node)?;
        let to_world = p.transform("to_world")?.unwrap_or(Mat4::IDENTITY);
        let groups = p.objects("shape");
        self.finish(&p)?;
        let Some(group) = self.at_most_one(groups, "shape group in an instance")? else {
            return Err(
                node.error("an instance needs a shape group: <ref id=\"...\"/> to a <shape type=\"shapegroup\">")
            );
        };
        let gnode = self.r.node(group.node);
        if gnode.attr("type") != Some("shapegroup") {
            let ty = gnode.attr("type").unwrap_or("");
            return Err(self
                .r
                .node(group.at)
                .error(format!("an instance refers to a shape group, not a {ty} shape", ty = crate::text::quote(ty))));
        }
        self.instantiated.insert(group.node);
        let mut gp = Props::new(self.r, group.node)?;
        let members = gp.objects("shape");
        self.finish(&gp)?;
        let outer = self.instance_to_world;
        self.instance_to_world = outer * to_world;
        let result = members.iter().try_for_each(|&m| {
            if self.r.node(m.node).attr("type") == Some("shapegroup") {
                let e = self.r.node(m.at).error("a shape group inside a shape group is never built (use an instance)");
                return self.unsupported(e);
            }
            self.shape(m)
        });
        self.instance_to_world = outer;
        result
    }

    /// A `merge`: its shapes, each built as a shape of its own. It takes no properties (Mitsuba's does not
    /// read the ones of other shapes, such as `to_world`).
    pub(super) fn merge(&mut self, o: Obj) -> Result<(), LoadError> {
        let mut p = Props::new(self.r, o.node)?;
        let members = p.objects("shape");
        self.finish(&p)?;
        members.iter().try_for_each(|&m| self.shape(m))
    }

    /// Notes the top-level shape groups no instance used.
    pub(super) fn unused_shape_groups(&mut self, shapes: &[Obj]) {
        for o in shapes {
            let n = self.r.node(o.node);
            if n.attr("type") == Some("shapegroup") && !self.instantiated.contains(&o.node) {
                self.warnings.push(n.error("this shape group is used by no instance, so nothing of it is rendered"));
            }
        }
    }
}
