//! The GPU: an adapter chosen as wgpu programs choose one, its device and
//! queue, and what the rest of the module needs of them (checked calls,
//! the pipelines compiled once, buffers read back).

use std::sync::{Arc, Mutex};

use crate::error::{Error, Result};

/// What to install when there is no adapter at all.
pub const NO_ADAPTER_HINT: &str = "install a Vulkan driver; on Debian or Ubuntu \
     `apt-get install mesa-vulkan-drivers` gives lavapipe, Vulkan on the CPU, which works headless";

/// The colour format the frames are drawn into.
pub(crate) const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;

/// The depth format.
pub(crate) const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// The adapter a [`Gpu`] runs on, as `raster --json` prints it.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct AdapterInfo {
    /// The adapter's name (`llvmpipe (LLVM 19.1.7, 256 bits)`).
    pub name: String,
    /// The driver's name and version information, as one string.
    pub driver: String,
    /// `discrete_gpu`, `integrated_gpu`, `virtual_gpu`, `cpu` or `other`.
    pub device_type: String,
    /// The graphics API wgpu drives it through: `vulkan`, `gl`, `metal`,
    /// `dx12`.
    pub api: String,
}

impl AdapterInfo {
    fn of(info: &wgpu::AdapterInfo) -> AdapterInfo {
        let driver = [info.driver.as_str(), info.driver_info.as_str()]
            .iter()
            .filter(|s| !s.is_empty())
            .copied()
            .collect::<Vec<_>>()
            .join(" ");
        let device_type = match info.device_type {
            wgpu::DeviceType::DiscreteGpu => "discrete_gpu",
            wgpu::DeviceType::IntegratedGpu => "integrated_gpu",
            wgpu::DeviceType::VirtualGpu => "virtual_gpu",
            wgpu::DeviceType::Cpu => "cpu",
            wgpu::DeviceType::Other => "other",
        };
        AdapterInfo {
            name: info.name.clone(),
            driver,
            device_type: device_type.to_string(),
            api: info.backend.to_str().to_string(),
        }
    }

    /// `name (api)`, for messages and plots.
    pub fn label(&self) -> String {
        format!("{} ({})", self.name, self.api)
    }
}

