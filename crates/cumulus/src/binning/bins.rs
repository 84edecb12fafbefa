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
    /// Capacity and (depth-bit shift, tiles), read by the passes.
    _uniforms: [wgpu::Buffer; 2],
    args_pass: ComputeShader,
    args_group: wgpu::BindGroup,
    order: Ordering,
}

/// How a view's keys are put in (tile, depth) order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TileOrder {
    /// A radix sort of every key through its tile and depth bits, then equal keys by particle
    /// id: for views of few tiles with long lists (the camera's).
    Radix,
    /// A counting sort by tile (count, scan, place) and each tile's keys ordered by insertion:
    /// for views of many small tiles that each hold few keys (the light view's 65,536), where a
    /// radix sort spends seven passes over every key.
    Counting,
}

/// The passes and buffers of [`TileOrder::Radix`].
struct RadixOrder {
    sort: RadixSort,
    sort_bindings: SortBindings,
    ranges_pass: ComputeShader,
    ties_pass: ComputeShader,
    ranges_group: wgpu::BindGroup,
    ties_group: wgpu::BindGroup,
}

/// The passes and buffers of [`TileOrder::Counting`].
struct CountingOrder {
    /// Per tile: its key count, then its first slot, then the place pass's cursor.
    counts: wgpu::Buffer,
    /// The keys and values placed by tile, before each tile's are ordered.
    placed: [wgpu::Buffer; 2],
    /// bin_count, bin_starts, bin_place, bin_order, and their bind groups.
    passes: [ComputeShader; 4],
    groups: [wgpu::BindGroup; 4],
}

/// The passes and buffers of a [`TileOrder`].
enum Ordering {
    Radix(Box<RadixOrder>),
    Counting(Box<CountingOrder>),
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

/// Key bits given to depth beside `tile_bits` of tile index in a counting sort, which costs the
/// same whatever the key's width: all the rest of the word, up to [`DEPTH_BITS`].
pub fn counting_depth_bits(tile_bits: u32) -> u32 {
    32u32.saturating_sub(tile_bits).min(DEPTH_BITS)
}

/// Bits needed to index `n` values.
pub fn bits_for(n: u32) -> u32 {
    32 - n.saturating_sub(1).leading_zeros()
}

impl TileBins {
    /// Bins for `tiles` tiles and up to `capacity` keys of the particles in `particles` (the
    /// values index it), put in order by `order`; depth gets [`depth_bits_for`] the tile
    /// index's bits in a radix sort, [`counting_depth_bits`] in a counting sort.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        tiles: u32,
        capacity: u32,
        particles: &wgpu::Buffer,
        order: TileOrder,
    ) -> Result<Self> {
        let tile_bits = bits_for(tiles).max(1);
        let depth_bits = match order {
            TileOrder::Radix => depth_bits_for(tile_bits),
            TileOrder::Counting => counting_depth_bits(tile_bits),
        };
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
        queue.write_buffer(&shift_uniform, 0, bytemuck::cast_slice(&[depth_bits, tiles, 0, 0]));
        let args_pass = ComputeShader::new(device, "bin_args");
        let args_group = args_pass.bind_group0(
            device,
            &[
                (0, key_count.as_entire_binding()),
                (1, args.as_entire_binding()),
                (2, capacity_uniform.as_entire_binding()),
            ],
        );
        let order = match order {
            TileOrder::Radix => {
                let sort = RadixSort::new(device, capacity)?;
                let ranges_pass = ComputeShader::new(device, "bin_ranges");
                let ties_pass = ComputeShader::new(device, "bin_ties");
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
                Ordering::Radix(Box::new(RadixOrder {
                    sort,
                    sort_bindings,
                    ranges_pass,
                    ties_pass,
                    ranges_group,
                    ties_group,
                }))
            }
            TileOrder::Counting => {
                let counts = buffer("cumulus.bins.tile_counts", 4 * u64::from(tiles.max(1)), U::STORAGE | U::COPY_DST);
                let placed = [
                    buffer("cumulus.bins.placed_keys", 4 * n, U::STORAGE),
                    buffer("cumulus.bins.placed_values", 4 * n, U::STORAGE),
                ];
                let passes =
                    ["bin_count", "bin_starts", "bin_place", "bin_order"].map(|name| ComputeShader::new(device, name));
                // One table for the four passes (bin_*.wgsl); each binds what it uses. The
                // counts' buffer is the place pass's cursors (binding 3 in both).
                let table = [
                    (0, keys.as_entire_binding()),
                    (1, args.as_entire_binding()),
                    (2, shift_uniform.as_entire_binding()),
                    (3, counts.as_entire_binding()),
                    (4, ranges.as_entire_binding()),
                    (5, placed[0].as_entire_binding()),
                    (6, placed[1].as_entire_binding()),
                    (7, values.as_entire_binding()),
                    (8, particles.as_entire_binding()),
                ];
                let groups = [0, 1, 2, 3].map(|i| passes[i].bind_group0(device, &table));
                Ordering::Counting(Box::new(CountingOrder { counts, placed, passes, groups }))
            }
        };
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
            args_pass,
            args_group,
            order,
        })
    }

    /// Records the frame's reset: the key count to zero (before the emitting pass).
    pub fn clear(&self, encoder: &mut wgpu::CommandEncoder) {
        encoder.clear_buffer(&self.key_count, 0, None);
    }

    /// Records, after the emitting pass: the dispatch arguments, the keys in (tile, depth)
    /// order, equal keys in the order of their particles' ids (the same lists on every run), and
    /// the per-tile ranges.
    pub fn encode_sort_and_ranges(&self, encoder: &mut wgpu::CommandEncoder, timer: &mut Timer) {
        self.args_pass.dispatch(encoder, timer, &[&self.args_group], [1, 1, 1]);
        match &self.order {
            Ordering::Radix(radix) => {
                radix.sort.encode(encoder, timer, &radix.sort_bindings);
                radix.ties_pass.dispatch_indirect(encoder, timer, &[&radix.ties_group], &self.args, 0);
                encoder.clear_buffer(&self.ranges, 0, None);
                radix.ranges_pass.dispatch_indirect(encoder, timer, &[&radix.ranges_group], &self.args, 0);
            }
            Ordering::Counting(counting) => {
                let CountingOrder { counts, passes: [count, starts, place, order], groups: [g0, g1, g2, g3], .. } =
                    &**counting;
                encoder.clear_buffer(counts, 0, None);
                count.dispatch_indirect(encoder, timer, &[g0], &self.args, 0);
                starts.dispatch(encoder, timer, &[g1], [1, 1, 1]);
                place.dispatch_indirect(encoder, timer, &[g2], &self.args, 0);
                order.dispatch(encoder, timer, &[g3], [self.tiles.div_ceil(64), 1, 1]);
            }
        }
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
            + match &self.order {
                Ordering::Radix(radix) => radix.sort.bytes(),
                Ordering::Counting(counting) => {
                    counting.counts.size() + counting.placed.iter().map(wgpu::Buffer::size).sum::<u64>()
                }
            }
    }
}
