//! Rendering: camera, sampling, the shading integrator, the film and the tile-parallel driver.

mod camera;
mod film;
pub mod film_tile;
mod heatmap;
pub mod integrator;
pub mod material;
mod renderer;
mod sampler;
mod stats;

pub use crate::atomic::write_atomic;
pub use camera::Camera;
pub use film::{
    Image, OutputError, OutputFormat, linear_to_srgb8, output_dir, write_image, write_image_at, write_rgb8,
};
pub use heatmap::{HeatMap, LEGEND_MIN_HEIGHT, LEGEND_WIDTH, heatmap, legend_canvas, viridis};
pub use integrator::{Integrator, PhongIntegrator, RayCounters, fresnel_dielectric, reflect, refract};
pub use renderer::{RenderOptions, RenderOutput, render, render_aovs};
pub use sampler::{Rng, Sampler, Strata, permute, stratified_offset};
pub use stats::{Phases, RenderStats};