/// A device and queue on the chosen adapter.
pub struct Gpu {
    pub(crate) device: wgpu::Device,
    pub(crate) queue: wgpu::Queue,
    info: AdapterInfo,
    /// Whether render passes can be timed with timestamp queries.
    pub(crate) timestamps: bool,
    /// Pipelines compiled so far, by name: compiling is the slow part of
    /// setting up (LLVM on lavapipe), and does not depend on the scene.
    pipelines: Mutex<Vec<(&'static str, Arc<Pipeline>)>>,
    /// The first error the device reported outside a checked call.
    uncaptured: Arc<Mutex<Option<String>>>,
}

/// A compiled pipeline and the layout of its bind group 0.
pub(crate) enum Pipeline {
    /// A mode's vertex and fragment shaders.
    Render(wgpu::RenderPipeline),
    /// A compute shader.
    Compute(wgpu::ComputePipeline),
}

impl Pipeline {
    /// The layout of bind group 0, as the shaders declare it.
    pub fn layout(&self) -> wgpu::BindGroupLayout {
        match self {
            Pipeline::Render(p) => p.get_bind_group_layout(0),
            Pipeline::Compute(p) => p.get_bind_group_layout(0),
        }
    }
}

impl Gpu {
    /// Opens the adapter wgpu would choose: the backends of `WGPU_BACKEND`,
    /// the power preference of `WGPU_POWER_PREF`, and the first adapter
    /// whose name contains `name` (case-insensitive), or else
    /// `WGPU_ADAPTER_NAME`, when one is given. Without `WGPU_BACKEND`, the
    /// primary backends (Vulkan, Metal, DirectX 12) are asked first and
    /// OpenGL only when they have no adapter: opening OpenGL probes the
    /// display (EGL), which needs none here.
    pub fn new(name: Option<&str>) -> Result<Gpu> {
        let wanted = name
            .map(str::to_string)
            .or_else(|| std::env::var("WGPU_ADAPTER_NAME").ok())
            .filter(|n| !n.is_empty());
        let tiers = match wgpu::Backends::from_env() {
            Some(b) => vec![b],
            None => vec![wgpu::Backends::PRIMARY, wgpu::Backends::SECONDARY],
        };
        let mut seen = Vec::new();
        for backends in tiers {
            let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
            desc.backends = backends;
            let instance = wgpu::Instance::new(desc);
            let adapter = match &wanted {
                Some(wanted) => named_adapter(&instance, wanted, &mut seen),
                None => {
                    pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
                        power_preference: wgpu::PowerPreference::from_env().unwrap_or_default(),
                        ..Default::default()
                    }))
                    .ok()
                }
            };
            if let Some(adapter) = adapter {
                return Gpu::open(&adapter);
            }
        }
        Err(Error::Gpu(match (wanted, seen.is_empty()) {
            (Some(w), false) => format!(
                "no GPU adapter is named like {w:?}; there are: {}",
                seen.join(", ")
            ),
            (Some(w), true) => {
                format!("no GPU adapter (asked for one named like {w:?}): {NO_ADAPTER_HINT}")
            }
            (None, _) => format!("no GPU adapter: {NO_ADAPTER_HINT}"),
        }))
    }

    /// The device and queue of `adapter`, with timestamp queries when it
    /// has them and its own limits (large meshes need large buffers).
    fn open(adapter: &wgpu::Adapter) -> Result<Gpu> {
        let info = AdapterInfo::of(&adapter.get_info());
        let usages = adapter
            .get_texture_format_features(COLOR_FORMAT)
            .allowed_usages;
        if !usages.contains(wgpu::TextureUsages::RENDER_ATTACHMENT) {
            return Err(Error::Gpu(format!(
                "the adapter {} cannot render into Rgba32Float; on Mesa's GL drivers \
                 set MESA_EXTENSION_OVERRIDE=+GL_ARB_color_buffer_float, or use Vulkan",
                info.label()
            )));
        }
        let timestamps = adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        let features = if timestamps {
            wgpu::Features::TIMESTAMP_QUERY
        } else {
            wgpu::Features::empty()
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("phongref"),
            required_features: features,
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(|e| Error::Gpu(format!("{}: cannot open the device: {e}", info.label())))?;
        let uncaptured = Arc::new(Mutex::new(None::<String>));
        let sink = Arc::clone(&uncaptured);
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            let mut first = sink.lock().unwrap_or_else(|p| p.into_inner());
            first.get_or_insert_with(|| e.to_string());
        }));
        Ok(Gpu {
            device,
            queue,
            info,
            timestamps,
            pipelines: Mutex::new(Vec::new()),
            uncaptured,
        })
    }

    /// The adapter this GPU runs on.
    pub fn info(&self) -> &AdapterInfo {
        &self.info
    }

    /// The largest width and height of an image it draws.
    pub fn max_texture_side(&self) -> u32 {
        self.device.limits().max_texture_dimension_2d
    }

    /// Runs `f`, turning validation and out-of-memory errors it causes on
    /// the device into an error naming `what`.
    pub(crate) fn checked<T>(&self, what: &str, f: impl FnOnce() -> T) -> Result<T> {
        let memory = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let out = f();
        let invalid = pollster::block_on(validation.pop());
        let oom = pollster::block_on(memory.pop());
        match invalid.or(oom) {
            Some(e) => Err(Error::Gpu(format!("{what}: {e}"))),
            None => self.healthy().map(|()| out),
        }
    }

    /// An error if the device reported one outside a checked call.
    fn healthy(&self) -> Result<()> {
        let first = self.uncaptured.lock().unwrap_or_else(|p| p.into_inner());
        match &*first {
            Some(e) => Err(Error::Gpu(format!("the device failed: {e}"))),
            None => Ok(()),
        }
    }

    /// The pipeline called `name`, compiled by `make` the first time.
    pub(crate) fn pipeline(
        &self,
        name: &'static str,
        make: impl FnOnce(&wgpu::Device) -> Pipeline,
    ) -> Result<Arc<Pipeline>> {
        let mut cache = self.pipelines.lock().unwrap_or_else(|p| p.into_inner());
        if let Some((_, p)) = cache.iter().find(|(n, _)| *n == name) {
            return Ok(Arc::clone(p));
        }
        let p = Arc::new(self.checked(&format!("compiling the {name} shaders"), || {
            make(&self.device)
        })?);
        cache.push((name, Arc::clone(&p)));
        Ok(p)
    }

    /// Waits until the queue is idle.
    pub(crate) fn wait(&self) -> Result<()> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))?;
        self.healthy()
    }

    /// A buffer holding `bytes`, at least `min` bytes long (zeros after
    /// them): a binding of an array may not be shorter than one element.
    pub(crate) fn buffer(
        &self,
        label: &str,
        bytes: &[u8],
        min: usize,
        usage: wgpu::BufferUsages,
    ) -> wgpu::Buffer {
        let size = (bytes.len().max(min).max(16) as u64).next_multiple_of(16);
        let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size,
            usage: usage | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        self.queue.write_buffer(&buffer, 0, bytes);
        buffer
    }

    /// The bytes of `buffer` (created with `MAP_READ`), after the queue's
    /// work so far.
    pub(crate) fn read(&self, buffer: &wgpu::Buffer) -> Result<Vec<u8>> {
        let (tx, rx) = std::sync::mpsc::channel();
        buffer.map_async(wgpu::MapMode::Read, .., move |r| {
            // The receiver waits below; it cannot be gone.
            let _ = tx.send(r);
        });
        self.wait()?;
        rx.recv()
            .map_err(|e| Error::Gpu(format!("reading back: {e}")))?
            .map_err(|e| Error::Gpu(format!("reading back: {e}")))?;
        let bytes = buffer
            .get_mapped_range(..)
            .map_err(|e| Error::Gpu(format!("reading back: {e}")))?
            .to_vec();
        buffer.unmap();
        Ok(bytes)
    }

    /// An error unless a storage buffer of `bytes` fits the device's
    /// limits; `what` names what it holds.
    pub(crate) fn fits(&self, what: &str, bytes: usize) -> Result<()> {
        let limits = self.device.limits();
        let max = limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size);
        if bytes as u64 > max {
            return Err(Error::Gpu(format!(
                "{what} need {bytes} bytes of storage buffer; {} allows {max}",
                self.info.label()
            )));
        }
        Ok(())
    }
}

/// The first adapter of `instance` whose name contains `wanted`,
/// case-insensitively; the labels of those that do not go to `seen`.
fn named_adapter(
    instance: &wgpu::Instance,
    wanted: &str,
    seen: &mut Vec<String>,
) -> Option<wgpu::Adapter> {
    let needle = wanted.to_lowercase();
    let adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
    let mut found = None;
    for a in adapters {
        let info = a.get_info();
        if found.is_none() && info.name.to_lowercase().contains(&needle) {
            found = Some(a);
        } else {
            seen.push(AdapterInfo::of(&info).label());
        }
    }
    found
}
