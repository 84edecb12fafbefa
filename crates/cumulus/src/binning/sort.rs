//! A stable GPU radix sort of (key, value) u32 pairs whose count lives on the GPU.
//!
//! The binning passes produce their pair count on the GPU and must not wait for it on the CPU,
//! so [`RadixSort::encode`] first runs `sort_args`, which reads the count and writes the sizes
//! and indirect dispatch arguments of every later pass. Then, least significant digit first,
//! one digit pass per 4 key bits (16 buckets), each four compute passes over blocks of 1024
//! keys (256 threads, 4 keys each):
//!
//! 1. `sort_histogram`: every block's digit counts, stored digit-major (`hist[d * blocks + b]`).
//! 2. `sort_scan_blocks` and 3. `sort_scan_partials`: the exclusive prefix sum of that array
//!    (1024 entries per workgroup, then one workgroup over their totals), which gives every
//!    (digit, block) the first output slot of its keys.
//! 4. `sort_scatter`: every block ranks its keys by (digit, input position) with a workgroup
//!    prefix sum of per-thread digit counts, reorders its pairs in workgroup memory, and writes
//!    them to their slots. Equal digits keep their input order, which makes each pass, and so
//!    the sort, stable.
//!
//! Passes ping-pong between the caller's buffers and internal scratch; after an odd number of
//! them `sort_copy` brings the first n pairs back. Only WebGPU core is used: no subgroups, no
//! 64-bit atomics, under 10 KiB of workgroup memory, no forward-progress assumptions between
//! workgroups (each step is its own pass).

use crate::gpu::{ComputeShader, Timer};
use crate::{Error, Result};
use bytemuck::{Pod, Zeroable};
use std::num::NonZeroU64;
use wgpu::util::DeviceExt;

/// Key bits sorted per digit pass.
pub const DIGIT_BITS: u32 = 4;
/// Keys per block: one workgroup of the histogram and scatter passes (WGSL `SORT_BLOCK`).
pub const BLOCK: u32 = 1024;
/// Buckets per digit (WGSL `SORT_RADIX`).
const RADIX: u32 = 1 << DIGIT_BITS;
/// Histogram entries per scan workgroup; the partials scan is one such workgroup, which bounds
/// the histogram at `SCAN_BLOCK²` entries (WGSL `SCAN_BLOCK`).
const SCAN_BLOCK: u32 = 1024;
/// Digit-pass parameter slots: one per (pass, width of its digit) for 8 passes of 1..=4 bits.
const DIGIT_SLOTS: u32 = 8 * DIGIT_BITS;

/// One digit pass's parameters (WGSL `SortDigit`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
struct SortDigit {
    shift: u32,
    mask: u32,
    pad0: u32,
    pad1: u32,
}

/// Where `sort_args` reads the count (WGSL `SortCount`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
struct SortCount {
    index: u32,
    capacity: u32,
    pad0: u32,
    pad1: u32,
}

/// The sort's pipelines and scratch buffers, sized for up to [`RadixSort::capacity`] pairs.
pub struct RadixSort {
    capacity: u32,
    args_pass: ComputeShader,
    histogram: ComputeShader,
    scan_blocks: ComputeShader,
    scan_partials: ComputeShader,
    scatter: ComputeShader,
    copy: ComputeShader,
    /// Uniform slots written once: [`DIGIT_SLOTS`] `SortDigit`s, then one `SortCount` per u32
    /// index within a storage-offset alignment, each at a uniform-offset alignment.
    slots: wgpu::Buffer,
    slot_stride: u64,
    /// The device's storage binding offset alignment: the count is bound from its offset rounded
    /// down to it and indexed from there.
    count_align: u64,
    /// `SortInfo`: n, blocks, scan groups.
    info: wgpu::Buffer,
    /// Indirect arguments: [blocks, 1, 1, scan groups, 1, 1].
    args: wgpu::Buffer,
    hist: wgpu::Buffer,
    partials: wgpu::Buffer,
    keys: wgpu::Buffer,
    values: wgpu::Buffer,
    scan_blocks_group: wgpu::BindGroup,
    scan_partials_group: wgpu::BindGroup,
}

