//! The GPU radix sort against a CPU stable sort: sizes around the block size, duplicates, full
//! and partial key widths, a GPU count above the capacity, counts at unaligned offsets, several
//! sorts in one submission, and the pairs past the count left untouched.

mod common;

use cumulus::binning::sort::RadixSort;
use cumulus::gpu::readback::read_buffer;
use cumulus::gpu::{GpuContext, Timer};
use cumulus_core::rng::SplitMix64;
use wgpu::util::DeviceExt;

/// `n` random keys: all 32 bits, or below `range`.
fn random_keys(rng: &mut SplitMix64, n: usize, range: Option<u32>) -> Vec<u32> {
    (0..n)
        .map(|_| {
            let x = rng.next_u64() as u32;
            range.map_or(x, |r| x % r)
        })
        .collect()
}

/// A sort input on the GPU: `keys` and `values` buffers of `len` elements and a count buffer.
struct Input {
    keys: wgpu::Buffer,
    values: wgpu::Buffer,
    count: wgpu::Buffer,
}

fn storage(ctx: &GpuContext, label: &str, data: &[u32]) -> wgpu::Buffer {
    use wgpu::BufferUsages as U;
    ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents: bytemuck::cast_slice(data),
        usage: U::STORAGE | U::COPY_SRC | U::COPY_DST,
    })
}

/// Uploads `keys` with values 0, 1, 2... (their input positions) and `count` at byte
/// `count_offset` of the count buffer.
fn upload(ctx: &GpuContext, keys: &[u32], count: u32, count_offset: u64) -> Input {
    let values: Vec<u32> = (0..keys.len() as u32).collect();
    let mut counts = vec![0xdead_beefu32; (count_offset / 4 + 2) as usize];
    counts[(count_offset / 4) as usize] = count;
    Input {
        keys: storage(ctx, "test.keys", keys),
        values: storage(ctx, "test.values", &values),
        count: storage(ctx, "test.count", &counts),
    }
}

fn read_u32(ctx: &GpuContext, buffer: &wgpu::Buffer) -> Vec<u32> {
    bytemuck::pod_collect_to_vec(&read_buffer(&ctx.device, &ctx.queue, buffer, 0, buffer.size()).expect("readback"))
}

/// What the sort must leave: the first n = min(count, capacity) pairs stably sorted by their
/// low `key_bits` bits, the rest as they were.
fn expected(keys: &[u32], count: u32, capacity: u32, key_bits: u32) -> (Vec<u32>, Vec<u32>) {
    let n = count.min(capacity) as usize;
    let mask = if key_bits == 32 { u32::MAX } else { (1 << key_bits) - 1 };
    let mut order: Vec<u32> = (0..n as u32).collect();
    order.sort_by_key(|&i| (keys[i as usize] & mask, i));
    order.extend(n as u32..keys.len() as u32);
    (order.iter().map(|&i| keys[i as usize]).collect(), order)
}

fn check(ctx: &GpuContext, input: &Input, keys: &[u32], count: u32, capacity: u32, key_bits: u32, what: &str) {
    let (want_keys, want_values) = expected(keys, count, capacity, key_bits);
    let got_keys = read_u32(ctx, &input.keys);
    let got_values = read_u32(ctx, &input.values);
    if let Some(i) = (0..keys.len()).find(|&i| got_keys[i] != want_keys[i] || got_values[i] != want_values[i]) {
        panic!(
            "{what}: first difference at {i} of {} (count {count}, capacity {capacity}, {key_bits} bits): got ({:#x}, {}), want ({:#x}, {})",
            keys.len(),
            got_keys[i],
            got_values[i],
            want_keys[i],
            want_values[i]
        );
    }
}

/// Sorts `keys` on the GPU with count `count`, and checks. Buffers must hold the capacity:
/// shorter `keys` are padded with a pattern that must stay in place.
fn sort_and_check(
    ctx: &GpuContext,
    sort: &RadixSort,
    keys: &[u32],
    count: u32,
    count_offset: u64,
    key_bits: u32,
    what: &str,
) {
    let mut keys = keys.to_vec();
    let len = keys.len();
    keys.extend((len as u32..sort.capacity()).map(|i| i.wrapping_mul(0x9e37_79b9)));
    let keys = &keys[..];
    let input = upload(ctx, keys, count, count_offset);
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    let bindings = sort.bind(&ctx.device, &input.keys, &input.values, &input.count, count_offset, key_bits);
    sort.encode(&mut encoder, &mut Timer::disabled(), &bindings);
    ctx.queue.submit([encoder.finish()]);
    check(ctx, &input, keys, count, sort.capacity(), key_bits, what);
}

#[test]
fn random_keys_of_many_sizes() {
    let Some(ctx) = common::context() else { return };
    let sort = RadixSort::new(&ctx.device, 100_000).expect("sort");
    let mut rng = SplitMix64(1);
    for n in [0u32, 1, 2, 255, 256, 257, 1023, 1024, 1025, 4097, 10_000, 100_000] {
        let keys = random_keys(&mut rng, n as usize, None);
        sort_and_check(&ctx, &sort, &keys, n, 0, 32, &format!("{n} random 32-bit keys"));
    }
}

