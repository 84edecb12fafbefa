//! Copying textures back to the CPU (for image output and tests; never on a frame's hot path).

use crate::Result;

/// Reads mip 0 of a 2D or 3D texture into tightly packed rows (all depth slices, in order).
pub fn read_texture_bytes(device: &wgpu::Device, queue: &wgpu::Queue, texture: &wgpu::Texture) -> Result<Vec<u8>> {
    let depth =
        if texture.dimension() == wgpu::TextureDimension::D3 { texture.size().depth_or_array_layers } else { 1 };
    read_texture_slices(device, queue, texture, 0..depth)
}

/// Reads depth slices `slices` of mip 0 of a texture into tightly packed rows.
pub fn read_texture_slices(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
    slices: std::ops::Range<u32>,
) -> Result<Vec<u8>> {
    let size = texture.size();
    let depth = slices.end - slices.start;
    let texel = texture.format().block_copy_size(None).expect("readback of colour formats only");
    let row = size.width * texel;
    let padded_row = row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let bytes = u64::from(padded_row) * u64::from(size.height) * u64::from(depth);
    let most = device.limits().max_buffer_size;
    if bytes > most {
        return Err(crate::Error::InvalidParam {
            name: "readback size".into(),
            value: format!("{}x{}x{depth} texels of {:?} ({bytes} bytes)", size.width, size.height, texture.format()),
            allowed: format!("at most {most} bytes (the device's max_buffer_size): a smaller image"),
        });
    }
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("cumulus.readback"),
        size: bytes,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder =
        device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("cumulus.readback") });
    encoder.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            origin: wgpu::Origin3d { x: 0, y: 0, z: slices.start },
            ..texture.as_image_copy()
        },
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded_row),
                rows_per_image: Some(size.height),
            },
        },
        wgpu::Extent3d { width: size.width, height: size.height, depth_or_array_layers: depth },
    );
    queue.submit([encoder.finish()]);
    let data = map_blocking(device, &buffer)?;
    let mut out = Vec::with_capacity((row * size.height * depth) as usize);
    for chunk in data.chunks(padded_row as usize) {
        out.extend_from_slice(&chunk[..row as usize]);
    }
    Ok(out)
}

/// Maps a `MAP_READ` buffer and copies its contents out, waiting for the GPU.
pub fn map_blocking(device: &wgpu::Device, buffer: &wgpu::Buffer) -> Result<Vec<u8>> {
    let slice = buffer.slice(..);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        // The receiver lives until recv below returns.
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| crate::Error::Gpu { context: "readback".into(), message: e.to_string() })?;
    rx.recv().map_err(|e| crate::Error::Gpu { context: "readback".into(), message: e.to_string() })??;
    let bytes = slice
        .get_mapped_range()
        .map_err(|e| crate::Error::Gpu { context: "readback".into(), message: e.to_string() })?
        .to_vec();
    buffer.unmap();
    Ok(bytes)
}

/// Reads an `Rgba32Float` texture as RGBA texels.
pub fn read_texture_rgba32f(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
) -> Result<Vec<[f32; 4]>> {
    let bytes = read_texture_bytes(device, queue, texture)?;
    Ok(bytemuck::pod_collect_to_vec(&bytes))
}

/// Reads an `Rgba16Float` texture as RGBA texels, widened to f32.
pub fn read_texture_rgba16f(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
) -> Result<Vec<[f32; 4]>> {
    Ok(rgba16f_texels(&read_texture_bytes(device, queue, texture)?))
}

/// `Rgba16Float` texel bytes widened to f32.
pub fn rgba16f_texels(bytes: &[u8]) -> Vec<[f32; 4]> {
    let halves: Vec<u16> = bytemuck::pod_collect_to_vec(bytes);
    halves.chunks_exact(4).map(|t| [0, 1, 2, 3].map(|i| half::f16::from_bits(t[i]).to_f32())).collect()
}

/// Copies `size` bytes of `buffer` from `offset` (a `COPY_SRC` buffer) and reads them back.
pub fn read_buffer(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    buffer: &wgpu::Buffer,
    offset: u64,
    size: u64,
) -> Result<Vec<u8>> {
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("cumulus.readback.buffer"),
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    encoder.copy_buffer_to_buffer(buffer, offset, &staging, 0, size);
    queue.submit([encoder.finish()]);
    map_blocking(device, &staging)
}
