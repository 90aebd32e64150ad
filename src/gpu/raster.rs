//! [`GpuRasterizer`]: the CPU rasterizer's triangles, in its order, drawn by
//! a GPU through wgpu in one of the shading modes, read back into a
//! [`Film`].

use std::sync::Arc;
use std::time::Instant;

use glam::DVec3;

use super::buffers::{self, FrameData, Words};
use super::device::{Gpu, Pipeline, COLOR_FORMAT, DEPTH_FORMAT};
use super::wgsl;
use crate::cancel::Cancel;
use crate::error::{Error, Result};
use crate::film::{Film, Repairs};
use crate::geometry::Geometry;
use crate::light::Light;
use crate::lighting::Material;
use crate::raster::{face_normal, fixed_light_samples, IndexedMesh, Mode};
use crate::scene::Scene;

/// How the frame times were measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameTiming {
    /// GPU time of the render pass, from timestamp queries written at its
    /// beginning and end.
    Timestamps,
    /// Wall time from submitting the frame to the queue being idle (the
    /// adapter has no timestamp queries).
    SubmitToIdle,
}

impl FrameTiming {
    /// `gpu_timestamps` or `submit_to_idle`, as `raster --json` says.
    pub fn name(self) -> &'static str {
        match self {
            FrameTiming::Timestamps => "gpu_timestamps",
            FrameTiming::SubmitToIdle => "submit_to_idle",
        }
    }
}

/// Counts from one GPU frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GpuStats {
    /// Triangles submitted.
    pub triangles: u64,
    /// Pixels covered in the image.
    pub pixels_shaded: u64,
    /// What the image could not hold as computed, counted per pixel.
    pub repairs: Repairs,
}

/// The last of several timed frames and their median time.
#[derive(Clone, Debug)]
pub struct GpuFrames {
    /// The image.
    pub film: Film,
    /// Its counts.
    pub stats: GpuStats,
    /// The median frame time, milliseconds.
    pub frame_ms: f64,
    /// The fastest frame, milliseconds.
    pub min_ms: f64,
    /// How it was measured.
    pub timing: FrameTiming,
}

/// The scene's buffers on the GPU, the frame's targets, and the buffers
/// frames are read back through.
pub struct GpuRasterizer<'g> {
    gpu: &'g Gpu,
    width: u32,
    height: u32,
    triangles: u32,
    background: [f64; 3],
    /// Scene values held at f32's range when cast (counted per frame, as
    /// the CPU rasterizer does).
    values_beyond_f32: u64,
    buffers: SceneBuffers,
    color: wgpu::TextureView,
    depth: wgpu::TextureView,
    color_texture: wgpu::Texture,
    /// The colour target's rows, padded to wgpu's copy alignment.
    readback: wgpu::Buffer,
    padded_row: u32,
    timer: Option<Timer>,
}

/// The buffers of `bindings.wgsl`, `vertices.wgsl` and `flat.wgsl`.
struct SceneBuffers {
    frame: wgpu::Buffer,
    lights: wgpu::Buffer,
    samples: wgpu::Buffer,
    materials: wgpu::Buffer,
    vertices: wgpu::Buffer,
    /// The triangles' vertex indices: the index buffer of Gouraud and
    /// Phong, a storage buffer of flat.
    triangles: wgpu::Buffer,
    faces: wgpu::Buffer,
}

/// Timestamp queries at the beginning and end of the render pass.
struct Timer {
    queries: wgpu::QuerySet,
    resolved: wgpu::Buffer,
    read: wgpu::Buffer,
}

const STORAGE: wgpu::BufferUsages = wgpu::BufferUsages::STORAGE;

