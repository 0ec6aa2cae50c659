//! Tree statistics and structural validation.

use super::*;

impl Bvh {
    /// Shape statistics of the tree: nodes, leaves, depth, bytes, references and SAH cost.
    pub(crate) fn tree_stats(&self) -> AccelStats {
        let mut s = AccelStats {
            bytes: (self.nodes.bytes() + self.prim_ids.len() * 4) as u64,
            primitive_refs: self.prim_ids.len() as u64,
            ..Default::default()
        };
        let Some(root) = self.nodes.root() else {
            s.sah_cost = Some(0.0);
            return s;
        };
        let root_area = root.bounds.surface_area().max(f32::MIN_POSITIVE) as f64;
        let mut cost = 0.0f64;
        let mut stack = vec![(root, 0u32)];
        while let Some((n, d)) = stack.pop() {
            s.nodes += 1;
            let rel = n.bounds.surface_area() as f64 / root_area;
            s.max_depth = s.max_depth.max(d);
            if n.count > 0 {
                s.leaves += 1;
                cost += rel * self.intersection_cost as f64 * n.count as f64;
            } else if let Some(children) = self.nodes.children(n.first) {
                cost += rel * self.traversal_cost as f64;
                stack.extend(children.map(|c| (c, d + 1)));
            }
        }
        s.sah_cost = Some(cost);
        s.avg_prims_per_leaf = if s.leaves == 0 { 0.0 } else { s.primitive_refs as f64 / s.leaves as f64 };
        s
    }

    /// Checks links, bounds and the primitive permutation.
    pub(crate) fn check<P: PrimitiveSet + ?Sized>(&self, prims: &P) -> Result<(), String> {
        let n = prims.len();
        if self.prim_ids.len() != n {
            return Err(format!("{} primitive references for {n} primitives", self.prim_ids.len()));
        }
        let mut seen = vec![false; n];
        for &id in &self.prim_ids {
            let Some(s) = seen.get_mut(id as usize) else { return Err(format!("primitive index {id} out of range")) };
            if std::mem::replace(s, true) {
                return Err(format!("primitive {id} referenced twice"));
            }
        }
        let Some(root) = self.nodes.root() else {
            return if n == 0 { Ok(()) } else { Err(format!("no nodes for {n} primitives")) };
        };
        let mut reached = 0usize;
        let mut visited_wide = 0usize;
        let mut stack = vec![(root, 0usize, None::<u32>)];
        while let Some((node, d, parent)) = stack.pop() {
            if d >= MAX_DEPTH {
                return Err(format!("node deeper than the traversal stack ({MAX_DEPTH})"));
            }
            if node.count > 0 {
                let (first, count) = (node.first as usize, node.count as usize);
                let ids = self
                    .prim_ids
                    .get(first..first + count)
                    .ok_or_else(|| format!("leaf range {first}+{count} out of bounds"))?;
                for &id in ids {
                    if !node.bounds.contains_box(&prims.bounds(id), 0.0) {
                        return Err(format!("leaf at {first} does not cover primitive {id}"));
                    }
                }
                reached += count;
                continue;
            }
            let i = node.first;
            if parent.is_some_and(|p| i <= p) {
                return Err(format!("wide node {} links backwards to {i}", parent.unwrap_or(0)));
            }
            let children = self.nodes.children(i).ok_or_else(|| format!("link to missing wide node {i}"))?;
            visited_wide += 1;
            let mut any = false;
            for child in children {
                any = true;
                if !node.bounds.contains_box(&child.bounds, 0.0) {
                    return Err(format!("a child of wide node {i} is not inside its parent"));
                }
                stack.push((child, d + 1, Some(i)));
            }
            if !any {
                return Err(format!("wide node {i} has no children"));
            }
        }
        if visited_wide != self.nodes.wide_count() {
            return Err(format!("{visited_wide} of {} wide nodes reachable", self.nodes.wide_count()));
        }
        if reached != n {
            return Err(format!("{reached} of {n} primitives reachable"));
        }
        Ok(())
    }
}
