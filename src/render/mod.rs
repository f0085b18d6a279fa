//! Metaball liquid renderer on wgpu (feature `render`), the thesis's sprite-and-threshold
//! method as an embeddable two-pass renderer.
//!
//! 1. **Splat** (`shaders/splat.wgsl`): every particle is an instanced quad adding the bump
//!    `w(s) = (1 − s²)³` (`s` = distance / [`RenderConfig::radius`]) into an offscreen
//!    `R16Float` field with additive blending, optionally at a lower resolution. With a
//!    colour mode a second `Rgba16Float` target accumulates `w·colour`.
//! 2. **Composite** (`shaders/composite.wgsl`): a full-screen triangle thresholds the field
//!    at [`RenderConfig::threshold`], antialiases the edge over the field's screen-space
//!    derivative, blends an optional rim, and writes premultiplied colour into the
//!    caller's target.
//!
//! The renderer is a guest in the game's wgpu setup: it takes the caller's device, queue,
//! encoder and target view. It stays within WebGL2 / GLES 3.0 limits
//! (`Limits::downlevel_webgl2_defaults()`, no optional features, no independent blending):
//! particle data goes through instance vertex buffers, never storage buffers. The one
//! thing it needs beyond core GLES 3.0 is rendering and blending into half-float targets
//! (`EXT_color_buffer_half_float` or `EXT_color_buffer_float`, present on nearly every
//! GLES 3 device and WebGL2 browser); [`FluidRenderer::check_support`] tells before you
//! create one, and [`FluidRenderer::new`] returns an error instead of panicking without it. Buffers grow by doubling and are
//! reused, so the upload is 8 bytes per particle (12 with colours) and nothing else grows
//! with the scene.
//!
//! Feature `debug-render` adds the demo's overlays, drawn over the same target with the same
//! [`Camera2d`]: `ShapeRenderer` (filled polygons, circles and lines for rigid bodies and
//! debug geometry) and `TextOverlay` (a bitmap-font text overlay).
//!
//! ```no_run
//! # fn frame(device: &wgpu::Device, queue: &wgpu::Queue, view: &wgpu::TextureView,
//! #          world: &sph2d::FluidWorld) -> Result<(), sph2d::Error> {
//! use sph2d::render::{Camera2d, FluidRenderer, RenderConfig};
//! use sph2d::glam::Vec2;
//!
//! let format = wgpu::TextureFormat::Rgba8UnormSrgb;
//! let mut renderer = FluidRenderer::new(device, queue, format, RenderConfig::default())?;
//! renderer.resize(1280, 720);
//! let camera = Camera2d::fit(Vec2::ZERO, Vec2::new(2.0, 1.0), 1280.0 / 720.0, 0.05)?;
//! renderer.prepare(queue, world.particles(), &camera)?;
//! let mut encoder = device.create_command_encoder(&Default::default());
//! renderer.render(&mut encoder, view);
//! queue.submit([encoder.finish()]);
//! # Ok(()) }
//! ```
//!
//! # References
//! - J. F. Blinn. *A Generalization of Algebraic Surface Drawing*. ACM TOG 1982 (metaballs).
//! - The 2017 thesis this crate follows: particles as sprites into a texture, thresholded
//!   by a shader.

mod camera;
mod capture;
mod config;
#[cfg(feature = "debug-render")]
mod font;
mod gpu;
#[cfg(feature = "debug-render")]
mod shapes;
#[cfg(feature = "debug-render")]
mod text;
pub mod uniforms;

pub use camera::Camera2d;
pub use capture::{read_texture_rgba8, Readback};
pub use config::{ColorMode, RenderConfig};
pub use gpu::create_target;
#[cfg(feature = "debug-render")]
pub use shapes::{ShapeRenderer, ShapeUniforms, SHAPES_WGSL};
#[cfg(feature = "debug-render")]
pub use text::{TextOverlay, TextUniforms, TEXT_WGSL};
/// Re-export of the wgpu version the renderer is built on.
pub use wgpu;

use std::future::Future;

use glam::Vec2;

use crate::error::Error;
use crate::particles::Particles;
use gpu::{instance_buffer, over, pipeline, uniform_buffer, uniform_entry};
use uniforms::{CompositeUniforms, SplatUniforms};

/// WGSL source of the splat pass.
pub const SPLAT_WGSL: &str = include_str!("../../shaders/splat.wgsl");
/// WGSL source of the composite pass.
pub const COMPOSITE_WGSL: &str = include_str!("../../shaders/composite.wgsl");

