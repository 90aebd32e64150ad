//! The shading modes on a real GPU pipeline, through wgpu (feature `gpu`),
//! and their shaders for other renderers.
//!
//! [`GpuRasterizer`] draws exactly the triangles the CPU
//! [`crate::Rasterizer`] draws, in its order, through the same view and
//! projection in WebGPU's clip conventions (depth in [0, 1], y up), with the
//! flat, Gouraud and Phong modes written in WGSL, into an `Rgba32Float`
//! colour target (alpha: coverage) with a `Depth32Float` depth buffer, and
//! reads the frame back into a [`crate::Film`]. The scene reaches the
//! shaders in storage buffers (any number of lights and materials;
//! `buffers.rs`), area lights as the CPU rasterizer's fixed sample points.
//!
//! The lighting equation is written once in WGSL (`shaders/equation.wgsl`,
//! [`wgsl::EQUATION`]), term for term as [`crate::lighting`] writes it, with
//! the contract's values where WGSL leaves `pow` undefined; every mode's
//! shader calls it, and [`evaluate`] runs it in a compute shader at given
//! shading points. [`export`] writes the modes' shaders as WGSL, or as
//! GLSL 430 translated by naga ([`glsl`]).
//!
//! [`Gpu::new`] picks the adapter as wgpu programs do (`WGPU_BACKEND`,
//! `WGPU_ADAPTER_NAME`, `WGPU_POWER_PREF`, or a name). What agrees with the
//! CPU and why is in docs/gpu.md. Without the `gpu` feature only [`wgsl`]
//! and [`export`] (WGSL) are built.

// Its sizes are memory costs (`crate::budget`).
#[cfg(feature = "gpu")]
pub(crate) mod buffers;
#[cfg(feature = "gpu")]
mod device;
#[cfg(feature = "gpu")]
mod evaluate;
pub mod export;
#[cfg(feature = "gpu")]
pub mod glsl;
#[cfg(feature = "gpu")]
mod raster;
pub mod wgsl;

#[cfg(feature = "gpu")]
pub use device::{AdapterInfo, Gpu, NO_ADAPTER_HINT};
#[cfg(feature = "gpu")]
pub use evaluate::evaluate;
#[cfg(feature = "gpu")]
pub use raster::{FrameTiming, GpuFrames, GpuRasterizer, GpuStats};

/// Why a build without the `gpu` feature has no GPU backend.
pub const NOT_BUILT: &str = "this phongref was built without the `gpu` feature \
     (build it with the default features, or with `--features gpu`)";
