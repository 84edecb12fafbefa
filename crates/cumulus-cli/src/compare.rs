//! `cumulus compare TEST REFERENCE`: error metrics of one linear-radiance OpenEXR image against
//! another (relMSE, MAPE, RMSE, mean HDR-FLIP), optionally over the clouds only, with a FLIP
//! heat map.

use crate::output::{read_exr, ExrImage};
use anyhow::bail;
use cumulus_reference::metrics::{self, Metrics};
use std::path::Path;

/// Cloud opacity (the reference's A channel) above which a pixel counts as cloud.
pub const CLOUD_MASK_OPACITY: f32 = 0.1;

/// Which pixels are compared.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Mask {
    /// Every pixel.
    All,
    /// Pixels where the clouds' opacity (an A channel, as `cumulus reference` writes) is
    /// above 0.1.
    Clouds,
}

/// The cloud mask from whichever image carries an opacity channel (the reference first).
fn cloud_mask(test: &ExrImage, reference: &ExrImage, names: [&Path; 2]) -> anyhow::Result<Vec<bool>> {
    let Some(alpha) = reference.alpha.as_ref().or(test.alpha.as_ref()) else {
        bail!(
            "--mask clouds needs a cloud-opacity (A) channel, and neither {} nor {} has one; \
             `cumulus reference` writes it (or use --mask all)",
            names[0].display(),
            names[1].display()
        );
    };
    Ok(alpha.iter().map(|&a| a > CLOUD_MASK_OPACITY).collect())
}

/// Compares two images already read.
pub fn compare_images(test: &ExrImage, reference: &ExrImage, mask: Mask, names: [&Path; 2]) -> anyhow::Result<(Metrics, Vec<f32>)> {
    if test.size != reference.size {
        bail!(
            "{} is {}x{} but {} is {}x{}: compare needs images of the same size",
            names[0].display(),
            test.size[0],
            test.size[1],
            names[1].display(),
            reference.size[0],
            reference.size[1]
        );
    }
    let mask = match mask {
        Mask::All => None,
        Mask::Clouds => Some(cloud_mask(test, reference, names)?),
    };
    Ok(metrics::compare(&test.rgb, &reference.rgb, test.size, mask.as_deref()))
}

pub fn run(test: &Path, reference: &Path, mask: Mask, heatmap: Option<&Path>, json: bool) -> anyhow::Result<()> {
    let a = read_exr(test)?;
    let b = read_exr(reference)?;
    let (m, flip) = compare_images(&a, &b, mask, [test, reference])?;
    if let Some(path) = heatmap {
        crate::output::write_png(path, a.size, &metrics::heatmap(&flip, a.size))?;
    }
    if json {
        println!("{}", serde_json::to_string(&m)?);
    } else {
        println!("{} against {} ({} pixels, mask {:?})", test.display(), reference.display(), m.pixels, mask);
        println!("  relMSE  {:.5}", m.relmse);
        println!("  MAPE    {:.5}", m.mape);
        println!("  RMSE    {:.3} cd/m^2", m.rmse);
        println!("  FLIP    {:.5} (mean HDR-FLIP)", m.flip_mean);
    }
    Ok(())
}
