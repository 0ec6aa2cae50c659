//! raylab: a CPU ray tracer for scenes of spheres and triangles, built to show why one acceleration
//! structure is faster than another.
//!
//! The layout follows the architecture: [`geometry`] (rays, boxes, spheres, triangles), [`accel`] (the
//! acceleration-structure interface, its registry and the structures), [`scene`] (editable scene, render-ready
//! scene, built-in scenes), [`render`] (camera, sampling, integrator, film, parallel driver), [`bench`] (the
//! structures measured against each other: tables, CSV, JSON, charts) and [`settings`].
//! The `raylab` binary is glue over this library.
#![warn(missing_docs)]

pub mod accel;
pub mod bench;
pub mod geometry;
pub mod render;
pub mod scene;
pub mod settings;

pub use settings::Settings;
