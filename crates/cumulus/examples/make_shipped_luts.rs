//! Computes the scattering tables the crate ships (`luts/scattering-default.bin`: the default
//! quality for the default droplets) and writes them. Run by `scripts/make-shipped-luts.sh`
//! whenever the test `the_shipped_scattering_tables_are_current` says they are stale; it always
//! computes, never reads the shipped file.

use cumulus::lut::scattering::{ScatteringSettings, compute};
use cumulus::lut::shipped;
use cumulus_core::phase::PhaseFunction;
use cumulus_core::scene::{Clouds, LutQuality};
use std::path::PathBuf;

fn main() -> anyhow::Result<()> {
    let out = std::env::args_os().nth(1).map(PathBuf::from).unwrap_or_else(|| "luts/scattering-default.bin".into());
    let ctx = cumulus::gpu::GpuContext::new()?;
    let settings = ScatteringSettings::for_quality(LutQuality::Default, PhaseFunction::from_clouds(&Clouds::default()));
    let start = std::time::Instant::now();
    let mut last = String::new();
    let mut progress = |stage: &str, _fraction: f32| {
        if stage != last {
            eprintln!("{:7.1} s  {stage}", start.elapsed().as_secs_f64());
            last = stage.to_string();
        }
    };
    let lut = compute(&ctx.device, &ctx.queue, &settings, &mut cumulus::gpu::Timer::disabled(), &mut progress)?;
    cumulus_io::files::write_bytes(&out, &shipped::encode(&lut))?;
    eprintln!(
        "wrote {} ({} bytes, algorithm {:08x}) in {:.1} s on {}",
        out.display(),
        std::fs::metadata(&out)?.len(),
        shipped::algorithm_hash(),
        start.elapsed().as_secs_f64(),
        ctx.info.name
    );
    Ok(())
}