impl<'g> GpuRasterizer<'g> {
    /// Uploads the triangles of `geometry` (built from `scene` with
    /// tessellated spheres), exactly those the CPU rasterizer draws and in
    /// its order, with the scene's lights and materials in f32.
    pub fn new(gpu: &'g Gpu, scene: &Scene, geometry: &Geometry) -> Result<Self> {
        let mesh = IndexedMesh::build(geometry);
        let cam = &scene.camera;
        let limit = gpu.max_texture_side();
        if cam.width > limit || cam.height > limit {
            return Err(Error::Gpu(format!(
                "{} x {} pixels: {} draws at most {limit} x {limit}",
                cam.width,
                cam.height,
                gpu.info().label()
            )));
        }
        let buffers = SceneBuffers::new(gpu, scene, &mesh)?;
        let target = |format, usage| {
            gpu.device.create_texture(&wgpu::TextureDescriptor {
                label: Some("phongref target"),
                size: wgpu::Extent3d {
                    width: cam.width,
                    height: cam.height,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT | usage,
                view_formats: &[],
            })
        };
        let padded_row = (cam.width * 16).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
        let (color_texture, depth, readback) = gpu.checked("allocating the frame", || {
            let color = target(COLOR_FORMAT, wgpu::TextureUsages::COPY_SRC);
            let depth = target(DEPTH_FORMAT, wgpu::TextureUsages::empty());
            let readback = gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("phongref readback"),
                size: u64::from(padded_row) * u64::from(cam.height),
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            });
            (color, depth, readback)
        })?;
        Ok(GpuRasterizer {
            gpu,
            width: cam.width,
            height: cam.height,
            triangles: mesh.tris.len() as u32,
            background: scene.render.background.to_f64(),
            values_beyond_f32: scene.values_beyond_f32(),
            buffers,
            color: color_texture.create_view(&Default::default()),
            depth: depth.create_view(&Default::default()),
            color_texture,
            readback,
            padded_row,
            timer: gpu.timestamps.then(|| Timer::new(gpu)),
        })
    }

    /// Number of triangles drawn per frame.
    pub fn triangles(&self) -> usize {
        self.triangles as usize
    }

    /// Compiles the mode's shaders and draws one frame unseen: drivers
    /// finish compiling at the first draw (lavapipe's takes tens of
    /// milliseconds), which is set-up, not a frame's time.
    pub fn prepare(&self, mode: Mode) -> Result<()> {
        let drawing = self.drawing(mode)?;
        self.submit(mode, &drawing).map(drop)
    }

    /// Draws one frame in `mode`.
    pub fn draw(&self, mode: Mode) -> Result<(Film, GpuStats)> {
        let frames = self.draw_timed(mode, 1, &|| {})?;
        Ok((frames.film, frames.stats))
    }

    /// Draws `frames` frames (at least one), timing each (see
    /// [`FrameTiming`]), then reads the last one back. `progress` is called
    /// after each frame.
    pub fn draw_timed(&self, mode: Mode, frames: u32, progress: &dyn Fn()) -> Result<GpuFrames> {
        self.draw_timed_cancellable(mode, frames, progress, &Cancel::new())
    }

    /// [`GpuRasterizer::draw_timed`] that stops soon after `cancel` is set
    /// (it checks between frames: a frame, once submitted, runs to its
    /// end) and then returns [`Error::Cancelled`] instead of an image.
    pub fn draw_timed_cancellable(
        &self,
        mode: Mode,
        frames: u32,
        progress: &dyn Fn(),
        cancel: &Cancel,
    ) -> Result<GpuFrames> {
        let drawing = self.drawing(mode)?;
        let mut wall = Vec::new();
        let mut gpu_times = Vec::new();
        for _ in 0..frames.max(1) {
            cancel.check()?;
            wall.push(self.submit(mode, &drawing)?);
            if let Some(timer) = &self.timer {
                gpu_times.push(timer.read(self.gpu)?);
            }
            progress();
        }
        // Timestamps count only if every frame had a sane pair.
        let (mut times, timing) = if self.timer.is_some() && gpu_times.iter().all(Option::is_some) {
            let times = gpu_times.into_iter().flatten().collect();
            (times, FrameTiming::Timestamps)
        } else {
            (wall, FrameTiming::SubmitToIdle)
        };
        cancel.check()?;
        let (film, stats) = self.read_film()?;
        let min_ms = times.iter().copied().fold(f64::INFINITY, f64::min);
        Ok(GpuFrames {
            film,
            stats,
            frame_ms: crate::timing::median(&mut times),
            min_ms,
            timing,
        })
    }

    /// The mode's pipeline and the scene bound to it.
    fn drawing(&self, mode: Mode) -> Result<(Arc<Pipeline>, wgpu::BindGroup)> {
        let pipeline = self.pipeline(mode)?;
        let bind_group = self
            .gpu
            .checked("binding the scene", || self.bind_group(mode, &pipeline))?;
        Ok((pipeline, bind_group))
    }

    /// Draws one frame and waits for it; gives the wall time from submit
    /// to idle, milliseconds.
    fn submit(
        &self,
        mode: Mode,
        (pipeline, bind_group): &(Arc<Pipeline>, wgpu::BindGroup),
    ) -> Result<f64> {
        let Pipeline::Render(render) = &**pipeline else {
            return Err(Error::Internal("a mode's pipeline renders".into()));
        };
        let commands = self
            .gpu
            .checked("drawing", || self.encode(mode, render, bind_group))?;
        let start = Instant::now();
        self.gpu.queue.submit([commands]);
        self.gpu.wait()?;
        Ok(start.elapsed().as_secs_f64() * 1e3)
    }

    fn pipeline(&self, mode: Mode) -> Result<Arc<Pipeline>> {
        self.gpu
            .pipeline(mode.name(), |device| render_pipeline(device, mode))
    }

    /// The scene's buffers bound as the mode's shaders declare them.
    fn bind_group(&self, mode: Mode, pipeline: &Pipeline) -> wgpu::BindGroup {
        let b = &self.buffers;
        let mut bound = vec![
            (0, &b.frame),
            (1, &b.lights),
            (2, &b.samples),
            (3, &b.materials),
            (4, &b.vertices),
        ];
        if mode == Mode::Flat {
            bound.extend([(5, &b.triangles), (6, &b.faces)]);
        }
        let entries: Vec<wgpu::BindGroupEntry> = bound
            .into_iter()
            .map(|(binding, buffer)| wgpu::BindGroupEntry {
                binding,
                resource: buffer.as_entire_binding(),
            })
            .collect();
        self.gpu
            .device
            .create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(mode.name()),
                layout: &pipeline.layout(),
                entries: &entries,
            })
    }

    /// One frame's commands: clear, draw every triangle, and resolve the
    /// timestamps.
    fn encode(
        &self,
        mode: Mode,
        pipeline: &wgpu::RenderPipeline,
        bind_group: &wgpu::BindGroup,
    ) -> wgpu::CommandBuffer {
        let mut encoder = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some(mode.name()),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &self.color,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &self.depth,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: self
                    .timer
                    .as_ref()
                    .map(|t| wgpu::RenderPassTimestampWrites {
                        query_set: &t.queries,
                        beginning_of_pass_write_index: Some(0),
                        end_of_pass_write_index: Some(1),
                    }),
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, bind_group, &[]);
            let corners = 3 * self.triangles;
            if mode == Mode::Flat {
                pass.draw(0..corners, 0..1);
            } else {
                pass.set_index_buffer(self.buffers.triangles.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..corners, 0, 0..1);
            }
        }
        if let Some(t) = &self.timer {
            encoder.resolve_query_set(&t.queries, 0..2, &t.resolved, 0);
            encoder.copy_buffer_to_buffer(&t.resolved, 0, &t.read, 0, 16);
        }
        encoder.finish()
    }

    /// The colour target as a film: coverage from alpha, the background
    /// where nothing was drawn, every value through [`Repairs`].
    fn read_film(&self) -> Result<(Film, GpuStats)> {
        let mut encoder = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        encoder.copy_texture_to_buffer(
            self.color_texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &self.readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.padded_row),
                    rows_per_image: None,
                },
            },
            wgpu::Extent3d {
                width: self.width,
                height: self.height,
                depth_or_array_layers: 1,
            },
        );
        self.gpu.queue.submit([encoder.finish()]);
        let bytes = self.gpu.read(&self.readback)?;
        Ok(self.film(&bytes))
    }

    /// The film of the read-back rows.
    fn film(&self, bytes: &[u8]) -> (Film, GpuStats) {
        let mut film = Film::new(self.width, self.height);
        let mut repairs = Repairs::default();
        let mut background = Repairs::default();
        let bg = background.store_rgb(self.background, (0, 0));
        let mut covered = 0u64;
        for y in 0..self.height {
            let row = &bytes[(y * self.padded_row) as usize..];
            for x in 0..self.width {
                let texel: [f32; 4] = std::array::from_fn(|c| {
                    let at = 16 * x as usize + 4 * c;
                    f32::from_le_bytes([row[at], row[at + 1], row[at + 2], row[at + 3]])
                });
                if texel[3] > 0.0 {
                    covered += 1;
                    let c = [texel[0], texel[1], texel[2]].map(f64::from);
                    let rgb = repairs.store_rgb(c, (x, y));
                    film.set(x, y, rgb, 1.0);
                } else {
                    film.set(x, y, bg, 0.0);
                }
            }
        }
        let uncovered = u64::from(self.width) * u64::from(self.height) - covered;
        repairs.saturated_values +=
            background.saturated_values * uncovered + self.values_beyond_f32;
        let stats = GpuStats {
            triangles: u64::from(self.triangles),
            pixels_shaded: covered,
            repairs,
        };
        (film, stats)
    }
}

