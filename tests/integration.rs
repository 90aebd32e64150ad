//! The integration tests, one binary: each file of `tests/` is a module of
//! it (`cargo test --test integration raster::` runs one), and
//! `tests/common/` is what they share.
//!
//! One binary rather than one per file: the shared code is compiled and
//! linked once instead of two dozen times, and the long tests (the
//! property tests, the independent goldens) run beside the others on
//! every core instead of one after another.

mod common;

mod aov;
mod area_lights;
mod bad_input;
mod bvh;
mod closed_form;
mod corpus;
mod degenerate_input;
mod fuzz_parser;
mod golden;
mod gpu_equation;
mod gpu_raster;
mod gpu_shader;
mod independent_goldens;
mod loaders;
mod lod;
mod obj_loading;
mod oracle;
mod outputs;
mod plan;
mod proptest_scenes;
mod raster;
mod reference_meshes;
mod report;
mod resources;
mod stiff_cases;