/// Format of the scalar field.
pub const FIELD_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R16Float;
/// Format of the colour accumulation target (colour modes only).
pub const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// Largest target side accepted by [`FluidRenderer::resize`] (WebGL2's guaranteed 2D
/// texture size); larger sizes are clamped to it.
pub const MAX_TARGET_SIZE: u32 = 2048;

/// Bytes per particle of the position stream.
const POSITION_BYTES: usize = 8;
/// Bytes per particle of the colour stream.
const COLOR_BYTES: usize = 4;

struct Targets {
    size: (u32, u32),
    /// Whether the colour target has the field's size (colour modes) or is a 1×1 stand-in.
    full_color: bool,
    field_view: wgpu::TextureView,
    color_view: wgpu::TextureView,
    composite: wgpu::BindGroup,
}

/// The metaball liquid renderer. See the [module docs](self).
pub struct FluidRenderer {
    device: wgpu::Device,
    config: RenderConfig,
    target_size: (u32, u32),
    targets: Option<Targets>,
    splat_uniforms: wgpu::Buffer,
    composite_uniforms: wgpu::Buffer,
    splat_bind_group: wgpu::BindGroup,
    composite_layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    field_pipeline: wgpu::RenderPipeline,
    color_pipeline: wgpu::RenderPipeline,
    composite_pipeline: wgpu::RenderPipeline,
    positions: wgpu::Buffer,
    colors: wgpu::Buffer,
    capacity: usize,
    instances: u32,
    colored: bool,
    staging_pos: Vec<[f32; 2]>,
    staging_color: Vec<[u8; 4]>,
    uploaded: usize,
}

impl std::fmt::Debug for FluidRenderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FluidRenderer")
            .field("config", &self.config)
            .field("target_size", &self.target_size)
            .field("instances", &self.instances)
            .field("capacity", &self.capacity)
            .finish_non_exhaustive()
    }
}

fn additive() -> wgpu::BlendState {
    let one = wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::One,
        dst_factor: wgpu::BlendFactor::One,
        operation: wgpu::BlendOperation::Add,
    };
    wgpu::BlendState {
        color: one,
        alpha: one,
    }
}

impl FluidRenderer {
    /// Whether `adapter` can run the renderer: the field formats ([`FIELD_FORMAT`],
    /// [`COLOR_FORMAT`]) must be renderable, blendable and filterable.
    ///
    /// # Errors
    /// [`Error::Gpu`] naming the missing capability.
    pub fn check_support(adapter: &wgpu::Adapter) -> Result<(), Error> {
        for format in [FIELD_FORMAT, COLOR_FORMAT] {
            let f = adapter.get_texture_format_features(format);
            let usages =
                wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING;
            let flags = wgpu::TextureFormatFeatureFlags::BLENDABLE
                | wgpu::TextureFormatFeatureFlags::FILTERABLE;
            if !f.allowed_usages.contains(usages) || !f.flags.contains(flags) {
                return Err(Error::Gpu(format!(
                    "{format:?} must be renderable, blendable and filterable on this adapter \
                     (GLES: EXT_color_buffer_half_float or EXT_color_buffer_float)"
                )));
            }
        }
        Ok(())
    }

