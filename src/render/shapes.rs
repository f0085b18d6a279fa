//! [`ShapeRenderer`]: filled polygons, circles and lines in world space, to draw the rigid
//! bodies the liquid collides with.

use bytemuck::{Pod, Zeroable};
use glam::Vec2;

use super::camera::Camera2d;
use super::gpu::{instance_buffer, OverlayPipeline};
use crate::error::Error;

/// WGSL source of the shape renderer.
pub const SHAPES_WGSL: &str = include_str!("../../shaders/shapes.wgsl");

/// Segments of a full circle.
const CIRCLE_SEGMENTS: usize = 32;

/// `ShapeUniforms` in `shaders/shapes.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Pod, Zeroable)]
pub struct ShapeUniforms {
    /// World point at the centre of the view. Unit: world units.
    pub center: [f32; 2],
    /// World-to-clip scale per axis ([`Camera2d::scale`]).
    pub scale: [f32; 2],
}

/// One vertex: world position and premultiplied linear RGBA.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Pod, Zeroable)]
struct ShapeVertex {
    pos: [f32; 2],
    color: [f32; 4],
}

/// Draws filled shapes given in world coordinates over the caller's target, with the same
/// [`Camera2d`] as the liquid: for the bodies of a rigid-body engine, level geometry,
/// debug lines. Same guest rules as [`FluidRenderer`](super::FluidRenderer): the caller's
/// device, encoder and view; one vertex buffer (grown by doubling, then reused), WebGL2
/// limits.
///
/// Per frame: [`clear`](Self::clear), add shapes, [`prepare`](Self::prepare),
/// [`render`](Self::render). Colours are linear RGBA, not premultiplied; alpha blends the
/// shape over what is already drawn.
pub struct ShapeRenderer {
    device: wgpu::Device,
    gpu: OverlayPipeline,
    vertices: wgpu::Buffer,
    capacity: usize,
    count: u32,
    staging: Vec<ShapeVertex>,
}

impl std::fmt::Debug for ShapeRenderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ShapeRenderer")
            .field("vertices", &self.staging.len())
            .finish_non_exhaustive()
    }
}

impl ShapeRenderer {
    /// A renderer drawing into targets of `format`.
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Self {
        let gpu = OverlayPipeline::new(
            device,
            "sph2d shapes",
            SHAPES_WGSL,
            bytemuck::bytes_of(&ShapeUniforms::default()),
            wgpu::ShaderStages::VERTEX,
            wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<ShapeVertex>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![0 => Float32x2, 1 => Float32x4],
            },
            format,
        );
        Self {
            device: device.clone(),
            gpu,
            vertices: instance_buffer(device, "sph2d shape vertices", 0),
            capacity: 0,
            count: 0,
            staging: Vec::new(),
        }
    }

    /// Removes every shape.
    pub fn clear(&mut self) {
        self.staging.clear();
    }

    /// Number of triangles queued.
    pub fn triangle_count(&self) -> usize {
        self.staging.len() / 3
    }

    fn vertex(&mut self, p: Vec2, color: [f32; 4]) {
        let a = color[3].clamp(0.0, 1.0);
        let c = [color[0] * a, color[1] * a, color[2] * a, a];
        self.staging.push(ShapeVertex {
            pos: p.to_array(),
            color: c,
        });
    }

    /// A filled convex polygon (a triangle fan from its first point). Polygons with fewer
    /// than three points or a non-finite point are skipped.
    pub fn polygon(&mut self, points: &[Vec2], color: [f32; 4]) {
        if points.len() < 3 || !points.iter().all(|p| p.is_finite()) {
            return;
        }
        for k in 1..points.len() - 1 {
            self.vertex(points[0], color);
            self.vertex(points[k], color);
            self.vertex(points[k + 1], color);
        }
    }

    /// A filled circle. Skipped unless the centre is finite and the radius finite and > 0.
    pub fn circle(&mut self, center: Vec2, radius: f32, color: [f32; 4]) {
        if !(center.is_finite() && radius.is_finite() && radius > 0.0) {
            return;
        }
        let mut ring = [Vec2::ZERO; CIRCLE_SEGMENTS];
        for (k, p) in ring.iter_mut().enumerate() {
            let t = k as f32 / CIRCLE_SEGMENTS as f32 * std::f32::consts::TAU;
            *p = center + radius * Vec2::new(t.cos(), t.sin());
        }
        self.polygon(&ring, color);
    }

    /// A line from `a` to `b`, `width` world units wide. Skipped for non-finite input, a
    /// zero-length line or a width ≤ 0.
    pub fn line(&mut self, a: Vec2, b: Vec2, width: f32, color: [f32; 4]) {
        let Some(dir) = (b - a).try_normalize() else {
            return;
        };
        if !(a.is_finite() && b.is_finite() && width.is_finite() && width > 0.0) {
            return;
        }
        let n = dir.perp() * (0.5 * width);
        self.polygon(&[a - n, b - n, b + n, a + n], color);
    }

    /// Uploads the shapes and the camera for the next [`render`](Self::render).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] from [`Camera2d::validate`].
    pub fn prepare(&mut self, queue: &wgpu::Queue, camera: &Camera2d) -> Result<(), Error> {
        camera.validate()?;
        let n = self.staging.len();
        if n > self.capacity {
            self.capacity = n.next_power_of_two();
            self.vertices = instance_buffer(
                &self.device,
                "sph2d shape vertices",
                self.capacity * std::mem::size_of::<ShapeVertex>(),
            );
        }
        if n > 0 {
            queue.write_buffer(&self.vertices, 0, bytemuck::cast_slice(&self.staging));
        }
        self.count = n as u32;
        let u = ShapeUniforms {
            center: camera.center.to_array(),
            scale: camera.scale().to_array(),
        };
        queue.write_buffer(&self.gpu.uniforms, 0, bytemuck::bytes_of(&u));
        Ok(())
    }

    /// Draws the shapes over `target` (its content is kept).
    pub fn render(&self, encoder: &mut wgpu::CommandEncoder, target: &wgpu::TextureView) {
        if self.count == 0 {
            return;
        }
        let mut pass = self
            .gpu
            .begin(encoder, target, "sph2d shapes", &self.vertices);
        pass.draw(0..self.count, 0..1);
    }
}