impl SceneBuffers {
    fn new(gpu: &Gpu, scene: &Scene, mesh: &IndexedMesh) -> Result<SceneBuffers> {
        let lights: Vec<Light<f32>> = scene.lights.iter().map(|l| l.cast()).collect();
        let uv = fixed_light_samples(&lights);
        let (light_bytes, sample_bytes) = buffers::lights(&lights, |i, s| uv[i][s as usize]);
        let materials: Vec<Material<f32>> = scene.materials.iter().map(|m| m.cast()).collect();
        let vertex_bytes = vertex_bytes(mesh);
        let face_bytes = face_bytes(mesh);
        let index_bytes: Vec<u8> = mesh
            .tris
            .iter()
            .flatten()
            .flat_map(|i| i.to_le_bytes())
            .collect();
        for (what, bytes) in [
            ("the vertices", vertex_bytes.len()),
            ("the triangles", face_bytes.len()),
            ("the area-light samples", sample_bytes.len()),
        ] {
            gpu.fits(what, bytes)?;
        }
        let frame = buffers::frame(&frame_data(scene));
        gpu.checked("uploading the scene", || SceneBuffers {
            frame: gpu.buffer("frame", &frame, 0, wgpu::BufferUsages::UNIFORM),
            lights: gpu.buffer("lights", &light_bytes, buffers::LIGHT_SIZE, STORAGE),
            samples: gpu.buffer("light samples", &sample_bytes, 16, STORAGE),
            materials: gpu.buffer(
                "materials",
                &buffers::materials(&materials),
                buffers::MATERIAL_SIZE,
                STORAGE,
            ),
            vertices: gpu.buffer("vertices", &vertex_bytes, buffers::VERTEX_SIZE, STORAGE),
            triangles: gpu.buffer(
                "triangles",
                &index_bytes,
                12,
                STORAGE | wgpu::BufferUsages::INDEX,
            ),
            faces: gpu.buffer("faces", &face_bytes, buffers::FACE_SIZE, STORAGE),
        })
    }
}

