use crate::error::Error;

/// A texture's copy on its way back to the CPU: made by [`Readback::start`], mapped by the
/// caller (blocking in [`read_texture_rgba8`]; awaited on the web, where a device cannot
/// block), then unpacked by [`Readback::finish`].
#[derive(Debug)]
pub struct Readback {
    buffer: wgpu::Buffer,
    row: u32,
    padded: u32,
    height: u32,
}

impl Readback {
    /// Records and submits the copy of `texture` (a single-layer 2D texture of an 8-bit
    /// four-channel format, with `TextureUsages::COPY_SRC`) into a mappable buffer, rows
    /// padded to wgpu's copy alignment.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if the format is not 4 bytes per texel.
    pub fn start(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        texture: &wgpu::Texture,
    ) -> Result<Self, Error> {
        use wgpu::TextureFormat as F;
        let eight_bit = matches!(
            texture.format(),
            F::Rgba8Unorm | F::Rgba8UnormSrgb | F::Bgra8Unorm | F::Bgra8UnormSrgb
        );
        if !eight_bit || texture.depth_or_array_layers() != 1 {
            return Err(Error::InvalidParameter {
                name: "texture",
                value: texture.depth_or_array_layers() as f64,
                expected: "a single-layer Rgba8 or Bgra8 2D texture",
            });
        }
        let (width, height) = (texture.width(), texture.height());
        let row = width * 4;
        let padded =
            row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("sph2d readback"),
            size: padded as u64 * height as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("sph2d readback"),
        });
        encoder.copy_texture_to_buffer(
            texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded),
                    rows_per_image: Some(height),
                },
            },
            texture.size(),
        );
        queue.submit([encoder.finish()]);
        Ok(Self {
            buffer,
            row,
            padded,
            height,
        })
    }

    /// The buffer to map for reading (`buffer().slice(..).map_async(MapMode::Read, …)`).
    pub fn buffer(&self) -> &wgpu::Buffer {
        &self.buffer
    }

    /// The pixels, once the buffer is mapped: `width × height × 4` bytes, rows top to
    /// bottom, without the padding. Unmaps the buffer.
    ///
    /// # Errors
    /// [`Error::Gpu`] if the buffer is not mapped.
    pub fn finish(self) -> Result<Vec<u8>, Error> {
        let data = self
            .buffer
            .slice(..)
            .get_mapped_range()
            .map_err(|e| Error::Gpu(e.to_string()))?;
        let mut out = Vec::with_capacity((self.row * self.height) as usize);
        for y in 0..self.height as usize {
            let start = y * self.padded as usize;
            out.extend_from_slice(&data[start..start + self.row as usize]);
        }
        drop(data);
        self.buffer.unmap();
        Ok(out)
    }
}

/// Copies a 2D texture of an 8-bit four-channel format (`Rgba8Unorm`, `Rgba8UnormSrgb`,
/// `Bgra8*`) back to the CPU: `width × height × 4` bytes, rows top to bottom, channels in
/// the texture's own order. Blocks until the GPU is done. For tests and screenshots, not
/// for every frame. The texture needs `TextureUsages::COPY_SRC`.
///
/// # Errors
/// [`Error::InvalidParameter`] if the format is not 4 bytes per texel; [`Error::Gpu`] if
/// the device is lost or the map fails.
pub fn read_texture_rgba8(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
) -> Result<Vec<u8>, Error> {
    let readback = Readback::start(device, queue, texture)?;
    let (tx, rx) = std::sync::mpsc::channel();
    readback
        .buffer()
        .slice(..)
        .map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| Error::Gpu(e.to_string()))?;
    rx.recv()
        .map_err(|e| Error::Gpu(e.to_string()))?
        .map_err(|e| Error::Gpu(e.to_string()))?;
    readback.finish()
}