/// The bind groups of one sort of one pair of buffers ([`RadixSort::bind`]).
pub struct SortBindings {
    args: wgpu::BindGroup,
    /// Per digit pass: its histogram and scatter groups (ping-ponging with the scratch).
    digits: Vec<DigitGroups>,
    /// The copy back from the scratch after an odd number of passes.
    copy: Option<wgpu::BindGroup>,
}

struct DigitGroups {
    histogram: wgpu::BindGroup,
    scatter: wgpu::BindGroup,
}

/// Byte offset of indirect arguments for the scan-block pass in `args`.
const SCAN_ARGS_OFFSET: u64 = 12;

/// The largest capacity the device's limits allow.
pub fn max_capacity(limits: &wgpu::Limits) -> u32 {
    let by_binding = limits.max_storage_buffer_binding_size / 4;
    let by_buffer = limits.max_buffer_size / 4;
    let by_dispatch = u64::from(limits.max_compute_workgroups_per_dimension) * u64::from(BLOCK);
    // The partials scan is one workgroup of SCAN_BLOCK entries, each SCAN_BLOCK histogram
    // entries, RADIX per block.
    let by_scan = u64::from(SCAN_BLOCK) * u64::from(SCAN_BLOCK) / u64::from(RADIX) * u64::from(BLOCK);
    by_binding.min(by_buffer).min(by_dispatch).min(by_scan).min(u64::from(u32::MAX)) as u32
}

/// The first `bytes` (non-zero) of `buffer`.
fn first_bytes(buffer: &wgpu::Buffer, bytes: u64) -> wgpu::BindingResource<'_> {
    wgpu::BindingResource::Buffer(wgpu::BufferBinding { buffer, offset: 0, size: NonZeroU64::new(bytes) })
}

