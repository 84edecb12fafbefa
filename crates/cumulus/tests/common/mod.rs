//! Shared by the GPU integration tests.

use cumulus::gpu::GpuContext;

/// A device, or `None` when CUMULUS_SKIP_GPU_TESTS=1 and none exists (otherwise no adapter fails).
pub fn context() -> Option<GpuContext> {
    match GpuContext::new() {
        Ok(ctx) => Some(ctx),
        Err(e) if std::env::var("CUMULUS_SKIP_GPU_TESTS").as_deref() == Ok("1") => {
            eprintln!("skipping GPU test: {e}");
            None
        }
        Err(e) => panic!("{e} (set CUMULUS_SKIP_GPU_TESTS=1 to skip GPU tests)"),
    }
}