#[test]
fn many_duplicates_stay_in_input_order() {
    let Some(ctx) = common::context() else { return };
    let sort = RadixSort::new(&ctx.device, 100_000).expect("sort");
    let mut rng = SplitMix64(2);
    for (n, range) in [(3000u32, 1u32), (5000, 2), (100_000, 7), (20_000, 300)] {
        let keys = random_keys(&mut rng, n as usize, Some(range));
        sort_and_check(&ctx, &sort, &keys, n, 0, 32, &format!("{n} keys in 0..{range}"));
    }
    // Already sorted and reversed, with runs of equal keys.
    let sorted: Vec<u32> = (0..20_000u32).map(|i| i / 3).collect();
    sort_and_check(&ctx, &sort, &sorted, 20_000, 0, 32, "sorted keys");
    let reversed: Vec<u32> = sorted.iter().rev().copied().collect();
    sort_and_check(&ctx, &sort, &reversed, 20_000, 0, 32, "reversed keys");
    // Extreme keys.
    let extremes: Vec<u32> =
        (0..5000u32).map(|i| [u32::MAX, 0, 0x8000_0000, 0x7fff_ffff][(i * 7 % 4) as usize]).collect();
    sort_and_check(&ctx, &sort, &extremes, 5000, 0, 32, "extreme keys");
}

#[test]
fn only_the_low_key_bits_order() {
    let Some(ctx) = common::context() else { return };
    let sort = RadixSort::new(&ctx.device, 30_000).expect("sort");
    let mut rng = SplitMix64(3);
    // 1, 3 and 5 passes (odd: the result comes back from scratch), 2, 6 and 8 (even).
    for key_bits in [1u32, 3, 4, 5, 8, 11, 12, 17, 24, 31, 32] {
        let keys = random_keys(&mut rng, 30_000, None);
        sort_and_check(&ctx, &sort, &keys, 25_000, 0, key_bits, &format!("{key_bits}-bit keys"));
    }
}

#[test]
fn a_count_above_the_capacity_sorts_the_capacity() {
    let Some(ctx) = common::context() else { return };
    let sort = RadixSort::new(&ctx.device, 3000).expect("sort");
    let mut rng = SplitMix64(4);
    // Buffers of exactly the capacity, and larger ones whose pairs past it stay.
    for len in [3000usize, 5000] {
        let keys = random_keys(&mut rng, len, None);
        sort_and_check(&ctx, &sort, &keys, 1_000_000, 0, 32, &format!("count 10^6 > capacity, {len} pairs"));
        sort_and_check(&ctx, &sort, &keys, u32::MAX, 0, 20, &format!("count u32::MAX > capacity, {len} pairs"));
    }
}

#[test]
fn count_at_any_u32_offset() {
    let Some(ctx) = common::context() else { return };
    let sort = RadixSort::new(&ctx.device, 5000).expect("sort");
    let mut rng = SplitMix64(5);
    for offset in [4u64, 12, 252, 256, 300, 1020] {
        let keys = random_keys(&mut rng, 5000, Some(1000));
        sort_and_check(&ctx, &sort, &keys, 4321, offset, 12, &format!("count at byte {offset}"));
    }
}

#[test]
fn several_sorts_in_one_submission() {
    let Some(ctx) = common::context() else { return };
    let sort = RadixSort::new(&ctx.device, 20_000).expect("sort");
    let mut rng = SplitMix64(6);
    let cases = [(20_000u32, 32u32), (777, 9), (15_000, 16), (0, 32), (20_000, 3)];
    let data: Vec<(Vec<u32>, Input)> = cases
        .iter()
        .map(|&(count, _)| {
            let keys = random_keys(&mut rng, 20_000, None);
            let input = upload(&ctx, &keys, count, 8);
            (keys, input)
        })
        .collect();
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    for ((_, input), &(_, bits)) in data.iter().zip(&cases) {
        let bindings = sort.bind(&ctx.device, &input.keys, &input.values, &input.count, 8, bits);
        sort.encode(&mut encoder, &mut Timer::disabled(), &bindings);
    }
    ctx.queue.submit([encoder.finish()]);
    for ((keys, input), &(count, bits)) in data.iter().zip(&cases) {
        check(
            &ctx,
            input,
            keys,
            count,
            sort.capacity(),
            bits,
            &format!("sort of {count} pairs, {bits} bits, in a batch"),
        );
    }
}

#[test]
fn wall_clock_timing_records_every_pass() {
    let Some(ctx) = common::context() else { return };
    let sort = RadixSort::new(&ctx.device, 2000).expect("sort");
    let keys = random_keys(&mut SplitMix64(7), 2000, None);
    let input = upload(&ctx, &keys, 2000, 0);
    let mut timer = Timer::wall(&ctx.device, &ctx.queue);
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    let bindings = sort.bind(&ctx.device, &input.keys, &input.values, &input.count, 0, 12);
    sort.encode(&mut encoder, &mut timer, &bindings);
    ctx.queue.submit([encoder.finish()]);
    check(&ctx, &input, &keys, 2000, 2000, 12, "timed sort");
    let passes: Vec<&str> = timer.read(&ctx.device).expect("timings").iter().map(|p| p.name).collect();
    // Arguments, 3 digit passes of 4 steps, the copy back.
    assert_eq!(passes.len(), 1 + 3 * 4 + 1, "{passes:?}");
    assert_eq!(passes[0], "sort_args");
    assert_eq!(passes[13], "sort_copy");
}

#[test]
fn capacity_beyond_the_device_is_an_error() {
    let Some(ctx) = common::context() else { return };
    let most = cumulus::binning::sort::max_capacity(&ctx.device.limits());
    // Capacity 0 sorts nothing, whatever the count.
    let empty = RadixSort::new(&ctx.device, 0).expect("capacity 0");
    sort_and_check(&ctx, &empty, &[7, 3, 5], 3, 0, 32, "capacity 0");
    match RadixSort::new(&ctx.device, u32::MAX) {
        Err(cumulus::Error::InvalidParam { name, allowed, .. }) => {
            assert_eq!(name, "sort capacity");
            assert!(allowed.contains(&most.to_string()), "{allowed}");
        }
        Err(e) => panic!("wrong error {e}"),
        Ok(_) => panic!("capacity u32::MAX accepted"),
    }
}
