//! phongref: a ray-casting reference renderer for the classic empirical
//! illumination models (Phong, Blinn-Phong), with the rasterizing shading
//! modes it judges.
//!
//! Data flows one way: a [`scene::Scene`] is loaded and validated, turned
//! into world [`geometry::Geometry`] and an [`accel::Accel`], and rendered by
//! the [`raycast::RayCaster`] (or drawn by the [`raster::Rasterizer`] in a
//! shading mode) into a [`film::Film`]. Every renderer evaluates
//! the one equation in [`lighting`].

#![warn(missing_docs)]
// Unsafe by exception: only the SIMD kernels (`accel::wide::simd`), the
// Embree binding (`bvhbench::embree`) and the OS calls (`os`) allow it.
#![deny(unsafe_code)]
#![deny(unsafe_op_in_unsafe_fn)]

pub mod accel;
pub mod bvhbench;
pub mod camera;
pub mod error;
pub mod export;
pub mod film;
pub mod geometry;
pub mod light;
pub mod lighting;
pub mod oracle;
#[allow(unsafe_code)]
pub mod os;
pub mod pipeline;
pub mod plan;
pub mod raster;
pub mod raycast;
pub mod real;
pub mod report;
pub mod sampling;
pub mod scene;

pub use error::{Error, Result};
