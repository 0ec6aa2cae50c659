//! raylab: a CPU ray tracer for scenes of spheres and triangles, built to show why one acceleration
//! structure is faster than another.
//!
//! The layout follows the architecture: [`geometry`] (rays, boxes, spheres, triangles), [`accel`] (the
//! acceleration-structure interface, its registry and the structures), [`scene`] (editable scene, render-ready
//! scene, built-in scenes), [`render`] (camera, sampling, integrator, film, parallel driver), [`mod@bench`] (the
//! structures measured against each other: tables, CSV, JSON, charts) and [`settings`]; [`atomic`] writes
//! files atomically and cleans up after interrupted writes, [`text`] makes user input safe to quote in
//! messages.
//! The `raylab` binary is glue over this library.
//!
//! Rendering a built-in scene from code:
//!
//! ```
//! use raylab::accel::AccelParams;
//! use raylab::render::{self, PhongIntegrator, RenderOptions};
//! use raylab::scene::{Defines, RenderScene, builtin};
//!
//! let mut scene = builtin::build("cornell", &Defines::default()).unwrap();
//! (scene.settings.width, scene.settings.height) = (16, 12);
//! let settings = scene.settings.clone();
//! let ready = RenderScene::build(scene, "bvh", &AccelParams::default()).unwrap();
//! let integrator = PhongIntegrator { max_depth: settings.max_depth, light_samples: settings.light_samples };
//! let out = render::render(&ready, &settings, &integrator, RenderOptions::default()).unwrap();
//! assert_eq!(out.image.pixels.len(), 16 * 12);
//! assert_eq!(out.counters.camera, 16 * 12 * u64::from(settings.samples_per_pixel));
//! ```
#![warn(missing_docs)]

pub mod accel;
pub mod atomic;
pub mod bench;
pub mod bsdf;
pub mod geometry;
pub mod image;
pub mod light;
pub mod medium;
pub mod render;
pub mod scene;
pub mod settings;
pub mod text;
pub mod texture;

pub use settings::Settings;
