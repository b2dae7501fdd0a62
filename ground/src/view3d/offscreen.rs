//! Off-screen rendering: the 3-D view on its own wgpu device, read back as RGBA8 rows (headless
//! mode, snapshots, tests). Same [`SceneRenderer`] as the egui widget.

use super::camera::OrbitCamera;
use super::gpu::{SceneRenderer, Targets};
use super::scene::Scene;

/// What the error says when there is no adapter at all.
const NO_ADAPTER: &str = "no wgpu adapter found (no GPU driver and no software rasteriser); on Debian/Ubuntu \
     `apt install mesa-vulkan-drivers` provides lavapipe, a software Vulkan adapter";

/// A device of its own and the renderer on it, kept for many frames.
pub struct Offscreen {
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: wgpu::AdapterInfo,
    renderer: SceneRenderer,
    targets: Option<Targets>,
}

impl Offscreen {
    /// Opens an adapter (any, else the software fallback) and a device with WebGL2-level limits
    /// raised to the adapter's texture sizes.
    ///
    /// Backends as `WGPU_BACKEND` says, all of them by default.
    pub fn new() -> Result<Offscreen, String> {
        Offscreen::with_instance(wgpu::InstanceDescriptor::new_without_display_handle_from_env())
    }

    /// Only the given backends (e.g. `wgpu::Backends::GL`, the path WebGL2 takes in a browser).
    pub fn with_backends(backends: wgpu::Backends) -> Result<Offscreen, String> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = backends;
        Offscreen::with_instance(desc)
    }

    fn with_instance(desc: wgpu::InstanceDescriptor) -> Result<Offscreen, String> {
        let instance = wgpu::Instance::new(desc);
        let request = |force_fallback_adapter| {
            pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::HighPerformance,
                force_fallback_adapter,
                compatible_surface: None,
                apply_limit_buckets: false,
            }))
        };
        let adapter = request(false).or_else(|_| request(true)).map_err(|e| format!("{NO_ADAPTER} ({e})"))?;
        let info = adapter.get_info();
        let limits = wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.limits());
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("view3d offscreen"),
            required_features: wgpu::Features::empty(),
            required_limits: limits,
            ..Default::default()
        }))
        .map_err(|e| format!("the adapter {} ({:?}) refused a device: {e}", info.name, info.backend))?;
        let renderer = SceneRenderer::new(&device);
        Ok(Offscreen { device, queue, info, renderer, targets: None })
    }

    /// The adapter in use (name, backend, device type).
    pub fn adapter_info(&self) -> &wgpu::AdapterInfo {
        &self.info
    }

    /// Renders one frame of `width` × `height` pixels and returns its RGBA8 pixels, row by row
    /// from the top, `width * height * 4` bytes (sRGB-encoded, alpha 255).
    pub fn render(&mut self, scene: &Scene, camera: &OrbitCamera, width: u32, height: u32) -> Result<Vec<u8>, String> {
        let max = self.device.limits().max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(format!("image size {width}x{height} is not within 1..={max} on this device"));
        }
        if self.targets.as_ref().is_none_or(|t| (t.width, t.height) != (width, height)) {
            self.targets = Some(Targets::new(&self.device, width, height));
        }
        let Some(targets) = self.targets.as_ref() else {
            return Err("no render targets".into());
        };

        // Rows of a texture-to-buffer copy are padded to COPY_BYTES_PER_ROW_ALIGNMENT (256).
        let row = width as usize * 4;
        let padded =
            row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT as usize) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT as usize;
        let readback = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("view3d readback"),
            size: (padded * height as usize) as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });

        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let mut encoder =
            self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("view3d offscreen") });
        self.renderer.encode(&self.queue, &mut encoder, targets, scene, camera);
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &targets.resolved,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded as u32),
                    rows_per_image: Some(height),
                },
            },
            wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
        );
        self.queue.submit(Some(encoder.finish()));
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(format!("wgpu validation error: {e}"));
        }

        let slice = readback.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            // The receiver waits below; if it is gone there is no one to tell.
            let _ = tx.send(r);
        });
        self.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| format!("waiting for the GPU: {e}"))?;
        rx.recv()
            .map_err(|e| format!("read-back never finished: {e}"))?
            .map_err(|e| format!("mapping the read-back buffer: {e}"))?;
        let mut out = Vec::with_capacity(row * height as usize);
        {
            let data = slice.get_mapped_range().map_err(|e| format!("reading the read-back buffer: {e}"))?;
            for y in 0..height as usize {
                out.extend_from_slice(&data[y * padded..y * padded + row]);
            }
        }
        readback.unmap();
        Ok(out)
    }
}

/// One frame on a device of its own (see [`Offscreen`] to render many): `width * height * 4`
/// bytes of RGBA8, top row first. The error names the cause; with no adapter at all it says so
/// and how to get a software one.
pub fn render_offscreen(scene: &Scene, camera: &OrbitCamera, width: u32, height: u32) -> Result<Vec<u8>, String> {
    Offscreen::new()?.render(scene, camera, width, height)
}

/// The adapters the given backends offer (empty for `Backends::all()`: no GPU driver and no
/// software rasteriser).
pub fn available_adapters(backends: wgpu::Backends) -> Vec<wgpu::AdapterInfo> {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
    desc.backends = backends;
    let instance = wgpu::Instance::new(desc);
    pollster::block_on(instance.enumerate_adapters(backends)).iter().map(|a| a.get_info()).collect()
}
