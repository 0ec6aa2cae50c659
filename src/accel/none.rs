//! `none`: no acceleration, every ray tests every primitive. The report's baseline, and the reference every
//! other structure is checked against.

use super::{
    AccelError, AccelParams, AccelStats, Accelerator, Build, Hit, Nearest, ParamSpec, PrimitiveSet, TraversalCounters,
    test_primitive,
};
use crate::geometry::Ray;

/// Brute force: a loop over all primitives.
#[derive(Clone, Debug)]
pub struct BruteForce {
    count: u32,
}

impl Build for BruteForce {
    const NAME: &'static str = "none";
    const SUMMARY: &'static str = "no acceleration: every ray tests every primitive (the reference)";
    const PARAMS: &'static [ParamSpec] = &[];

    fn build<P: PrimitiveSet + ?Sized>(prims: &P, _params: &AccelParams) -> Result<Self, AccelError> {
        Ok(Self { count: prims.len() as u32 })
    }
}

impl<P: PrimitiveSet + ?Sized> Accelerator<P> for BruteForce {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn closest_hit(&self, prims: &P, ray: &Ray, t_min: f32, t_max: f32, c: &mut TraversalCounters) -> Option<Hit> {
        // In index order the tie rule (lowest index among equal distances) is what a strict `t < t_best` gives;
        // `Nearest` states it once for every structure.
        let mut best = Nearest::new(t_max);
        for i in 0..self.count {
            test_primitive::<P, false>(prims, i, ray, t_min, &mut best);
        }
        c.intersection_tests += u64::from(self.count);
        best.hit()
    }

    fn any_hit(&self, prims: &P, ray: &Ray, t_min: f32, t_max: f32, c: &mut TraversalCounters) -> bool {
        for i in 0..self.count {
            c.intersection_tests += 1;
            if prims.intersect(i, ray, t_min, t_max).is_some() {
                return true;
            }
        }
        false
    }

    fn validate(&self, prims: &P) -> Result<(), String> {
        if self.count as usize == prims.len() {
            Ok(())
        } else {
            Err(format!("built over {} primitives, the set has {}", self.count, prims.len()))
        }
    }

    fn stats(&self) -> AccelStats {
        AccelStats {
            nodes: 1,
            leaves: 1,
            primitive_refs: u64::from(self.count),
            avg_prims_per_leaf: f64::from(self.count),
            ..Default::default()
        }
    }
}
