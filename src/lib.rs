//! phongref: a ray-casting reference renderer for the classic empirical
//! illumination models (Phong, Blinn-Phong), with the rasterizing shading
//! modes it judges and an oracle that measures how far an image is from
//! the reference.
//!
//! Data flows one way: a [`Scene`] is loaded and validated
//! ([`Scene::load`]), turned into world [`geometry::Geometry`] and a BVH
//! ([`Prepared`]), and ray-cast in f64 into a [`Film`]
//! ([`Prepared::render`]), or drawn by the [`Rasterizer`] in a shading
//! [`Mode`]. Every renderer evaluates the one equation in [`lighting`].
//! [`oracle::compare`] measures an image against a reference.
//!
//! ```no_run
//! use phongref::{oracle, Mode, Prepared, Rasterizer, RenderOptions, Scene};
//!
//! let scene = Scene::load("reference/three_spheres.toml".as_ref())?;
//! let prepared = Prepared::from_scene(scene, true, 0.0);
//! let no_shadows = RenderOptions { no_shadows: true, ..RenderOptions::default() };
//! let (reference, _) = prepared.render(&no_shadows, &|_| {});
//! let rasterizer = Rasterizer::new(&prepared.scene, &prepared.geometry);
//! let (phong, _) = rasterizer.draw(Mode::Phong);
//! let metrics = oracle::compare(&reference, &phong, &oracle::Options::default())?;
//! println!("RMSE {}", metrics.rmse);
//! # Ok::<(), phongref::Error>(())
//! ```

#![warn(missing_docs)]
// Unsafe by exception: only the SIMD kernels (`accel::wide::simd`), the
// rasterizer's AVX2 dispatch (`raster::avx2`), the Embree binding
// (`bvhbench::embree`) and the OS calls (`os`) allow it.
#![deny(unsafe_code)]
#![deny(unsafe_op_in_unsafe_fn)]

pub mod accel;
pub mod aov;
pub mod budget;
pub mod bvhbench;
pub mod camera;
pub mod cancel;
pub mod corpus;
pub mod error;
pub mod export;
pub mod film;
pub mod geometry;
pub mod gpu;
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
mod sampling;
pub mod scene;
pub mod threads;
mod timing;

pub use cancel::Cancel;
pub use error::{Error, Result};
pub use film::Film;
pub use pipeline::Prepared;
pub use raster::{Mode, RasterStats, Rasterizer};
pub use raycast::{Precision, RenderOptions, RenderStats};
pub use scene::Scene;
