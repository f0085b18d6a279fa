use bytemuck::{Pod, Zeroable};

use super::font::glyph;
use super::gpu::{instance_buffer, OverlayPipeline};
use crate::error::{check_color, check_range, Error};

/// WGSL source of the text overlay.
pub const TEXT_WGSL: &str = include_str!("../../shaders/text.wgsl");

/// `TextUniforms` in `shaders/text.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Pod, Zeroable)]
pub struct TextUniforms {
    /// Target size in pixels.
    pub target_size: [f32; 2],
    /// Side of one glyph cell in pixels.
    pub cell: f32,
    /// Padding.
    pub pad: f32,
    /// Text colour, linear RGBA.
    pub color: [f32; 4],
}

/// A debug text overlay (FPS, step time, particle count) in a built-in 5×7 bitmap font,
/// drawn over the caller's target. Same guest rules as
/// [`FluidRenderer`](super::FluidRenderer): the caller's device, encoder and view, WebGL2
/// limits, instance vertex buffers.
pub struct TextOverlay {
    device: wgpu::Device,
    gpu: OverlayPipeline,
    cells: wgpu::Buffer,
    capacity: usize,
    count: u32,
    staging: Vec<[f32; 2]>,
}

impl std::fmt::Debug for TextOverlay {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TextOverlay")
            .field("cells", &self.count)
            .finish_non_exhaustive()
    }
}

impl TextOverlay {
    /// An overlay drawing into targets of `format`.
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Self {
        let gpu = OverlayPipeline::new(
            device,
            "sph2d text",
            TEXT_WGSL,
            bytemuck::bytes_of(&TextUniforms::default()),
            wgpu::ShaderStages::VERTEX_FRAGMENT,
            wgpu::VertexBufferLayout {
                array_stride: 8,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &wgpu::vertex_attr_array![0 => Float32x2],
            },
            format,
        );
        Self {
            device: device.clone(),
            gpu,
            cells: instance_buffer(device, "sph2d text cells", 0),
            capacity: 0,
            count: 0,
            staging: Vec::new(),
        }
    }

    /// Sets the text for the next [`render`](Self::render): `lines` top to bottom from
    /// pixel `origin` (top-left, y down) of a target `target_size` pixels large, each glyph
    /// cell `cell` pixels square (a glyph advances 6 cells; lines are 9 cells apart).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a cell size outside (0, 256] or a colour component
    /// outside [0, 1].
    pub fn set_text(
        &mut self,
        queue: &wgpu::Queue,
        lines: &[&str],
        origin: [f32; 2],
        cell: f32,
        color: [f32; 4],
        target_size: (u32, u32),
    ) -> Result<(), Error> {
        self.set_blocks(queue, &[(origin, lines)], cell, color, target_size)
    }

    /// Like [`set_text`](Self::set_text) with several blocks of lines, each from its own
    /// top-left pixel origin (labels on buttons, a HUD and a footer in one draw).
    ///
    /// # Errors
    /// As [`set_text`](Self::set_text).
    pub fn set_blocks(
        &mut self,
        queue: &wgpu::Queue,
        blocks: &[([f32; 2], &[&str])],
        cell: f32,
        color: [f32; 4],
        target_size: (u32, u32),
    ) -> Result<(), Error> {
        check_range(
            "cell",
            cell,
            0.0,
            false,
            256.0,
            "a cell size in (0, 256] pixels",
        )?;
        check_color("color", color)?;
        self.layout(blocks, cell);
        self.upload(queue, cell, color, target_size);
        Ok(())
    }

    /// Lays out the glyph cells of `blocks` into the staging buffer.
    fn layout(&mut self, blocks: &[([f32; 2], &[&str])], cell: f32) {
        self.staging.clear();
        for (origin, lines) in blocks {
            for (row, line) in lines.iter().enumerate() {
                for (col, ch) in line.chars().enumerate() {
                    let bits = glyph(ch);
                    let x0 = origin[0] + col as f32 * 6.0 * cell;
                    let y0 = origin[1] + row as f32 * 9.0 * cell;
                    for (gy, bits) in bits.iter().enumerate() {
                        for gx in 0..5 {
                            if bits & (0x10 >> gx) != 0 {
                                self.staging
                                    .push([x0 + gx as f32 * cell, y0 + gy as f32 * cell]);
                            }
                        }
                    }
                }
            }
        }
    }

    /// Uploads the staged cells and the uniforms.
    fn upload(&mut self, queue: &wgpu::Queue, cell: f32, color: [f32; 4], target_size: (u32, u32)) {
        let n = self.staging.len();
        if n > self.capacity {
            self.capacity = n.next_power_of_two();
            self.cells = instance_buffer(&self.device, "sph2d text cells", self.capacity * 8);
        }
        if n > 0 {
            queue.write_buffer(&self.cells, 0, bytemuck::cast_slice(&self.staging));
        }
        self.count = n as u32;
        let u = TextUniforms {
            target_size: [target_size.0.max(1) as f32, target_size.1.max(1) as f32],
            cell,
            pad: 0.0,
            color,
        };
        queue.write_buffer(&self.gpu.uniforms, 0, bytemuck::bytes_of(&u));
    }

    /// Draws the text over `target` (its content is kept).
    pub fn render(&self, encoder: &mut wgpu::CommandEncoder, target: &wgpu::TextureView) {
        if self.count == 0 {
            return;
        }
        let mut pass = self.gpu.begin(encoder, target, "sph2d text", &self.cells);
        pass.draw(0..6, 0..self.count);
    }
}
