//! The shaders' lighting equation at given shading points, run in a
//! compute shader: how the WGSL `shade` is held against
//! [`crate::lighting::shade`] in f32, point by point.

use super::buffers::{self, FrameData, Words};
use super::device::{Gpu, Pipeline};
use super::wgsl;
use crate::error::{Error, Result};
use crate::lighting::{Environment, Material, ShadingPoint};
use crate::real::{v3, V3};

/// Invocations per workgroup of `evaluate.wgsl`.
const WORKGROUP: u32 = 64;

/// The WGSL `shade` at each point (with its material index), on `gpu`:
/// the lights, ambient and model of `env`, the `materials`, and sample `s`
/// of area light `i` at `sample_uv(i, s)` in the unit square (mapped onto
/// the light in f32 as [`crate::light::Light::sample_point`] does). Every
/// light is visible, as in [`crate::lighting::shade`] with visibility 1.
pub fn evaluate(
    gpu: &Gpu,
    env: &Environment<f32>,
    materials: &[Material<f32>],
    sample_uv: impl Fn(usize, u32) -> [f32; 2],
    points: &[(ShadingPoint<f32>, u32)],
) -> Result<Vec<V3<f32>>> {
    if let Some((_, m)) = points.iter().find(|(_, m)| *m as usize >= materials.len()) {
        return Err(Error::Usage(format!(
            "material {m} of a shading point is not among the {} materials",
            materials.len()
        )));
    }
    let groups = (points.len() as u32).div_ceil(WORKGROUP);
    let most = gpu.device.limits().max_compute_workgroups_per_dimension;
    if groups > most {
        return Err(Error::Usage(format!(
            "{} shading points exceed the {} one dispatch evaluates",
            points.len(),
            u64::from(most) * u64::from(WORKGROUP)
        )));
    }
    let pipeline = gpu.pipeline("evaluate", compute_pipeline)?;
    let Pipeline::Compute(compute) = &*pipeline else {
        return Err(Error::Internal("the evaluation pipeline computes".into()));
    };
    let out_size = (16 * points.len()).max(16) as u64;
    let (bind_group, colors, read) = gpu.checked("uploading the shading points", || {
        upload(gpu, &pipeline, env, materials, &sample_uv, points, out_size)
    })?;
    let commands = gpu.checked("evaluating", || {
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(compute);
            pass.set_bind_group(0, &bind_group, &[]);
            pass.dispatch_workgroups(groups, 1, 1);
        }
        encoder.copy_buffer_to_buffer(&colors, 0, &read, 0, out_size);
        encoder.finish()
    })?;
    gpu.queue.submit([commands]);
    let bytes = gpu.read(&read)?;
    let word = |i: usize| f32::from_le_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
    Ok((0..points.len())
        .map(|k| v3(word(16 * k), word(16 * k + 4), word(16 * k + 8)))
        .collect())
}

/// The buffers of one evaluation, bound; the output buffer and the one it
/// is read back through.
fn upload(
    gpu: &Gpu,
    pipeline: &Pipeline,
    env: &Environment<f32>,
    materials: &[Material<f32>],
    sample_uv: &dyn Fn(usize, u32) -> [f32; 2],
    points: &[(ShadingPoint<f32>, u32)],
    out_size: u64,
) -> (wgpu::BindGroup, wgpu::Buffer, wgpu::Buffer) {
    let storage = wgpu::BufferUsages::STORAGE;
    let frame = buffers::frame(&FrameData {
        view_projection: glam::Mat4::IDENTITY.to_cols_array(),
        eye: [0.0; 3],
        model: env.model,
        ambient: [env.ambient.x, env.ambient.y, env.ambient.z],
        two_sided: false,
        view_fallback: [0.0; 3],
        light_count: env.lights.len() as u32,
    });
    let (lights, samples) = buffers::lights(env.lights, sample_uv);
    let mut w = Words::default();
    for (sp, m) in points {
        buffers::point(&mut w, sp.p, *m, sp.n, sp.v);
    }
    let point_bytes = w.bytes();
    let output = |usage| {
        gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("phongref colours"),
            size: out_size,
            usage,
            mapped_at_creation: false,
        })
    };
    let colors = output(storage | wgpu::BufferUsages::COPY_SRC);
    let read = output(wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ);
    let bound = [
        (
            0,
            gpu.buffer("frame", &frame, 0, wgpu::BufferUsages::UNIFORM),
        ),
        (
            1,
            gpu.buffer("lights", &lights, buffers::LIGHT_SIZE, storage),
        ),
        (2, gpu.buffer("light samples", &samples, 16, storage)),
        (
            3,
            gpu.buffer(
                "materials",
                &buffers::materials(materials),
                buffers::MATERIAL_SIZE,
                storage,
            ),
        ),
        (
            4,
            gpu.buffer("points", &point_bytes, buffers::POINT_SIZE, storage),
        ),
    ];
    let mut entries: Vec<wgpu::BindGroupEntry> = bound
        .iter()
        .map(|(binding, buffer)| wgpu::BindGroupEntry {
            binding: *binding,
            resource: buffer.as_entire_binding(),
        })
        .collect();
    entries.push(wgpu::BindGroupEntry {
        binding: 7,
        resource: colors.as_entire_binding(),
    });
    let bind_group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("evaluate"),
        layout: &pipeline.layout(),
        entries: &entries,
    });
    (bind_group, colors, read)
}

/// The evaluation shader's pipeline.
fn compute_pipeline(device: &wgpu::Device) -> Pipeline {
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("evaluate"),
        source: wgpu::ShaderSource::Wgsl(wgsl::evaluate_module().into()),
    });
    Pipeline::Compute(
        device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("evaluate"),
            layout: None,
            module: &module,
            entry_point: Some(wgsl::COMPUTE_ENTRY),
            compilation_options: Default::default(),
            cache: None,
        }),
    )
}
