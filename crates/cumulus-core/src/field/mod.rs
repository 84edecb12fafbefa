//! The cloud field: the particles of one frame, generated from the ring lattice around the camera
//! (method.md §4). The GPU generates them every frame (`field_generate.wgsl` in the renderer); this
//! module holds the lattice geometry, the cover maps and the CPU twin of that pass, which the
//! tests compare with the GPU and the reference path tracer and `cumulus export` use.

pub mod coverage;
pub mod density;
pub mod diffusion;
pub mod generate;
pub mod lattice;
pub mod occlusion;
pub mod statistics;
pub mod transport;

pub use coverage::{CoverageMaps, Map2, WeatherMapError};
pub use generate::{FieldParams, Frustum, Particle};
pub use lattice::Lattice;