    /// A renderer drawing into targets of `format` on the caller's device. Call
    /// [`resize`](Self::resize) with the target's size before the first frame.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] from [`RenderConfig::validate`]; [`Error::Gpu`] when the
    /// device rejects a pipeline (half-float targets not renderable or blendable, see
    /// [`check_support`](Self::check_support), or `format` not a blendable colour format).
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        format: wgpu::TextureFormat,
        config: RenderConfig,
    ) -> Result<Self, Error> {
        config.validate()?;
        let _ = queue;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let renderer = Self::create(device, format, config);
        match pop_now(scope) {
            Some(e) => Err(Error::Gpu(e.to_string())),
            None => Ok(renderer),
        }
    }

    fn create(device: &wgpu::Device, format: wgpu::TextureFormat, config: RenderConfig) -> Self {
        let splat = SplatPass::new(device);
        let composite = CompositePass::new(device, format);
        Self {
            device: device.clone(),
            config,
            target_size: (0, 0),
            targets: None,
            splat_uniforms: splat.uniforms,
            composite_uniforms: composite.uniforms,
            splat_bind_group: splat.bind_group,
            composite_layout: composite.layout,
            sampler: composite.sampler,
            field_pipeline: splat.field_pipeline,
            color_pipeline: splat.color_pipeline,
            composite_pipeline: composite.pipeline,
            positions: instance_buffer(device, "sph2d positions", 0),
            colors: instance_buffer(device, "sph2d colours", 0),
            capacity: 0,
            instances: 0,
            colored: false,
            staging_pos: Vec::new(),
            staging_color: Vec::new(),
            uploaded: 0,
        }
    }

    /// The settings.
    pub fn config(&self) -> &RenderConfig {
        &self.config
    }

    /// Replaces the settings. They reach the GPU with the next [`prepare`](Self::prepare)
    /// (the field is reallocated at the next [`render`](Self::render) if its resolution or
    /// the colour mode needs it).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] from [`RenderConfig::validate`]; the old settings stay.
    pub fn set_config(&mut self, config: RenderConfig) -> Result<(), Error> {
        config.validate()?;
        let rescale = config.resolution_scale != self.config.resolution_scale;
        self.config = config;
        if rescale {
            self.targets = None;
        }
        Ok(())
    }

    /// Sets the size in pixels of the target [`render`](Self::render) draws into. A zero
    /// size (a minimised window) is accepted: frames are skipped until a real size arrives.
    /// Sides above [`MAX_TARGET_SIZE`] are clamped.
    pub fn resize(&mut self, width: u32, height: u32) {
        let size = (width.min(MAX_TARGET_SIZE), height.min(MAX_TARGET_SIZE));
        if size != self.target_size {
            self.target_size = size;
            self.targets = None;
        }
    }

    /// The field's size in pixels for the current target size and resolution scale.
    pub fn field_size(&self) -> (u32, u32) {
        let s = self.config.resolution_scale;
        let side = |v: u32| ((v as f32 * s).round() as u32).max(1);
        (side(self.target_size.0), side(self.target_size.1))
    }

    /// Particles drawn by the next [`render`](Self::render) (finite positions only).
    pub fn instance_count(&self) -> u32 {
        self.instances
    }

    /// Bytes the last `prepare` wrote to the GPU (instances and uniforms).
    pub fn uploaded_bytes(&self) -> usize {
        self.uploaded
    }

    /// Uploads the particles and the camera for the next [`render`](Self::render). Colours
    /// come from the [`ColorMode`]: [`ColorMode::Speed`] reads the velocities;
    /// [`ColorMode::PerParticle`] needs [`prepare_colored`](Self::prepare_colored) and
    /// falls back to the fill colour here. Particles with a non-finite position are not
    /// drawn.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] from [`Camera2d::validate`].
    pub fn prepare(
        &mut self,
        queue: &wgpu::Queue,
        particles: &Particles,
        camera: &Camera2d,
    ) -> Result<(), Error> {
        match self.config.color_mode {
            ColorMode::Speed {
                slow,
                fast,
                max_speed,
            } => {
                let inv = 1.0 / max_speed;
                let (slow, fast) = (glam::Vec4::from(slow), glam::Vec4::from(fast));
                self.stage(particles.positions(), |i| {
                    let v = particles.velocities()[i];
                    let t = if v.is_finite() {
                        (v.length() * inv).min(1.0)
                    } else {
                        1.0
                    };
                    Some(to_unorm(slow.lerp(fast, t)))
                });
            }
            _ => self.stage(particles.positions(), |_| None),
        }
        self.upload(queue, camera)
    }

    /// Like [`prepare`](Self::prepare), with one linear RGBA colour per position (used in
    /// [`ColorMode::PerParticle`]; other modes ignore the colours).
    ///
    /// # Errors
    /// [`Error::LengthMismatch`] when the slices differ in length;
    /// [`Error::InvalidParameter`] from [`Camera2d::validate`].
    pub fn prepare_colored(
        &mut self,
        queue: &wgpu::Queue,
        positions: &[Vec2],
        colors: &[[u8; 4]],
        camera: &Camera2d,
    ) -> Result<(), Error> {
        if colors.len() != positions.len() {
            return Err(Error::LengthMismatch {
                name: "colors",
                expected: positions.len(),
                actual: colors.len(),
            });
        }
        if self.config.color_mode == ColorMode::PerParticle {
            self.stage(positions, |i| Some(colors[i]));
        } else {
            self.stage(positions, |_| None);
        }
        self.upload(queue, camera)
    }

    /// Copies finite positions (and their colours, when `color` gives them) to staging.
    fn stage(&mut self, positions: &[Vec2], color: impl Fn(usize) -> Option<[u8; 4]>) {
        self.staging_pos.clear();
        self.staging_color.clear();
        let mut colored = true;
        for (i, p) in positions.iter().enumerate() {
            if !p.is_finite() {
                continue;
            }
            self.staging_pos.push([p.x, p.y]);
            match color(i) {
                Some(c) => self.staging_color.push(c),
                None => colored = false,
            }
        }
        self.colored = colored && !self.staging_pos.is_empty();
        if !self.colored {
            self.staging_color.clear();
        }
    }

    fn upload(&mut self, queue: &wgpu::Queue, camera: &Camera2d) -> Result<(), Error> {
        camera.validate()?;
        let n = self.staging_pos.len();
        if n > self.capacity {
            let capacity = n.next_power_of_two();
            self.positions =
                instance_buffer(&self.device, "sph2d positions", capacity * POSITION_BYTES);
            self.colors = instance_buffer(&self.device, "sph2d colours", capacity * COLOR_BYTES);
            self.capacity = capacity;
        }
        let mut bytes = 0;
        if n > 0 {
            let data: &[u8] = bytemuck::cast_slice(&self.staging_pos);
            queue.write_buffer(&self.positions, 0, data);
            bytes += data.len();
            if self.colored {
                let data: &[u8] = bytemuck::cast_slice(&self.staging_color);
                queue.write_buffer(&self.colors, 0, data);
                bytes += data.len();
            }
        }
        self.instances = n as u32;
        let scale = camera.scale();
        let splat = SplatUniforms {
            center: camera.center.into(),
            scale: scale.into(),
            radius: self.config.radius,
            pad: [0.0; 3],
        };
        let composite = CompositeUniforms {
            fill: self.config.fill,
            rim: self.config.rim,
            threshold: self.config.threshold,
            rim_width: self.config.rim_width,
            mode: self.colored as u32,
            pad: 0.0,
        };
        queue.write_buffer(&self.splat_uniforms, 0, bytemuck::bytes_of(&splat));
        queue.write_buffer(&self.composite_uniforms, 0, bytemuck::bytes_of(&composite));
        bytes += std::mem::size_of::<SplatUniforms>() + std::mem::size_of::<CompositeUniforms>();
        self.uploaded = bytes;
        Ok(())
    }

    fn ensure_targets(&mut self) {
        let size = self.field_size();
        let full_color = self.config.color_mode != ColorMode::Fill;
        if self
            .targets
            .as_ref()
            .is_some_and(|t| t.size == size && t.full_color == full_color)
        {
            return;
        }
        let usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING;
        let texture = |label, format, size| {
            create_target(&self.device, label, size, format, usage).create_view(&Default::default())
        };
        let field_view = texture("sph2d field", FIELD_FORMAT, size);
        let color_size = if full_color { size } else { (1, 1) };
        let color_view = texture("sph2d colour field", COLOR_FORMAT, color_size);
        let composite = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sph2d composite"),
            layout: &self.composite_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.composite_uniforms.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&field_view),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(&color_view),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: wgpu::BindingResource::Sampler(&self.sampler),
                },
            ],
        });
        self.targets = Some(Targets {
            size,
            full_color,
            field_view,
            color_view,
            composite,
        });
    }

    /// Records both passes into `encoder`: the splat into the renderer's field, then the
    /// composite into `target`, which must have the format given to [`new`](Self::new) and
    /// the size given to [`resize`](Self::resize). Does nothing while the size is zero.
    pub fn render(&mut self, encoder: &mut wgpu::CommandEncoder, target: &wgpu::TextureView) {
        if self.target_size.0 == 0 || self.target_size.1 == 0 {
            return;
        }
        self.ensure_targets();
        let Some(targets) = self.targets.as_ref() else {
            return;
        };
        let clear = wgpu::Operations {
            load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
            store: wgpu::StoreOp::Store,
        };
        let attachment = |view| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: clear,
            })
        };
        {
            let both = [
                attachment(&targets.field_view),
                attachment(&targets.color_view),
            ];
            let color_attachments = if self.colored { &both[..] } else { &both[..1] };
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("sph2d splat"),
                color_attachments,
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            if self.instances > 0 {
                pass.set_bind_group(0, &self.splat_bind_group, &[]);
                pass.set_vertex_buffer(0, self.positions.slice(..));
                if self.colored {
                    pass.set_pipeline(&self.color_pipeline);
                    pass.set_vertex_buffer(1, self.colors.slice(..));
                } else {
                    pass.set_pipeline(&self.field_pipeline);
                }
                pass.draw(0..6, 0..self.instances);
            }
        }
        let load = match self.config.clear {
            Some([r, g, b, a]) => wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a }),
            None => wgpu::LoadOp::Load,
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("sph2d composite"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load,
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.composite_pipeline);
        pass.set_bind_group(0, &targets.composite, &[]);
        pass.draw(0..3, 0..1);
    }
}

