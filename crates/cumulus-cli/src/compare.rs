//! `cumulus compare TEST REFERENCE`: error metrics of one linear-radiance OpenEXR image against
//! another (relMSE, MAPE, RMSE, mean HDR-FLIP), optionally over the clouds or the ground only,
//! with a FLIP heat map; the same errors of block-averaged images; optionally the reference's own
//! noise floor (a second reference of another seed against the first); and the lighting of the
//! clouds and the ground in both images (how bright, how blue).

use crate::output::{ExrImage, read_exr};
use anyhow::bail;
use cumulus_reference::metrics::{self, BlockMetrics, LightingComparison, Metrics};
use serde::Serialize;
use std::path::Path;

/// Cloud opacity (the reference's A channel) above which a pixel counts as cloud.
pub const CLOUD_MASK_OPACITY: f32 = 0.1;
/// Cloud opacity above which a pixel counts as opaque cloud (the lighting statistics' stricter
/// mask, free of the sky behind thin edges).
pub const OPAQUE_MASK_OPACITY: f32 = 0.9;
/// Fraction of a pixel's camera rays that first met the ground (a reference's `ground` channel)
/// from which a pixel counts as ground (so at most 10 % cloud or sky).
pub const GROUND_MASK_FRACTION: f32 = 0.9;
/// Side of the blocks of the block-averaged errors, by default.
pub const DEFAULT_BLOCK: u32 = 4;

/// Which pixels are compared.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Mask {
    /// Every pixel.
    All,
    /// Pixels where the clouds' opacity (an A channel, as `cumulus reference` writes) is
    /// above 0.1.
    Clouds,
    /// Pixels at least 90 % of whose camera rays first met the ground (the `ground` channel
    /// `cumulus reference` writes).
    Ground,
}

/// The pixels a cloud-opacity channel counts as cloud (opacity above [`CLOUD_MASK_OPACITY`]).
pub fn cloud_pixels(alpha: &[f32]) -> Vec<bool> {
    alpha.iter().map(|&a| a > CLOUD_MASK_OPACITY).collect()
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
    Ok(cloud_pixels(alpha))
}

/// The ground mask from whichever image carries a ground channel (the reference first).
fn ground_mask(test: &ExrImage, reference: &ExrImage, names: [&Path; 2]) -> anyhow::Result<Vec<bool>> {
    let Some(ground) = reference.ground.as_ref().or(test.ground.as_ref()) else {
        bail!(
            "--mask ground needs a `{}` channel, and neither {} nor {} has one; `cumulus reference` \
             writes it (or use --mask all or clouds)",
            crate::output::GROUND_CHANNEL,
            names[0].display(),
            names[1].display()
        );
    };
    Ok(ground.iter().map(|&g| g >= GROUND_MASK_FRACTION).collect())
}

/// The pixels `mask` selects; `None` for all.
fn mask_pixels(
    test: &ExrImage,
    reference: &ExrImage,
    mask: Mask,
    names: [&Path; 2],
) -> anyhow::Result<Option<Vec<bool>>> {
    Ok(match mask {
        Mask::All => None,
        Mask::Clouds => Some(cloud_mask(test, reference, names)?),
        Mask::Ground => Some(ground_mask(test, reference, names)?),
    })
}

/// Pixels with a NaN or infinite channel, by image: (test, reference, either).
fn non_finite(test: &ExrImage, reference: &ExrImage) -> (Vec<bool>, usize, usize) {
    let bad = |p: &[f32; 3]| p.iter().any(|v| !v.is_finite());
    let either: Vec<bool> = test.rgb.iter().zip(&reference.rgb).map(|(t, r)| bad(t) || bad(r)).collect();
    (either, test.rgb.iter().filter(|p| bad(p)).count(), reference.rgb.iter().filter(|p| bad(p)).count())
}