impl RadixSort {
    /// Scratch for up to `capacity` pairs. Err(Error::InvalidParam) if capacity exceeds what the
    /// device's limits allow (storage binding size / max workgroups), naming "sort capacity" and
    /// the allowed maximum.
    pub fn new(device: &wgpu::Device, capacity: u32) -> Result<Self> {
        let limits = device.limits();
        let most = max_capacity(&limits);
        if capacity > most {
            return Err(Error::InvalidParam {
                name: "sort capacity".into(),
                value: format!("{capacity} pairs"),
                allowed: format!(
                    "at most {most} pairs on this device (max_storage_buffer_binding_size {} B, max_buffer_size {} B, max_compute_workgroups_per_dimension {})",
                    limits.max_storage_buffer_binding_size,
                    limits.max_buffer_size,
                    limits.max_compute_workgroups_per_dimension
                ),
            });
        }
        let slot_stride = u64::from(limits.min_uniform_buffer_offset_alignment).max(16);
        let count_align = u64::from(limits.min_storage_buffer_offset_alignment).max(4);
        let mut slot_bytes = vec![0u8; ((u64::from(DIGIT_SLOTS) + count_align / 4) * slot_stride) as usize];
        let mut put = |slot: u64, bytes: &[u8]| {
            let at = (slot * slot_stride) as usize;
            slot_bytes[at..at + bytes.len()].copy_from_slice(bytes);
        };
        for pass in 0..DIGIT_SLOTS / DIGIT_BITS {
            for width in 1..=DIGIT_BITS {
                let digit = SortDigit { shift: pass * DIGIT_BITS, mask: (1 << width) - 1, pad0: 0, pad1: 0 };
                put(u64::from(pass * DIGIT_BITS + width - 1), bytemuck::bytes_of(&digit));
            }
        }
        for index in 0..count_align / 4 {
            let count = SortCount { index: index as u32, capacity, pad0: 0, pad1: 0 };
            put(u64::from(DIGIT_SLOTS) + index, bytemuck::bytes_of(&count));
        }
        use wgpu::BufferUsages as U;
        let slots = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("cumulus.sort.slots"),
            contents: &slot_bytes,
            usage: U::UNIFORM,
        });
        let buffer = |label, size: u64, usage| {
            device.create_buffer(&wgpu::BufferDescriptor { label: Some(label), size, usage, mapped_at_creation: false })
        };
        let max_blocks = capacity.div_ceil(BLOCK).max(1);
        let info = buffer("cumulus.sort.info", 16, U::STORAGE);
        let args = buffer("cumulus.sort.args", 24, U::STORAGE | U::INDIRECT);
        let hist = buffer("cumulus.sort.hist", u64::from(max_blocks * RADIX) * 4, U::STORAGE);
        let partials =
            buffer("cumulus.sort.partials", u64::from((max_blocks * RADIX).div_ceil(SCAN_BLOCK)) * 4, U::STORAGE);
        let pairs = u64::from(capacity.max(1)) * 4;
        let keys = buffer("cumulus.sort.keys", pairs, U::STORAGE);
        let values = buffer("cumulus.sort.values", pairs, U::STORAGE);

        let scan_blocks = ComputeShader::new(device, "sort_scan_blocks");
        let scan_partials = ComputeShader::new(device, "sort_scan_partials");
        let internal =
            [(1, info.as_entire_binding()), (3, hist.as_entire_binding()), (4, partials.as_entire_binding())];
        let scan_blocks_group = scan_blocks.bind_group0(device, &internal);
        let scan_partials_group = scan_partials.bind_group0(device, &internal);
        Ok(Self {
            capacity,
            args_pass: ComputeShader::new(device, "sort_args"),
            histogram: ComputeShader::new(device, "sort_histogram"),
            scan_blocks,
            scan_partials,
            scatter: ComputeShader::new(device, "sort_scatter"),
            copy: ComputeShader::new(device, "sort_copy"),
            slots,
            slot_stride,
            count_align,
            info,
            args,
            hist,
            partials,
            keys,
            values,
            scan_blocks_group,
            scan_partials_group,
        })
    }

    pub fn capacity(&self) -> u32 {
        self.capacity
    }

    fn slot(&self, slot: u64) -> wgpu::BindingResource<'_> {
        wgpu::BindingResource::Buffer(wgpu::BufferBinding {
            buffer: &self.slots,
            offset: slot * self.slot_stride,
            size: NonZeroU64::new(16),
        })
    }

    /// The bind groups of a stable ascending sort by key of the first `n` (key, value) pairs of
    /// `keys` and `values` (u32 storage buffers with STORAGE|COPY_SRC|COPY_DST usage, at least
    /// `capacity` elements), where n = min(count[count_offset/4], capacity) is read on the GPU
    /// from `count` (a STORAGE buffer holding a u32): built once with the buffers, recorded by
    /// [`RadixSort::encode`] every frame. Only the low `key_bits` bits (1..=32) of each key are
    /// sorted on, 4 per pass; the keys keep all their bits.
    ///
    /// # Panics
    /// If `key_bits` is not in 1..=32, `count_offset` is not a multiple of 4, or `keys` or
    /// `values` is smaller than `capacity` elements: programming errors of the caller.
    pub fn bind(
        &self,
        device: &wgpu::Device,
        keys: &wgpu::Buffer,
        values: &wgpu::Buffer,
        count: &wgpu::Buffer,
        count_offset: u64,
        key_bits: u32,
    ) -> SortBindings {
        assert!((1..=32).contains(&key_bits), "radix sort key_bits = {key_bits}, allowed 1..=32");
        assert!(
            count_offset.is_multiple_of(4) && count_offset + 4 <= count.size(),
            "radix sort count_offset = {count_offset} is not a u32 of the count buffer"
        );
        let pairs = u64::from(self.capacity) * 4;
        assert!(
            keys.size() >= pairs && values.size() >= pairs,
            "radix sort buffers smaller than its capacity of {} pairs",
            self.capacity
        );
        // Only the sorted range is bound, so the caller's buffers may exceed the binding limit.
        let pairs_of = |buffer| first_bytes(buffer, pairs);
        let bound_at = count_offset - count_offset % self.count_align;
        let count_binding = wgpu::BindingResource::Buffer(wgpu::BufferBinding {
            buffer: count,
            offset: bound_at,
            size: NonZeroU64::new(count_offset + 4 - bound_at),
        });
        let count_slot = u64::from(DIGIT_SLOTS) + (count_offset - bound_at) / 4;
        let args = self.args_pass.bind_group0(
            device,
            &[
                (0, self.slot(count_slot)),
                (1, self.info.as_entire_binding()),
                (2, count_binding),
                (3, self.args.as_entire_binding()),
            ],
        );
        let passes = if self.capacity == 0 { 0 } else { key_bits.div_ceil(DIGIT_BITS) };
        let digits = (0..passes)
            .map(|pass| {
                let (keys_in, values_in, keys_out, values_out) = if pass % 2 == 0 {
                    (keys, values, &self.keys, &self.values)
                } else {
                    (&self.keys, &self.values, keys, values)
                };
                let width = (key_bits - pass * DIGIT_BITS).min(DIGIT_BITS);
                let resources = [
                    (0, self.slot(u64::from(pass * DIGIT_BITS + width - 1))),
                    (1, self.info.as_entire_binding()),
                    (2, pairs_of(keys_in)),
                    (3, self.hist.as_entire_binding()),
                    (4, self.partials.as_entire_binding()),
                    (5, pairs_of(values_in)),
                    (6, pairs_of(keys_out)),
                    (7, pairs_of(values_out)),
                ];
                DigitGroups {
                    histogram: self.histogram.bind_group0(device, &resources),
                    scatter: self.scatter.bind_group0(device, &resources),
                }
            })
            .collect();
        // After an odd number of passes the sorted pairs sit in the scratch buffers.
        let copy = (passes % 2 == 1).then(|| {
            self.copy.bind_group0(
                device,
                &[
                    (1, self.info.as_entire_binding()),
                    (2, pairs_of(&self.keys)),
                    (5, pairs_of(&self.values)),
                    (6, pairs_of(keys)),
                    (7, pairs_of(values)),
                ],
            )
        });
        SortBindings { args, digits, copy }
    }

    /// Records the sort `bindings` describe (see [`RadixSort::bind`]): no CPU readback, dispatch
    /// sizes come from indirect arguments written by a tiny pass. The result ends up in the bound
    /// keys and values; their elements past n are left as they were. With capacity 0 nothing is
    /// recorded.
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder, timer: &mut Timer, bindings: &SortBindings) {
        if self.capacity == 0 {
            return;
        }
        self.args_pass.dispatch(encoder, timer, &[&bindings.args], [1, 1, 1]);
        for digit in &bindings.digits {
            self.histogram.dispatch_indirect(encoder, timer, &[&digit.histogram], &self.args, 0);
            self.scan_blocks.dispatch_indirect(
                encoder,
                timer,
                &[&self.scan_blocks_group],
                &self.args,
                SCAN_ARGS_OFFSET,
            );
            self.scan_partials.dispatch(encoder, timer, &[&self.scan_partials_group], [1, 1, 1]);
            self.scatter.dispatch_indirect(encoder, timer, &[&digit.scatter], &self.args, 0);
        }
        if let Some(copy) = &bindings.copy {
            self.copy.dispatch_indirect(encoder, timer, &[copy], &self.args, 0);
        }
    }

    /// Bytes of GPU memory the sort allocates.
    pub fn bytes(&self) -> u64 {
        [&self.slots, &self.info, &self.args, &self.hist, &self.partials, &self.keys, &self.values]
            .iter()
            .map(|b| b.size())
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::shaders::assert_wgsl_layout;

    #[test]
    fn layouts_match_wgsl() {
        let src = include_str!("sort_common.wgsl");
        assert_wgsl_layout!(src, SortDigit, "SortDigit", [shift, mask, pad0, pad1]);
        assert_wgsl_layout!(src, SortCount, "SortCount", [index, capacity, pad0, pad1]);
    }

    #[test]
    fn constants_match_wgsl() {
        let src = include_str!("sort_common.wgsl");
        for (name, value) in [("SORT_BLOCK", BLOCK), ("SORT_RADIX", RADIX), ("SCAN_BLOCK", SCAN_BLOCK)] {
            assert!(src.contains(&format!("const {name}: u32 = {value}u;")), "{name} = {value} in sort_common.wgsl");
        }
    }

    #[test]
    fn capacity_limits() {
        let limits = wgpu::Limits::default();
        // 128 MiB bindings: 32 Mi u32s.
        assert_eq!(max_capacity(&limits), 32 << 20);
        let big = wgpu::Limits { max_storage_buffer_binding_size: u64::MAX, max_buffer_size: u64::MAX, ..limits };
        assert_eq!(max_capacity(&big), 65535 * BLOCK);
    }
}
