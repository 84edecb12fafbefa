//! Tile bins: the (tile, depth) keys a view's binning pass emits for each particle, sorted on
//! the GPU, and the per-tile ranges into them. Shared by the light view (light occlusion) and
//! the camera view (the tile rasterizer); the view-specific pass that emits the keys writes
//! into [`TileBins::keys`], [`TileBins::values`] and [`TileBins::key_count`].

use super::sort::{RadixSort, SortBindings};
use crate::Result;
use crate::gpu::{ComputeShader, Timer};

/// Keys, values, counts and ranges of one view's tiles.
pub struct TileBins {
    /// Tiles of the view.
    pub tiles: u32,
    /// Low bits of a key holding the depth; the tile index sits above them.
    pub depth_bits: u32,
    /// Keys and values that fit; more are counted but not written.
    pub capacity: u32,
    pub keys: wgpu::Buffer,
    pub values: wgpu::Buffer,
    /// Keys the emitting pass wanted to write (may exceed `capacity`: then the buffers must grow).
    pub key_count: wgpu::Buffer,
    /// [x, 1, 1, n] workgroups for one thread per written key, and n.
    pub args: wgpu::Buffer,
    /// Per tile (first, end) into the sorted keys.
    pub ranges: wgpu::Buffer,
    /// Capacity and depth-bit shift, read by the passes.
    _uniforms: [wgpu::Buffer; 2],
    sort: RadixSort,
    sort_bindings: SortBindings,
    args_pass: ComputeShader,
    ranges_pass: ComputeShader,
    ties_pass: ComputeShader,
    args_group: wgpu::BindGroup,
    ranges_group: wgpu::BindGroup,
    ties_group: wgpu::BindGroup,
}

/// Most key bits given to depth.
pub const DEPTH_BITS: u32 = 16;
/// Fewest key bits given to depth: 4,096 levels (a level is 24 m over a 100 km light view, whose
/// occlusion walk allows for two of them; 0.2 % of the distance in the camera's logarithmic
/// keys, a fraction of the particles there).
pub const MIN_DEPTH_BITS: u32 = 12;

/// Key bits given to depth beside `tile_bits` of tile index: at least [`MIN_DEPTH_BITS`], and
/// the rest of the last digit pass those need (the sort runs one pass per 4 key bits, whether
/// the last digit has 1 or 4), up to [`DEPTH_BITS`]. The light view's 65,536 tiles take 12
/// (seven digit passes, not eight); the camera's 920 tiles at 640x360 take 14 (six, not seven).
pub fn depth_bits_for(tile_bits: u32) -> u32 {
    let passes = (tile_bits + MIN_DEPTH_BITS).div_ceil(super::sort::DIGIT_BITS);
    (passes * super::sort::DIGIT_BITS).min(32).saturating_sub(tile_bits).min(DEPTH_BITS)
}

/// Bits needed to index `n` values.
pub fn bits_for(n: u32) -> u32 {
    32 - n.saturating_sub(1).leading_zeros()
}