/// Compares two images already read. Pixels with a NaN or infinite channel in either image make
/// it an error naming how many, unless `exclude_non_finite`: then they are left out of every
/// metric (and stand as black in both images for FLIP's filters) and their count is returned.
pub fn compare_images(
    test: &ExrImage,
    reference: &ExrImage,
    mask: Mask,
    names: [&Path; 2],
    exclude_non_finite: bool,
) -> anyhow::Result<(Metrics, Vec<f32>, usize)> {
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
    let mask = mask_pixels(test, reference, mask, names)?;
    let (bad, in_test, in_reference) = non_finite(test, reference);
    let excluded = bad.iter().filter(|b| **b).count();
    if excluded == 0 {
        let (m, flip) = metrics::compare(&test.rgb, &reference.rgb, test.size, mask.as_deref());
        return Ok((m, flip, 0));
    }
    if !exclude_non_finite {
        bail!(
            "{} has {in_test} and {} has {in_reference} pixels with a NaN or infinite channel ({excluded} of {} pixels in all): \
             metrics over them mean nothing; --exclude-non-finite leaves them out",
            names[0].display(),
            names[1].display(),
            bad.len()
        );
    }
    let finite =
        |img: &ExrImage| img.rgb.iter().zip(&bad).map(|(p, b)| if *b { [0.0; 3] } else { *p }).collect::<Vec<_>>();
    let keep: Vec<bool> = bad.iter().enumerate().map(|(k, b)| !b && mask.as_ref().is_none_or(|m| m[k])).collect();
    let (m, flip) = metrics::compare(&finite(test), &finite(reference), test.size, Some(&keep));
    Ok((m, flip, excluded))
}

/// Per-pixel and block-averaged errors of one image against another.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Errors {
    #[serde(flatten)]
    pub pixel: Metrics,
    /// The same errors of the block-averaged images.
    pub block: BlockMetrics,
}

/// The lighting of the clouds and the ground in a test image and its reference; each `None`
/// (null) when the images carry no mask channel for it or the mask is empty.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct LightingReport {
    /// Pixels whose reference cloud opacity is above 0.1.
    pub clouds: Option<LightingComparison>,
    /// Pixels whose reference cloud opacity is above 0.9.
    pub opaque_clouds: Option<LightingComparison>,
    /// Pixels at least 90 % of whose reference camera rays first met the ground.
    pub ground: Option<LightingComparison>,
}

/// Everything `cumulus compare` reports.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Comparison {
    /// Errors of the test against the reference over the chosen mask.
    #[serde(flatten)]
    pub errors: Errors,
    /// The same errors of the second reference against the first, over the same pixels: the
    /// noise floor of two independent references (a test's error owes about half of it to the
    /// reference's noise).
    pub noise_floor: Option<Errors>,
    pub lighting: LightingReport,
    /// Pixels left out for a NaN or infinite channel (`--exclude-non-finite`).
    pub excluded_non_finite: usize,
}

/// The lighting statistics of `test` and `reference` over the clouds and the ground.
pub fn lighting_report(test: &ExrImage, reference: &ExrImage) -> LightingReport {
    let alpha = reference.alpha.as_ref().or(test.alpha.as_ref());
    let ground = reference.ground.as_ref().or(test.ground.as_ref());
    let over = |mask: Option<Vec<bool>>| mask.and_then(|m| metrics::compare_lighting(&test.rgb, &reference.rgb, &m));
    LightingReport {
        clouds: over(alpha.map(|a| cloud_pixels(a))),
        opaque_clouds: over(alpha.map(|a| a.iter().map(|&v| v > OPAQUE_MASK_OPACITY).collect())),
        ground: over(ground.map(|g| g.iter().map(|&v| v >= GROUND_MASK_FRACTION).collect())),
    }
}

/// Compares `test` with `reference` (and, when given, `reference2` with `reference`, over the
/// same pixels): per-pixel errors, errors of `block`-pixel block averages, lighting. Also returns
/// the test's per-pixel HDR-FLIP map.
pub fn comparison(
    test: &ExrImage,
    reference: &ExrImage,
    reference2: Option<&ExrImage>,
    mask: Mask,
    block: u32,
    names: [&Path; 3],
    exclude_non_finite: bool,
) -> anyhow::Result<(Comparison, Vec<f32>)> {
    let (pixel, flip, excluded_non_finite) =
        compare_images(test, reference, mask, [names[0], names[1]], exclude_non_finite)?;
    let pixels = mask_pixels(test, reference, mask, [names[0], names[1]])?;
    let block_errors = |image: &ExrImage| {
        metrics::compare_blocks(&image.rgb, &reference.rgb, reference.size, pixels.as_deref(), block)
    };
    let errors = Errors { pixel, block: block_errors(test) };
    let noise_floor = match reference2 {
        Some(r2) => {
            let (pixel, _, _) = compare_images(r2, reference, mask, [names[2], names[1]], exclude_non_finite)?;
            Some(Errors { pixel, block: block_errors(r2) })
        }
        None => None,
    };
    Ok((Comparison { errors, noise_floor, lighting: lighting_report(test, reference), excluded_non_finite }, flip))
}

/// What `cumulus compare` is asked.
pub struct Options<'a> {
    pub test: &'a Path,
    pub reference: &'a Path,
    pub reference2: Option<&'a Path>,
    pub mask: Mask,
    pub block: u32,
    pub heatmap: Option<&'a Path>,
    pub json: bool,
    pub exclude_non_finite: bool,
}

