//! Per-pass GPU timing with timestamp queries written at compute-pass boundaries (which needs only
//! `TIMESTAMP_QUERY`). Without the feature the timer is inert and every pass runs untimed.

use crate::Result;

/// GPU time of one named pass in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PassTiming {
    pub name: &'static str,
    pub ms: f64,
}

pub struct Timer {
    queries: Option<Queries>,
    names: Vec<&'static str>,
}

struct Queries {
    set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    readback: wgpu::Buffer,
    capacity: u32,
    period_ns: f32,
}

impl Timer {
    /// A timer for up to `max_passes` passes per frame; inert if the device lacks timestamps.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, max_passes: u32) -> Self {
        let queries = device.features().contains(wgpu::Features::TIMESTAMP_QUERY).then(|| {
            let capacity = 2 * max_passes;
            let bytes = u64::from(capacity) * 8;
            Queries {
                set: device.create_query_set(&wgpu::QuerySetDescriptor {
                    label: Some("cumulus.timer.queries"),
                    ty: wgpu::QueryType::Timestamp,
                    count: capacity,
                }),
                resolve: device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("cumulus.timer.resolve"),
                    size: bytes,
                    usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                    mapped_at_creation: false,
                }),
                readback: device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("cumulus.timer.readback"),
                    size: bytes,
                    usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                    mapped_at_creation: false,
                }),
                capacity,
                period_ns: queue.get_timestamp_period(),
            }
        });
        Self { queries, names: Vec::new() }
    }

    /// An inert timer, for callers that do not time.
    pub fn disabled() -> Self {
        Self { queries: None, names: Vec::new() }
    }

    pub fn is_enabled(&self) -> bool {
        self.queries.is_some()
    }

    /// Forgets the passes of the previous frame.
    pub fn begin_frame(&mut self) {
        self.names.clear();
    }

    /// Timestamp writes for the next compute pass, named `name`; `None` when timing is off or
    /// the frame has more passes than the timer was made for.
    pub fn pass(&mut self, name: &'static str) -> Option<wgpu::ComputePassTimestampWrites<'_>> {
        let q = self.queries.as_ref()?;
        let index = 2 * self.names.len() as u32;
        if index + 2 > q.capacity {
            return None;
        }
        self.names.push(name);
        Some(wgpu::ComputePassTimestampWrites {
            query_set: &q.set,
            beginning_of_pass_write_index: Some(index),
            end_of_pass_write_index: Some(index + 1),
        })
    }

    /// Resolves this frame's queries into the readback buffer; call after the last timed pass.
    pub fn resolve(&self, encoder: &mut wgpu::CommandEncoder) {
        if let Some(q) = &self.queries {
            let count = 2 * self.names.len() as u32;
            if count == 0 {
                return;
            }
            encoder.resolve_query_set(&q.set, 0..count, &q.resolve, 0);
            encoder.copy_buffer_to_buffer(&q.resolve, 0, &q.readback, 0, u64::from(count) * 8);
        }
    }

    /// Waits for the frame and returns each pass's GPU time. Blocking: for benchmarks and tools.
    pub fn read(&self, device: &wgpu::Device) -> Result<Vec<PassTiming>> {
        let Some(q) = &self.queries else { return Ok(Vec::new()) };
        if self.names.is_empty() {
            return Ok(Vec::new());
        }
        let bytes = super::readback::map_blocking(device, &q.readback)?;
        let stamps: Vec<u64> = bytemuck::pod_collect_to_vec(&bytes);
        Ok(self
            .names
            .iter()
            .enumerate()
            .map(|(i, &name)| {
                let ticks = stamps[2 * i + 1].saturating_sub(stamps[2 * i]);
                PassTiming { name, ms: ticks as f64 * f64::from(q.period_ns) * 1e-6 }
            })
            .collect())
    }
}
