//! Binning: particle → tile keys, GPU sort, per-tile ranges (shared by light occlusion and the screen rasterizer).

pub mod bins;
pub mod sort;