impl TileBins {
    /// Bins for `tiles` tiles and up to `capacity` keys of the particles in `particles` (the
    /// values index it); depth gets [`depth_bits_for`] the tile index's bits.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        tiles: u32,
        capacity: u32,
        particles: &wgpu::Buffer,
    ) -> Result<Self> {
        let tile_bits = bits_for(tiles).max(1);
        let depth_bits = depth_bits_for(tile_bits);
        let sort = RadixSort::new(device, capacity)?;
        use wgpu::BufferUsages as U;
        let buffer = |label, size: u64, usage| {
            device.create_buffer(&wgpu::BufferDescriptor { label: Some(label), size, usage, mapped_at_creation: false })
        };
        let n = u64::from(capacity.max(1));
        let keys = buffer("cumulus.bins.keys", 4 * n, U::STORAGE | U::COPY_SRC | U::COPY_DST);
        let values = buffer("cumulus.bins.values", 4 * n, U::STORAGE | U::COPY_SRC | U::COPY_DST);
        let key_count = buffer("cumulus.bins.key_count", 4, U::STORAGE | U::COPY_SRC | U::COPY_DST);
        let args = buffer("cumulus.bins.args", 16, U::STORAGE | U::INDIRECT | U::COPY_SRC);
        let ranges = buffer("cumulus.bins.ranges", 8 * u64::from(tiles.max(1)), U::STORAGE | U::COPY_SRC | U::COPY_DST);
        let capacity_uniform = buffer("cumulus.bins.capacity", 16, U::UNIFORM | U::COPY_DST);
        let shift_uniform = buffer("cumulus.bins.shift", 16, U::UNIFORM | U::COPY_DST);
        queue.write_buffer(&capacity_uniform, 0, bytemuck::cast_slice(&[capacity, 0, 0, 0]));
        queue.write_buffer(&shift_uniform, 0, bytemuck::cast_slice(&[depth_bits, 0, 0, 0]));
        let args_pass = ComputeShader::new(device, "bin_args");
        let ranges_pass = ComputeShader::new(device, "bin_ranges");
        let ties_pass = ComputeShader::new(device, "bin_ties");
        let args_group = args_pass.bind_group0(
            device,
            &[
                (0, key_count.as_entire_binding()),
                (1, args.as_entire_binding()),
                (2, capacity_uniform.as_entire_binding()),
            ],
        );
        let ranges_group = ranges_pass.bind_group0(
            device,
            &[
                (0, keys.as_entire_binding()),
                (1, args.as_entire_binding()),
                (2, shift_uniform.as_entire_binding()),
                (3, ranges.as_entire_binding()),
            ],
        );
        let ties_group = ties_pass.bind_group0(
            device,
            &[
                (0, keys.as_entire_binding()),
                (1, args.as_entire_binding()),
                (2, values.as_entire_binding()),
                (3, particles.as_entire_binding()),
            ],
        );
        let key_bits = (tile_bits + depth_bits).min(32);
        let sort_bindings = sort.bind(device, &keys, &values, &key_count, 0, key_bits);
        Ok(Self {
            tiles,
            depth_bits,
            capacity,
            keys,
            values,
            key_count,
            args,
            ranges,
            _uniforms: [capacity_uniform, shift_uniform],
            sort,
            sort_bindings,
            args_pass,
            ranges_pass,
            ties_pass,
            args_group,
            ranges_group,
            ties_group,
        })
    }

    /// Records the frame's reset: the key count to zero (before the emitting pass).
    pub fn clear(&self, encoder: &mut wgpu::CommandEncoder) {
        encoder.clear_buffer(&self.key_count, 0, None);
    }

    /// Records, after the emitting pass: the dispatch arguments, the sort by (tile, depth), equal
    /// keys in the order of their particles' ids (`bin_ties.wgsl`: the same lists on every run),
    /// and the per-tile ranges.
    pub fn encode_sort_and_ranges(&self, encoder: &mut wgpu::CommandEncoder, timer: &mut Timer) {
        self.args_pass.dispatch(encoder, timer, &[&self.args_group], [1, 1, 1]);
        self.sort.encode(encoder, timer, &self.sort_bindings);
        self.ties_pass.dispatch_indirect(encoder, timer, &[&self.ties_group], &self.args, 0);
        encoder.clear_buffer(&self.ranges, 0, None);
        self.ranges_pass.dispatch_indirect(encoder, timer, &[&self.ranges_group], &self.args, 0);
    }

    /// Keys the last frame needed, read back (for growing the buffers after an overflow; tests).
    pub fn needed(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<u32> {
        let bytes = crate::gpu::readback::read_buffer(device, queue, &self.key_count, 0, 4)?;
        Ok(u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]))
    }

    /// GPU bytes of the bins (the sort's scratch included).
    pub fn bytes(&self) -> u64 {
        self.keys.size()
            + self.values.size()
            + self.key_count.size()
            + self.args.size()
            + self.ranges.size()
            + 32
            + self.sort.bytes()
    }
}
