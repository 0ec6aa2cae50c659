//! Traversal-cost heat maps (as madmann91/bvh's benchmark draws them): for each pixel, the work its camera ray
//! cost the acceleration structure — nodes (or cells) visited plus primitives tested — so a user can see
//! where each structure spends its effort.

use super::Camera;
use crate::accel::TraversalCounters;
use crate::scene::RenderScene;
use crate::settings::Settings;
use rayon::prelude::*;

/// Width of the legend panel to the right of a heat map.
pub const LEGEND_WIDTH: u32 = 150;

/// Smallest height of a heat map with its legend, so the legend's labels fit beside small images.
pub const LEGEND_MIN_HEIGHT: u32 = 180;

/// The size of a `width × height` heat map with its legend: the image it is written as.
pub fn legend_canvas(width: u32, height: u32) -> (u32, u32) {
    (width.saturating_add(LEGEND_WIDTH), height.max(LEGEND_MIN_HEIGHT))
}

/// The traversal work of one camera ray per pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct HeatMap {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Nodes visited plus primitives tested by the pixel's ray, row-major, top row first.
    pub cost: Vec<u64>,
    /// The work of all rays together.
    pub totals: TraversalCounters,
}

impl HeatMap {
    /// The largest per-pixel cost (0 for an empty image).
    pub fn max_cost(&self) -> u64 {
        self.cost.iter().copied().max().unwrap_or(0)
    }

    /// Mean per-pixel cost.
    pub fn mean_cost(&self) -> f64 {
        if self.cost.is_empty() { 0.0 } else { self.cost.iter().sum::<u64>() as f64 / self.cost.len() as f64 }
    }

    /// The map as 8-bit sRGB bytes (row-major RGB), each pixel coloured by [`viridis`] of its cost over
    /// `scale_max` (costs above it saturate). A fixed `scale_max` lets maps of different structures be compared.
    pub fn to_rgb8(&self, scale_max: u64) -> Vec<u8> {
        let inv = 1.0 / scale_max.max(1) as f32;
        self.cost.iter().flat_map(|&c| viridis((c as f32 * inv).min(1.0))).collect()
    }
}

/// Traces one closest-hit camera ray through the centre of every pixel (from the centre of a thin lens), each
/// counting into a fresh counter, on `settings.threads` threads. Only the structure's work is measured: no shading, no secondary rays.
pub fn heatmap(scene: &RenderScene, settings: &Settings) -> Result<HeatMap, rayon::ThreadPoolBuildError> {
    let (w, h) = (settings.width, settings.height);
    let camera = Camera::new(&scene.camera, w, h);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(settings.threads).build()?;
    let mut cost = vec![0u64; w as usize * h as usize];
    let totals = pool.install(|| {
        cost.par_chunks_mut(w as usize)
            .enumerate()
            .map(|(y, row)| {
                let mut sum = TraversalCounters::default();
                for (x, out) in row.iter_mut().enumerate() {
                    let ray = camera.ray((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32);
                    let mut c = TraversalCounters::default();
                    // The hit itself is not needed; the counters are the result.
                    let _ = scene.accel.closest_hit(&scene.geometry, &ray, 0.0, f32::INFINITY, &mut c);
                    *out = c.nodes_visited + c.intersection_tests;
                    sum += c;
                }
                sum
            })
            .reduce(TraversalCounters::default, |mut a, b| {
                a += b;
                a
            })
    });
    Ok(HeatMap { width: w, height: h, cost, totals })
}

/// Matplotlib's viridis colour map (van der Walt and Smith 2015, CC0), perceptually uniform and readable in
/// grey and by colour-blind viewers: `t` in `[0, 1]` to 8-bit sRGB, interpolated linearly between 9 stops.
pub fn viridis(t: f32) -> [u8; 3] {
    const STOPS: [[f32; 3]; 9] = [
        [68.0, 1.0, 84.0],
        [71.0, 44.0, 122.0],
        [59.0, 81.0, 139.0],
        [44.0, 113.0, 142.0],
        [33.0, 144.0, 141.0],
        [39.0, 173.0, 129.0],
        [92.0, 200.0, 99.0],
        [170.0, 220.0, 50.0],
        [253.0, 231.0, 37.0],
    ];
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let f = t * (STOPS.len() - 1) as f32;
    let i = (f as usize).min(STOPS.len() - 2);
    let a = f - i as f32;
    let (p, q) = (STOPS[i], STOPS[i + 1]);
    [0, 1, 2].map(|k| (p[k] + (q[k] - p[k]) * a + 0.5) as u8)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_ends_and_saturation() {
        assert_eq!(viridis(0.0), [68, 1, 84]);
        assert_eq!(viridis(1.0), [253, 231, 37]);
        assert_eq!(viridis(7.0), viridis(1.0));
        assert_eq!(viridis(f32::NAN), viridis(0.0));
        let m = HeatMap { width: 2, height: 1, cost: vec![0, 10], totals: TraversalCounters::default() };
        assert_eq!(m.to_rgb8(5), [68, 1, 84, 253, 231, 37]);
        assert_eq!(m.max_cost(), 10);
    }
}
