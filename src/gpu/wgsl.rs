//! The WGSL sources: the scene's bindings and the lighting equation once,
//! and each shading mode's vertex and fragment shaders over them.
//!
//! A mode's module is `bindings.wgsl`, `equation.wgsl`, `vertices.wgsl` and
//! the mode's own file, concatenated (WGSL has no includes): what phongref
//! compiles and what `phongref shader --lang wgsl` writes.

use crate::raster::Mode;

/// The uniform and storage buffers every shader reads.
pub const BINDINGS: &str = include_str!("shaders/bindings.wgsl");
/// The lighting equation: `shade` and what it calls.
pub const EQUATION: &str = include_str!("shaders/equation.wgsl");
/// The vertex buffer the modes pull from.
pub const VERTICES: &str = include_str!("shaders/vertices.wgsl");
/// The compute shader that evaluates the equation at given points.
pub const EVALUATE: &str = include_str!("shaders/evaluate.wgsl");

/// The entry point of the vertex shaders.
pub const VERTEX_ENTRY: &str = "vs_main";
/// The entry point of the fragment shaders.
pub const FRAGMENT_ENTRY: &str = "fs_main";
/// The entry point of the evaluation shader.
pub const COMPUTE_ENTRY: &str = "cs_main";

/// The mode's own shaders.
fn mode_source(mode: Mode) -> &'static str {
    match mode {
        Mode::Flat => include_str!("shaders/flat.wgsl"),
        Mode::Gouraud => include_str!("shaders/gouraud.wgsl"),
        Mode::Phong => include_str!("shaders/phong.wgsl"),
    }
}

/// The whole WGSL module of a mode: its vertex shader `vs_main` and
/// fragment shader `fs_main`.
pub fn mode_module(mode: Mode) -> String {
    [BINDINGS, EQUATION, VERTICES, mode_source(mode)].join("\n")
}

/// The module of the evaluation compute shader `cs_main`.
pub fn evaluate_module() -> String {
    [BINDINGS, EQUATION, EVALUATE].join("\n")
}