/// Resolves an error scope's future without an executor: wgpu-core backends resolve it
/// immediately; where it is still pending (the browser's WebGPU), no error is reported.
fn pop_now(scope: wgpu::ErrorScopeGuard) -> Option<wgpu::Error> {
    let mut future = std::pin::pin!(scope.pop());
    let mut cx = std::task::Context::from_waker(std::task::Waker::noop());
    match future.as_mut().poll(&mut cx) {
        std::task::Poll::Ready(e) => e,
        std::task::Poll::Pending => None,
    }
}

fn to_unorm(c: glam::Vec4) -> [u8; 4] {
    let c = (c.clamp(glam::Vec4::ZERO, glam::Vec4::ONE) * 255.0).round();
    [c.x as u8, c.y as u8, c.z as u8, c.w as u8]
}

/// The splat pass's GPU objects: particles drawn as instanced quads into the field (and,
/// with colours, the colour target), additively.
struct SplatPass {
    uniforms: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    field_pipeline: wgpu::RenderPipeline,
    color_pipeline: wgpu::RenderPipeline,
}

impl SplatPass {
    fn new(device: &wgpu::Device) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("sph2d splat"),
            source: wgpu::ShaderSource::Wgsl(SPLAT_WGSL.into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sph2d splat"),
            entries: &[uniform_entry(0, wgpu::ShaderStages::VERTEX)],
        });
        let uniforms = uniform_buffer(
            device,
            "sph2d splat uniforms",
            bytemuck::bytes_of(&SplatUniforms::default()),
        );
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sph2d splat"),
            layout: &layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniforms.as_entire_binding(),
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("sph2d splat"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let position_layout = wgpu::VertexBufferLayout {
            array_stride: POSITION_BYTES as u64,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &wgpu::vertex_attr_array![0 => Float32x2],
        };
        let color_layout = wgpu::VertexBufferLayout {
            array_stride: COLOR_BYTES as u64,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &wgpu::vertex_attr_array![1 => Unorm8x4],
        };
        let field_target = Some(wgpu::ColorTargetState {
            format: FIELD_FORMAT,
            blend: Some(additive()),
            // ALL, not RED: targets with different write masks need independent blending,
            // which WebGL2 and GLES < 3.2 lack. R16Float ignores the other channels anyway.
            write_mask: wgpu::ColorWrites::ALL,
        });
        let color_target = Some(wgpu::ColorTargetState {
            format: COLOR_FORMAT,
            blend: Some(additive()),
            write_mask: wgpu::ColorWrites::ALL,
        });
        let field_pipeline = pipeline(
            device,
            "sph2d splat field",
            &pipeline_layout,
            &module,
            ("vs_field", "fs_field"),
            &[Some(position_layout.clone())],
            std::slice::from_ref(&field_target),
        );
        let color_pipeline = pipeline(
            device,
            "sph2d splat colour",
            &pipeline_layout,
            &module,
            ("vs_color", "fs_color"),
            &[Some(position_layout), Some(color_layout)],
            &[field_target.clone(), color_target],
        );
        Self {
            uniforms,
            bind_group,
            field_pipeline,
            color_pipeline,
        }
    }
}

