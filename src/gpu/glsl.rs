//! The modes' shaders in GLSL 430 core (the first GLSL with the storage
//! buffers the lights need), translated from the one WGSL source by naga,
//! wgpu's own translator: for GL programs that want the contract's exact
//! equation.

use naga::back::glsl;

use super::wgsl;
use crate::error::{Error, Result};
use crate::raster::Mode;

/// The GLSL version written.
pub const VERSION: u16 = 430;

/// The highest binding number the shaders use.
const LAST_BINDING: u32 = 7;

/// The vertex and fragment shaders of `mode`, in that order. Bindings keep
/// their WGSL numbers (`layout(binding = N)`, group 0); clip space is left
/// as the vertex shader computes it, so a GL program sets
/// `frame.view_projection` to GL's matrix.
pub fn shaders(mode: Mode) -> Result<(String, String)> {
    let source = wgsl::mode_module(mode);
    let module = naga::front::wgsl::parse_str(&source)
        .map_err(|e| Error::Internal(format!("the {mode} WGSL: {}", e.emit_to_string(&source))))?;
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .map_err(|e| Error::Internal(format!("the {mode} WGSL: {e}")))?;
    let stage = |stage, entry: &str| translate(&module, &info, stage, entry, mode);
    Ok((
        stage(naga::ShaderStage::Vertex, wgsl::VERTEX_ENTRY)?,
        stage(naga::ShaderStage::Fragment, wgsl::FRAGMENT_ENTRY)?,
    ))
}

/// One entry point of the module as GLSL.
fn translate(
    module: &naga::Module,
    info: &naga::valid::ModuleInfo,
    shader_stage: naga::ShaderStage,
    entry_point: &str,
    mode: Mode,
) -> Result<String> {
    let binding_map = (0..=LAST_BINDING)
        .map(|binding| (naga::ResourceBinding { group: 0, binding }, binding as u8))
        .collect();
    let options = glsl::Options {
        version: glsl::Version::Desktop(VERSION),
        writer_flags: glsl::WriterFlags::empty(),
        binding_map,
        zero_initialize_workgroup_memory: false,
    };
    let pipeline = glsl::PipelineOptions {
        shader_stage,
        entry_point: entry_point.to_string(),
        multiview: None,
    };
    let mut out = String::new();
    let failed = |e: glsl::Error| Error::Internal(format!("translating the {mode} shaders: {e}"));
    let mut writer = glsl::Writer::new(
        &mut out,
        module,
        info,
        &options,
        &pipeline,
        naga::proc::BoundsCheckPolicies::default(),
    )
    .map_err(failed)?;
    writer.write().map_err(failed)?;
    Ok(out)
}
