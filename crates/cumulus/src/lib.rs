//! Cumulus: real-time, physically based cumulus cloudscapes on wgpu, after Yusov,
//! *High-Performance Rendering of Realistic Cumulus Clouds Using Pre-Computed Lighting* (HPG 2014).
//!
//! This crate is the renderer library: no window, no command line. A frame is recorded by
//! [`Renderer`]; [`gpu::GpuContext`] opens a device headlessly; the scene description lives in
//! [`cumulus_core`] (shared with the CPU ground truth, re-exported here).

pub mod atmosphere;
pub mod binning;
pub mod compose;
pub mod embed;
mod error;
pub mod field;
pub mod gpu;
pub mod light;
pub mod lut;
pub mod raster;
pub mod renderer;

pub use cumulus_core;
pub use embed::{CallerDepth, DepthProjection, FrameTarget};
pub use error::{Error, Result};
pub use lut::{LutEvent, LutStore};
pub use renderer::{Image, LightMap, Renderer, SegmentCounts, TileLists, render_image, render_image_with};