/// The composite pass's GPU objects: a full-screen triangle that thresholds the field
/// into the caller's `format`. Its bind group is made with the targets, which change with
/// the size.
struct CompositePass {
    uniforms: wgpu::Buffer,
    layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    pipeline: wgpu::RenderPipeline,
}

impl CompositePass {
    fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("sph2d composite"),
            source: wgpu::ShaderSource::Wgsl(COMPOSITE_WGSL.into()),
        });
        let texture_entry = |binding| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable: true },
                view_dimension: wgpu::TextureViewDimension::D2,
                multisampled: false,
            },
            count: None,
        };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sph2d composite"),
            entries: &[
                uniform_entry(0, wgpu::ShaderStages::FRAGMENT),
                texture_entry(1),
                texture_entry(2),
                wgpu::BindGroupLayoutEntry {
                    binding: 3,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let uniforms = uniform_buffer(
            device,
            "sph2d composite uniforms",
            bytemuck::bytes_of(&CompositeUniforms::default()),
        );
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("sph2d composite"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = pipeline(
            device,
            "sph2d composite",
            &pipeline_layout,
            &module,
            ("vs_main", "fs_main"),
            &[],
            &[over(format)],
        );
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("sph2d field"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        Self {
            uniforms,
            layout,
            sampler,
            pipeline,
        }
    }
}