/// The `Frame` uniform of a scene: WebGPU's projection times the view.
pub(crate) fn frame_data(scene: &Scene) -> FrameData {
    let cam = &scene.camera;
    let vp = cam.webgpu_projection_matrix() * cam.view_matrix();
    let f = |p: DVec3| p.as_vec3().to_array();
    FrameData {
        view_projection: vp.as_mat4().to_cols_array(),
        eye: f(cam.eye),
        model: scene.render.model,
        ambient: {
            let a = scene.render.ambient.cast::<f32>();
            [a.x, a.y, a.z]
        },
        two_sided: scene.render.two_sided,
        view_fallback: f((cam.eye - cam.look_at).normalize_or_zero()),
        light_count: scene.lights.len() as u32,
    }
}

/// Every distinct vertex. The raw normals (which Phong shading
/// interpolates by their lengths) are scaled by one power of two, so that
/// the longest is in [1, 2): exact, direction-preserving, and clear of
/// f32's overflow and of the flushing of tiny values to zero.
fn vertex_bytes(mesh: &IndexedMesh) -> Vec<u8> {
    let longest = mesh
        .vertices
        .iter()
        .map(|v| v.n.length())
        .filter(|l| l.is_finite())
        .fold(0.0, f64::max);
    let scale = if longest > 0.0 {
        2f64.powi(-(longest.log2().floor() as i32))
    } else {
        1.0
    };
    let mut w = Words::default();
    for v in &mesh.vertices {
        buffers::vertex(&mut w, v.p, v.material, v.n * scale, v.n_unit);
    }
    w.bytes()
}