pub fn run(opts: &Options) -> anyhow::Result<()> {
    if let Some(path) = opts.heatmap {
        crate::output::ImageFormat::of(path, "--heatmap", &[crate::output::ImageFormat::Png])?;
        crate::output::check_outputs(&[("--heatmap", path)])?;
    }
    let a = read_exr(opts.test)?;
    let b = read_exr(opts.reference)?;
    let b2 = opts.reference2.map(read_exr).transpose()?;
    let names = [opts.test, opts.reference, opts.reference2.unwrap_or(Path::new("--reference2"))];
    let (c, flip) = comparison(&a, &b, b2.as_ref(), opts.mask, opts.block, names, opts.exclude_non_finite)?;
    if c.errors.pixel.pixels == 0 {
        bail!("no pixel left to compare (mask {:?}, {} excluded as NaN or infinite)", opts.mask, c.excluded_non_finite);
    }
    if let Some(path) = opts.heatmap {
        crate::output::write_png(path, a.size, &metrics::heatmap(&flip, a.size))?;
    }
    if opts.json {
        println!("{}", serde_json::to_string(&c)?);
    } else {
        print!("{}", human(&c, opts));
    }
    Ok(())
}

/// One metric's per-pixel and (where there is one) block value.
type ErrorCells = fn(&Errors) -> (f64, Option<f64>);

/// The comparison as text: a table of errors, then the lighting.
fn human(c: &Comparison, opts: &Options) -> String {
    use std::fmt::Write as _;
    let mut out = String::new();
    let (e, block) = (&c.errors, c.errors.block.block);
    let _ = writeln!(
        out,
        "{} against {} ({} pixels, {} {block}x{block} blocks, mask {:?})",
        opts.test.display(),
        opts.reference.display(),
        e.pixel.pixels,
        e.block.blocks,
        opts.mask
    );
    if c.excluded_non_finite > 0 {
        let _ = writeln!(out, "  {} pixels with a NaN or infinite channel excluded", c.excluded_non_finite);
    }
    if let Some(r2) = opts.reference2 {
        let _ = writeln!(out, "noise floor: {} against {}", r2.display(), opts.reference.display());
    }
    let blocks = format!("{block}x{block}");
    let mut header = format!("          {:>10} {blocks:>10}", "per pixel");
    if c.noise_floor.is_some() {
        let _ = write!(header, "   floor: {:>10} {blocks:>10}", "per pixel");
    }
    let _ = writeln!(out, "{header}");
    let rows: [(&str, ErrorCells); 4] = [
        ("relMSE", |e| (e.pixel.relmse, Some(e.block.relmse))),
        ("MAPE", |e| (e.pixel.mape, Some(e.block.mape))),
        ("RMSE", |e| (e.pixel.rmse, None)),
        ("FLIP", |e| (e.pixel.flip_mean, Some(e.block.flip_mean))),
    ];
    let cell = |v: Option<f64>| v.map_or_else(|| format!("{:>10}", "-"), |v| format!("{v:>10.5}"));
    for (name, of) in rows {
        let (p, b) = of(e);
        let mut line = format!("  {name:<7} {} {}", cell(Some(p)), cell(b));
        if let Some(floor) = &c.noise_floor {
            let (p, b) = of(floor);
            let _ = write!(line, "          {} {}", cell(Some(p)), cell(b));
        }
        let _ = writeln!(out, "{line}");
    }
    let _ = writeln!(out, "  (RMSE in cd/m^2; FLIP: mean HDR-FLIP)");
    let _ = writeln!(out, "lighting, test / reference = ratio (luminance in cd/m^2):");
    let l = &c.lighting;
    for (name, stats) in [
        ("clouds, A > 0.1", l.clouds),
        ("opaque clouds, A > 0.9", l.opaque_clouds),
        ("ground, ground >= 0.9", l.ground),
    ] {
        match stats {
            Some(s) => {
                let _ = writeln!(
                    out,
                    "  {name} ({} px): mean {:.1} / {:.1} = {:.3}; median {:.1} / {:.1} = {:.3}; blue/red {:.3} / {:.3} = {:.3}",
                    s.reference.pixels,
                    s.test.mean_luminance,
                    s.reference.mean_luminance,
                    s.mean_luminance_ratio,
                    s.test.median_luminance,
                    s.reference.median_luminance,
                    s.median_luminance_ratio,
                    s.test.blue_red,
                    s.reference.blue_red,
                    s.blue_red_ratio
                );
            }
            None => {
                let _ = writeln!(out, "  {name}: no such pixels (or no mask channel)");
            }
        }
    }
    out
}
