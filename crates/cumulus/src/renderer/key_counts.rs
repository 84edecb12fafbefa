//! The tile keys each frame's binning passes asked for, and its particle counts, read back a frame
//! or two late through a small ring of mappable buffers, so no frame waits on the GPU to learn
//! that a tile list overflowed. [`KeyCounts::wait`] is the one blocking read, for frames that
//! must be exact.

use std::sync::Arc;
use std::sync::atomic::{AtomicU8, Ordering};

/// Readback slots in flight at most; a frame that finds none free records no copy.
const SLOTS: usize = 3;

/// A slot's state: free, copy recorded (not yet known to be submitted), mapping requested,
/// mapped (readable), or its mapping failed.
const FREE: u8 = 0;
const RECORDED: u8 = 1;
const MAPPING: u8 = 2;
const MAPPED: u8 = 3;
const FAILED: u8 = 4;

/// Tile keys one frame needed: the light view's and the camera's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Needed {
    pub light: u32,
    pub camera: u32,
}

/// Bytes a slot holds: the two key counts, then the field's [kept, visible] particle counts.
const SLOT_BYTES: u64 = 16;

struct Slot {
    buffer: wgpu::Buffer,
    state: Arc<AtomicU8>,
    /// The frame (counted by [`KeyCounts::record`]) whose counts the slot holds.
    frame: u64,
}

pub struct KeyCounts {
    slots: Vec<Slot>,
    /// Frames recorded so far.
    frames: u64,
    /// The field's [kept, visible] particles in the latest frame read back, and that frame.
    particles: ([u32; 2], u64),
    /// The most keys the frames read back since the last [`KeyCounts::latest`] needed.
    unseen: Option<Needed>,
}

impl KeyCounts {
    pub fn new(device: &wgpu::Device) -> Self {
        let slots = (0..SLOTS)
            .map(|_| Slot {
                buffer: device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("cumulus.key_counts"),
                    size: SLOT_BYTES,
                    usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                    mapped_at_creation: false,
                }),
                state: Arc::new(AtomicU8::new(FREE)),
                frame: 0,
            })
            .collect();
        Self { slots, frames: 0, particles: ([0, 0], 0), unseen: None }
    }

    /// Records the copy of this frame's two key counters (the light view's and the camera's, each
    /// a u32 at offset 0 of its buffer) and its particle counts (two u32s) into a free slot. Copies recorded by earlier frames have
    /// been submitted by now (a caller records a frame after submitting the last), so their
    /// mappings are requested first.
    pub fn record(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        light: &wgpu::Buffer,
        camera: Option<&wgpu::Buffer>,
        particles: &wgpu::Buffer,
    ) {
        self.request_mappings();
        self.frames += 1;
        let Some(slot) = self.slots.iter_mut().find(|s| s.state.load(Ordering::Acquire) == FREE) else { return };
        slot.frame = self.frames;
        encoder.clear_buffer(&slot.buffer, 0, None);
        encoder.copy_buffer_to_buffer(light, 0, &slot.buffer, 0, 4);
        if let Some(camera) = camera {
            encoder.copy_buffer_to_buffer(camera, 0, &slot.buffer, 4, 4);
        }
        encoder.copy_buffer_to_buffer(particles, 0, &slot.buffer, 8, 8);
        slot.state.store(RECORDED, Ordering::Release);
    }

    fn request_mappings(&self) {
        for slot in &self.slots {
            if slot.state.load(Ordering::Acquire) != RECORDED {
                continue;
            }
            slot.state.store(MAPPING, Ordering::Release);
            let state = Arc::clone(&slot.state);
            slot.buffer.slice(..).map_async(wgpu::MapMode::Read, move |result| {
                state.store(if result.is_ok() { MAPPED } else { FAILED }, Ordering::Release);
            });
        }
    }

    /// The most keys any frame read back since the last call needed, without waiting (polls the
    /// device once); `None` when no reading has arrived. Call it after the last recorded frame
    /// was submitted: it requests the mappings of every recorded copy.
    pub fn latest(&mut self, device: &wgpu::Device) -> Option<Needed> {
        self.poll(device);
        self.unseen.take()
    }

    /// Takes in the readings that have arrived, without waiting.
    fn poll(&mut self, device: &wgpu::Device) {
        self.request_mappings();
        let _ = device.poll(wgpu::PollType::Poll);
        self.collect();
    }

    /// Waits for every frame recorded so far (they must have been submitted) and returns the most
    /// keys they needed.
    pub fn wait(&mut self, device: &wgpu::Device) -> Option<Needed> {
        self.request_mappings();
        let _ = device.poll(wgpu::PollType::wait_indefinitely());
        self.collect();
        self.unseen.take()
    }

    /// Reads and frees every mapped slot into `unseen` and `particles`.
    fn collect(&mut self) {
        let most = &mut self.unseen;
        for slot in &self.slots {
            match slot.state.load(Ordering::Acquire) {
                MAPPED => {
                    let words: Option<[u32; 4]> = slot
                        .buffer
                        .slice(..)
                        .get_mapped_range()
                        .ok()
                        .map(|view| bytemuck::pod_read_unaligned(&view[..SLOT_BYTES as usize]));
                    let words = words.unwrap_or_default();
                    slot.buffer.unmap();
                    let m = most.get_or_insert_default();
                    m.light = m.light.max(words[0]);
                    m.camera = m.camera.max(words[1]);
                    if slot.frame >= self.particles.1 {
                        self.particles = ([words[2], words[3]], slot.frame);
                    }
                }
                FAILED => {}
                _ => continue,
            }
            slot.state.store(FREE, Ordering::Release);
        }
    }

    /// Drops readings still in flight (after the bins they count were rebuilt).
    pub fn forget(&mut self, device: &wgpu::Device) {
        let _ = self.wait(device);
    }

    /// The field's [kept, visible] particles in the latest frame read back.
    pub fn particles(&self) -> [u32; 2] {
        self.particles.0
    }

    pub fn bytes(&self) -> u64 {
        self.slots.iter().map(|s| s.buffer.size()).sum()
    }
}
