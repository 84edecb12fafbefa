//! The library's one error type.

/// Everything that can go wrong in the renderer. Errors caused by the caller's input name the
/// input and what is allowed; none of them is a panic.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// No GPU adapter matched the request (or none exists).
    #[error("{0}")]
    NoAdapter(String),
    /// The adapter refused to create a device with the features and limits the renderer needs.
    #[error("could not create a GPU device on {adapter}: {message}")]
    RequestDevice { adapter: String, message: String },
    /// A parameter is outside what the renderer or the device supports.
    #[error("{name} = {value} is not supported: allowed {allowed}")]
    InvalidParam { name: String, value: String, allowed: String },
    /// The scene's weather map cannot be used.
    #[error(transparent)]
    WeatherMap(#[from] cumulus_core::field::WeatherMapError),
    /// A GPU validation or out-of-memory error surfaced while encoding or submitting work.
    #[error("GPU error in {context}: {message}")]
    Gpu { context: String, message: String },
    /// The device could not allocate what a frame of this size needs.
    #[error(
        "not enough GPU memory for {what}: {message}; try a smaller image (--size), render.cloud_scale = 2 or 4, or fewer particles (clouds.rings, cells_per_ring, layers)"
    )]
    OutOfMemory { what: String, message: String },
    /// A file could not be written (the LUT cache).
    #[error("cannot write {path}: {message}")]
    Write { path: String, message: String },
    /// Mapping a buffer for readback failed.
    #[error("reading back GPU results failed: {0}")]
    Map(#[from] wgpu::BufferAsyncError),
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