/// Every triangle's centroid and unit geometric normal, in f64 as the CPU
/// rasterizer's flat mode computes them.
fn face_bytes(mesh: &IndexedMesh) -> Vec<u8> {
    let mut w = Words::default();
    for t in 0..mesh.tris.len() {
        let c = mesh.corners(t);
        let p = c.map(|v| v.p);
        let centroid = (p[0] + p[1] + p[2]) / 3.0;
        buffers::face(&mut w, centroid, mesh.materials[t], face_normal(p));
    }
    w.bytes()
}

/// A mode's render pipeline: its WGSL, depth test `Less` into
/// `Depth32Float` (the first of equal depths wins, as on the CPU), no
/// culling, counter-clockwise fronts, `Rgba32Float` colour without
/// blending.
fn render_pipeline(device: &wgpu::Device, mode: Mode) -> Pipeline {
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(mode.name()),
        source: wgpu::ShaderSource::Wgsl(wgsl::mode_module(mode).into()),
    });
    Pipeline::Render(
        device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(mode.name()),
            layout: None,
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some(wgsl::VERTEX_ENTRY),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                front_face: wgpu::FrontFace::Ccw,
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some(wgsl::FRAGMENT_ENTRY),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: COLOR_FORMAT,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        }),
    )
}

impl Timer {
    fn new(gpu: &Gpu) -> Timer {
        let buffer = |usage| {
            gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("phongref timestamps"),
                size: 16,
                usage,
                mapped_at_creation: false,
            })
        };
        Timer {
            queries: gpu.device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("phongref timestamps"),
                ty: wgpu::QueryType::Timestamp,
                count: 2,
            }),
            resolved: buffer(wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC),
            read: buffer(wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ),
        }
    }

    /// The last frame's pass time in milliseconds; `None` if the pair is
    /// not increasing (some drivers write zeros).
    fn read(&self, gpu: &Gpu) -> Result<Option<f64>> {
        let bytes = gpu.read(&self.read)?;
        let stamp = |i: usize| {
            let mut b = [0u8; 8];
            b.copy_from_slice(&bytes[8 * i..8 * i + 8]);
            u64::from_le_bytes(b)
        };
        let (begin, end) = (stamp(0), stamp(1));
        let period_ns = f64::from(gpu.queue.get_timestamp_period());
        Ok((end > begin).then(|| (end - begin) as f64 * period_ns * 1e-6))
    }
}
