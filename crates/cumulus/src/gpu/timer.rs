//! Per-pass GPU timing.
//!
//! Two ways to time, chosen by the caller:
//! - [`Timer::timestamps`]: timestamp queries written at compute-pass boundaries (needs only
//!   `TIMESTAMP_QUERY`), all passes in one submission. The right tool on real GPUs.
//! - [`Timer::wall`]: every pass submitted on its own and waited for, timed on the CPU clock.
//!   For devices whose timestamps do not bracket the work: Mesa's lavapipe writes a timestamp when
//!   it records the command, while the dispatches run later, so its per-pass stamps are
//!   meaningless. Includes one submission's overhead per pass.
//!
//! [`Timer::disabled`] times nothing and records the frame as one submission.

use crate::Result;
use std::time::Instant;

/// GPU time of one named pass in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PassTiming {
    pub name: &'static str,
    pub ms: f64,
}

/// How a [`Timer`] measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimingMode {
    Off,
    Timestamps,
    Wall,
}

pub struct Timer {
    mode: TimingMode,
    queries: Option<Queries>,
    /// Device and queue, for wall-clock mode's per-pass submissions.
    submit: Option<(wgpu::Device, wgpu::Queue)>,
    names: Vec<&'static str>,
    wall_ms: Vec<f64>,
    started: Option<Instant>,
}

struct Queries {
    set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    readback: wgpu::Buffer,
    capacity: u32,
    period_ns: f32,
}

impl Timer {
    /// Times nothing.
    pub fn disabled() -> Self {
        Self {
            mode: TimingMode::Off,
            queries: None,
            submit: None,
            names: Vec::new(),
            wall_ms: Vec::new(),
            started: None,
        }
    }

    /// Timestamp queries for up to `max_passes` passes per frame; falls back to
    /// [`Timer::disabled`] if the device lacks `TIMESTAMP_QUERY`.
    pub fn timestamps(device: &wgpu::Device, queue: &wgpu::Queue, max_passes: u32) -> Self {
        if !device.features().contains(wgpu::Features::TIMESTAMP_QUERY) {
            return Self::disabled();
        }
        let capacity = 2 * max_passes;
        let bytes = u64::from(capacity) * 8;
        let buffer = |label, usage| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: bytes,
                usage,
                mapped_at_creation: false,
            })
        };
        let queries = Queries {
            set: device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("cumulus.timer.queries"),
                ty: wgpu::QueryType::Timestamp,
                count: capacity,
            }),
            resolve: buffer("cumulus.timer.resolve", wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC),
            readback: buffer("cumulus.timer.readback", wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ),
            capacity,
            period_ns: queue.get_timestamp_period(),
        };
        Self { mode: TimingMode::Timestamps, queries: Some(queries), ..Self::disabled() }
    }

    /// Wall-clock timing, one submission per pass.
    pub fn wall(device: &wgpu::Device, queue: &wgpu::Queue) -> Self {
        Self { mode: TimingMode::Wall, submit: Some((device.clone(), queue.clone())), ..Self::disabled() }
    }

    pub fn mode(&self) -> TimingMode {
        self.mode
    }

    /// Forgets the passes of the previous frame.
    pub fn begin_frame(&mut self) {
        self.names.clear();
        self.wall_ms.clear();
    }

    /// Called before recording compute pass `name`; returns its timestamp writes, if any.
    /// In wall-clock mode it first flushes (untimed) whatever the encoder holds.
    pub fn begin_pass(
        &mut self,
        name: &'static str,
        encoder: &mut wgpu::CommandEncoder,
    ) -> Option<wgpu::ComputePassTimestampWrites<'_>> {
        let index = self.begin(name, encoder)?;
        let q = self.queries.as_ref()?;
        Some(wgpu::ComputePassTimestampWrites {
            query_set: &q.set,
            beginning_of_pass_write_index: Some(index),
            end_of_pass_write_index: Some(index + 1),
        })
    }

    /// [`Timer::begin_pass`] for a render pass.
    pub fn begin_render_pass(
        &mut self,
        name: &'static str,
        encoder: &mut wgpu::CommandEncoder,
    ) -> Option<wgpu::RenderPassTimestampWrites<'_>> {
        let index = self.begin(name, encoder)?;
        let q = self.queries.as_ref()?;
        Some(wgpu::RenderPassTimestampWrites {
            query_set: &q.set,
            beginning_of_pass_write_index: Some(index),
            end_of_pass_write_index: Some(index + 1),
        })
    }

    /// Starts timing pass `name`: its first query index in timestamp mode.
    fn begin(&mut self, name: &'static str, encoder: &mut wgpu::CommandEncoder) -> Option<u32> {
        match self.mode {
            TimingMode::Off => None,
            TimingMode::Wall => {
                self.flush(encoder);
                self.names.push(name);
                self.started = Some(Instant::now());
                None
            }
            TimingMode::Timestamps => {
                let q = self.queries.as_ref()?;
                let index = 2 * self.names.len() as u32;
                if index + 2 > q.capacity {
                    return None;
                }
                self.names.push(name);
                Some(index)
            }
        }
    }

    /// Called after the pass has ended. In wall-clock mode: submits it, waits, records.
    pub fn end_pass(&mut self, encoder: &mut wgpu::CommandEncoder) {
        if self.mode == TimingMode::Wall {
            self.flush(encoder);
            if let Some(start) = self.started.take() {
                self.wall_ms.push(start.elapsed().as_secs_f64() * 1e3);
            }
        }
    }

    /// Submits the encoder's commands, waits for them and gives the caller a fresh encoder.
    fn flush(&self, encoder: &mut wgpu::CommandEncoder) {
        let Some((device, queue)) = &self.submit else { return };
        let fresh = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("cumulus.timed") });
        queue.submit([std::mem::replace(encoder, fresh).finish()]);
        // A lost device surfaces on the next real submission; timing just stops being exact.
        let _ = device.poll(wgpu::PollType::wait_indefinitely());
    }

    /// Resolves this frame's timestamp queries; call after the last timed pass.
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

    /// Each timed pass's milliseconds for the frame. Blocking in timestamp mode (waits for the
    /// frame): for benchmarks and tools.
    pub fn read(&self, device: &wgpu::Device) -> Result<Vec<PassTiming>> {
        match self.mode {
            TimingMode::Off => Ok(Vec::new()),
            TimingMode::Wall => {
                Ok(self.names.iter().zip(&self.wall_ms).map(|(&name, &ms)| PassTiming { name, ms }).collect())
            }
            TimingMode::Timestamps => {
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
    }
}
