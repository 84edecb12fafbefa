//! How cloud-like a field's structure is, measured on its vertical optical depth τ(x, z) — the
//! quantity that satellite and aircraft retrievals of real cumulus measure:
//!
//! - the **power spectrum** of τ along straight transects (the flight-line spectra of liquid-water
//!   path, Cahalan & Snider 1989: E(k) ∝ k^−5/3 from tens of metres to hundreds of kilometres), as
//!   a log-log slope fitted over a band of wavelengths;
//! - the **area–perimeter dimension** D of the projected clouds (τ above a threshold): over the
//!   clouds of a field, perimeter P ∝ A^(D/2); Lovejoy 1982 found D ≈ 1.35 for real clouds, a disc
//!   has 1.
//!
//! `cumulus export --stats` reports both for a scene; the tests hold every cloud type to them.

use super::generate::Particle;
use crate::noise::NoiseVolume;
use crate::scene::DensityModel;
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use rustfft::FftPlanner;
use rustfft::num_complex::Complex;

/// A square grid of vertical optical depths, x fastest then z, `pixel` metres apart, its first
/// column's centre at `origin + pixel / 2`.
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnGrid {
    pub origin: Vec2,
    pub pixel: f32,
    pub n: usize,
    pub tau: Vec<f32>,
}

/// Where a [`ColumnGrid`]'s columns stand: `n` × `n` of `pixel` metres from `origin` (ground x, z).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridSpec {
    pub origin: Vec2,
    pub pixel: f32,
    pub n: usize,
}

/// τ of the summed field of `particles` over the columns of `spec`, integrated upward with the midpoint rule in steps of at most `step`
/// metres through each particle's bounding sphere. Vertical is world y: the field a grid spans
/// (kilometres) is flat to within metres.
#[must_use]
pub fn column_optical_depth(
    particles: &[Particle],
    model: DensityModel,
    noise: &NoiseVolume,
    extinction_per_m: f32,
    spec: GridSpec,
    step: f32,
) -> ColumnGrid {
    let GridSpec { origin, pixel, n } = spec;
    let mut tau = vec![0.0f32; n * n];
    tau.par_chunks_mut(n).enumerate().for_each(|(row, out)| {
        let z = origin.y + (row as f32 + 0.5) * pixel;
        for p in particles {
            let (c, r) = (Vec3::from(p.center), p.radius());
            if (z - c.z).abs() >= r || p.density * p.morph <= 0.0 {
                continue;
            }
            let half_width = (r * r - (z - c.z) * (z - c.z)).sqrt();
            let first = (((c.x - half_width - origin.x) / pixel - 0.5).ceil().max(0.0)) as usize;
            let last = (((c.x + half_width - origin.x) / pixel - 0.5).floor() + 1.0).clamp(0.0, n as f32) as usize;
            for (i, t) in out.iter_mut().enumerate().take(last).skip(first) {
                let x = origin.x + (i as f32 + 0.5) * pixel;
                let d2 = (x - c.x) * (x - c.x) + (z - c.z) * (z - c.z);
                let half_chord = (r * r - d2).max(0.0).sqrt();
                let steps = (2.0 * half_chord / step).ceil().max(1.0);
                let dy = 2.0 * half_chord / steps;
                let mut sum = 0.0;
                for s in 0..steps as u32 {
                    let y = c.y - half_chord + (s as f32 + 0.5) * dy;
                    sum += p.density_at(Vec3::new(x, y, z), model, noise);
                }
                *t += sum * dy * extinction_per_m;
            }
        }
    });
    ColumnGrid { origin, pixel, n, tau }
}

/// The transect power spectrum of `grid`: for each wavenumber k = 1 … n/2 cycles per grid width,
/// the mean over every row and every column of |FFT|² of the mean-removed, Hann-windowed
/// transect. Returns (wavelength in metres, power), longest wavelength first.
#[must_use]
pub fn transect_spectrum(grid: &ColumnGrid) -> Vec<(f32, f64)> {
    let n = grid.n;
    let fft = FftPlanner::<f64>::new().plan_fft_forward(n);
    let window: Vec<f64> =
        (0..n).map(|i| 0.5 - 0.5 * (std::f64::consts::TAU * (i as f64 + 0.5) / n as f64).cos()).collect();
    let transect = |k: usize, along_x: bool| -> Vec<f64> {
        let value = |i: usize| f64::from(if along_x { grid.tau[i + n * k] } else { grid.tau[k + n * i] });
        let mean = (0..n).map(value).sum::<f64>() / n as f64;
        let mut buffer: Vec<Complex<f64>> = (0..n).map(|i| Complex::new((value(i) - mean) * window[i], 0.0)).collect();
        fft.process(&mut buffer);
        buffer[1..=n / 2].iter().map(|c| c.norm_sqr()).collect()
    };
    let sum = (0..2 * n)
        .into_par_iter()
        .map(|t| transect(t % n, t < n))
        .reduce(|| vec![0.0; n / 2], |a, b| a.iter().zip(&b).map(|(x, y)| x + y).collect());
    let width = grid.pixel * n as f32;
    sum.iter().enumerate().map(|(i, &p)| (width / (i + 1) as f32, p / (2 * n) as f64)).collect()
}

/// Log-log slope of `spectrum` (from [`transect_spectrum`]) against wavenumber over wavelengths
/// in [`shortest`, `longest`] metres: a least-squares line through the powers averaged in bins
/// a quarter octave wide, so the many short waves do not outweigh the few long ones. `None`
/// when fewer than three bins hold a wavenumber.
#[must_use]
pub fn spectral_slope(spectrum: &[(f32, f64)], shortest: f32, longest: f32) -> Option<f32> {
    let mut bins: std::collections::BTreeMap<i64, (f64, f64, u32)> = std::collections::BTreeMap::new();
    for &(wavelength, power) in spectrum {
        if wavelength < shortest || wavelength > longest || power <= 0.0 {
            continue;
        }
        let log_k = -f64::from(wavelength).ln();
        let bin = bins.entry((log_k / (std::f64::consts::LN_2 / 4.0)).floor() as i64).or_default();
        *bin = (bin.0 + log_k, bin.1 + power, bin.2 + 1);
    }
    let points: Vec<(f64, f64)> = bins
        .values()
        .map(|&(log_k, power, count)| (log_k / f64::from(count), (power / f64::from(count)).ln()))
        .collect();
    least_squares_slope(&points).map(|s| s as f32)
}

fn least_squares_slope(points: &[(f64, f64)]) -> Option<f64> {
    if points.len() < 3 {
        return None;
    }
    let n = points.len() as f64;
    let (mx, my) = points.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + x / n, b + y / n));
    let sxx: f64 = points.iter().map(|(x, _)| (x - mx) * (x - mx)).sum();
    let sxy: f64 = points.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// Projected clouds of a grid and their area–perimeter dimension.
#[derive(Debug, Clone, PartialEq)]
pub struct CloudOutlines {
    /// Area (m²) and perimeter (m) of each cloud counted: 4-connected columns with τ above the
    /// threshold, not touching the grid's edge, at least `min_pixels` large.
    pub clouds: Vec<(f32, f32)>,
    /// D of P ∝ A^(D/2), fitted by least squares in log-log; `None` with fewer than five clouds
    /// or a single size.
    pub dimension: Option<f32>,
    /// Fraction of the grid's columns above the threshold.
    pub cover: f32,
}

/// The clouds of `grid` where τ > `threshold`. A perimeter is the length of pixel edges between
/// cloud and clear, which overstates a smooth outline by a constant factor (4/π for a disc) and
/// so leaves the fitted exponent unchanged.
#[must_use]
pub fn cloud_outlines(grid: &ColumnGrid, threshold: f32, min_pixels: usize) -> CloudOutlines {
    let n = grid.n;
    let inside: Vec<bool> = grid.tau.iter().map(|&t| t > threshold).collect();
    let mut label = vec![u32::MAX; n * n];
    let mut clouds = Vec::new();
    let mut stack = Vec::new();
    for start in 0..n * n {
        if !inside[start] || label[start] != u32::MAX {
            continue;
        }
        let id = clouds.len() as u32;
        let (mut area, mut edges, mut touches_border) = (0usize, 0usize, false);
        label[start] = id;
        stack.push(start);
        while let Some(at) = stack.pop() {
            area += 1;
            let (x, z) = (at % n, at / n);
            let neighbours = [
                (x > 0).then(|| at - 1),
                (x + 1 < n).then(|| at + 1),
                (z > 0).then(|| at - n),
                (z + 1 < n).then(|| at + n),
            ];
            for neighbour in neighbours {
                match neighbour {
                    None => touches_border = true,
                    Some(m) if !inside[m] => edges += 1,
                    Some(m) if label[m] == u32::MAX => {
                        label[m] = id;
                        stack.push(m);
                    }
                    Some(_) => {}
                }
            }
        }
        clouds.push((area, edges, touches_border));
    }
    let pixel = grid.pixel;
    let counted: Vec<(f32, f32)> = clouds
        .iter()
        .filter(|&&(area, _, border)| !border && area >= min_pixels)
        .map(|&(area, edges, _)| (area as f32 * pixel * pixel, edges as f32 * pixel))
        .collect();
    let points: Vec<(f64, f64)> = counted.iter().map(|&(a, p)| (f64::from(a).ln(), f64::from(p).ln())).collect();
    let dimension = if points.len() >= 5 { least_squares_slope(&points).map(|s| 2.0 * s as f32) } else { None };
    let cover = inside.iter().filter(|&&b| b).count() as f32 / (n * n) as f32;
    CloudOutlines { clouds: counted, dimension, cover }
}

/// Wavelengths (m) of the small-scale band: structure inside and at the surface of one cloud.
pub const SMALL_SCALES_M: [f32; 2] = [50.0, 400.0];
/// Wavelengths (m) of the large-scale band: the organisation of clouds into a field.
pub const LARGE_SCALES_M: [f32; 2] = [1500.0, 6000.0];
/// τ above which a column counts as cloud for the outlines (Lovejoy's clouds were visible ones).
pub const CLOUD_TAU: f32 = 1.0;
/// Smallest cloud counted for the dimension, in grid pixels: smaller ones are mostly staircase.
pub const MIN_CLOUD_PIXELS: usize = 16;

/// The structure statistics of one scene's cloud field around its camera.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FieldStatistics {
    /// Width of the square grid, metres, centred on the camera, and its columns per side.
    pub extent_m: f32,
    pub columns: usize,
    /// Particles in or over the grid.
    pub particles: usize,
    /// Log-log slope of the τ transect spectrum over [`SMALL_SCALES_M`] and [`LARGE_SCALES_M`].
    pub small_scale_slope: Option<f32>,
    pub large_scale_slope: Option<f32>,
    /// Area–perimeter dimension of the clouds with τ > [`CLOUD_TAU`], and how many were counted.
    pub area_perimeter_dimension: Option<f32>,
    pub clouds_counted: usize,
    /// Fraction of columns with τ > [`CLOUD_TAU`], and the mean τ.
    pub cover: f32,
    pub mean_tau: f32,
    /// The transect spectrum: (wavelength m, power).
    pub spectrum: Vec<(f32, f64)>,
}

impl FieldStatistics {
    /// Measures the field `scene`'s camera sees over the innermost ring of its lattice (the finest
    /// particles: cells_per_ring × cell_size metres square around the camera), on `columns` ×
    /// `columns` columns. Every particle over the grid counts, in the camera's view or not.
    ///
    /// # Errors
    /// When the scene's weather map cannot be read.
    pub fn of_scene(scene: &crate::Scene, columns: usize) -> Result<Self, super::WeatherMapError> {
        let clouds = &scene.clouds;
        let maps = super::CoverageMaps::new(clouds)?;
        let noise = NoiseVolume::new(clouds.seed);
        let mut params = super::FieldParams::new(scene, 1.0);
        params.frustum = super::Frustum::everything();
        let extent = clouds.cells_per_ring as f32 * clouds.cell_size_m;
        let origin = params.camera_ground - Vec2::splat(0.5 * extent);
        let particles: Vec<Particle> = params
            .generate(&maps, &noise)
            .into_iter()
            .filter(|p| {
                let (c, r) = (Vec3::from(p.center), p.radius());
                c.x + r > origin.x && c.x - r < origin.x + extent && c.z + r > origin.y && c.z - r < origin.y + extent
            })
            .collect();
        let pixel = extent / columns as f32;
        let extinction = clouds.extinction_per_m * clouds.density;
        let grid = column_optical_depth(
            &particles,
            clouds.density_model,
            &noise,
            extinction,
            GridSpec { origin, pixel, n: columns },
            pixel,
        );
        let spectrum = transect_spectrum(&grid);
        let outlines = cloud_outlines(&grid, CLOUD_TAU, MIN_CLOUD_PIXELS);
        Ok(Self {
            extent_m: extent,
            columns,
            particles: particles.len(),
            small_scale_slope: spectral_slope(&spectrum, SMALL_SCALES_M[0], SMALL_SCALES_M[1]),
            large_scale_slope: spectral_slope(&spectrum, LARGE_SCALES_M[0], LARGE_SCALES_M[1]),
            area_perimeter_dimension: outlines.dimension,
            clouds_counted: outlines.clouds.len(),
            cover: outlines.cover,
            mean_tau: grid.tau.iter().sum::<f32>() / grid.tau.len() as f32,
            spectrum,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid_of(n: usize, pixel: f32, f: impl Fn(f32, f32) -> f32) -> ColumnGrid {
        let tau = (0..n * n).map(|i| f((i % n) as f32 * pixel, (i / n) as f32 * pixel)).collect();
        ColumnGrid { origin: Vec2::ZERO, pixel, n, tau }
    }

    #[test]
    fn a_power_law_field_has_its_slope() {
        // Transects that are sums of cosines with amplitude k^(-β/2) at random phases: E ∝ k^-β.
        let (n, pixel) = (512, 10.0);
        let width = n as f32 * pixel;
        for beta in [5.0 / 3.0, 3.0] {
            let grid = grid_of(n, pixel, |x, z| {
                (1..200)
                    .map(|k| {
                        let phase =
                            crate::field::coverage::unit(crate::field::coverage::pcg_hash(k)) * std::f32::consts::TAU;
                        let kf = k as f32;
                        let a = kf.powf(-beta / 2.0);
                        a * (std::f32::consts::TAU * kf * (x + 0.37 * z) / width + phase).cos()
                    })
                    .sum()
            });
            let slope = spectral_slope(&transect_spectrum(&grid), 60.0, 1000.0).unwrap();
            assert!((slope + beta).abs() < 0.25, "β {beta}: slope {slope}");
        }
    }

    #[test]
    fn a_smooth_field_is_steep_and_a_sharp_edged_one_is_not() {
        let (n, pixel) = (256, 10.0);
        let bump = |x: f32, z: f32, r: f32| {
            let d2 = (x - 1280.0).powi(2) + (z - 1280.0).powi(2);
            (-d2 / (r * r)).exp()
        };
        let smooth = grid_of(n, pixel, |x, z| bump(x, z, 300.0));
        let disc = grid_of(n, pixel, |x, z| f32::from(bump(x, z, 300.0) > 0.5));
        let s = spectral_slope(&transect_spectrum(&smooth), 40.0, 400.0).unwrap();
        let d = spectral_slope(&transect_spectrum(&disc), 40.0, 400.0).unwrap();
        assert!(s < -5.0, "smooth: {s}");
        assert!((d + 2.0).abs() < 0.5, "disc: {d}");
    }

    #[test]
    fn discs_have_dimension_one() {
        // Discs of radii 3..30 pixels on a grid: P ∝ A^(1/2).
        let (n, pixel) = (400, 1.0);
        let centres: Vec<(f32, f32, f32)> = (0..12)
            .map(|i| (40.0 + 100.0 * (i % 4) as f32, 60.0 + 130.0 * (i / 4) as f32, 3.0 + 2.5 * i as f32))
            .collect();
        let grid = grid_of(n, pixel, |x, z| {
            f32::from(centres.iter().any(|&(cx, cz, r)| (x - cx).powi(2) + (z - cz).powi(2) < r * r)) * 5.0
        });
        let outlines = cloud_outlines(&grid, 1.0, 9);
        assert_eq!(outlines.clouds.len(), 12);
        let d = outlines.dimension.unwrap();
        assert!((d - 1.0).abs() < 0.08, "{d}");
        // A cloud at the edge is not counted.
        let edge = grid_of(64, 1.0, |x, _| f32::from(x < 10.0) * 5.0);
        assert!(cloud_outlines(&edge, 1.0, 1).clouds.is_empty());
    }

    #[test]
    fn columns_integrate_a_uniform_sphere() {
        // Thresholded model at the centre is 1 over a chord of 2r·(most of it): compare with a
        // direct midpoint sum of the same density.
        let noise = NoiseVolume::new(3);
        let p = Particle::sphere(Vec3::new(500.0, 1500.0, 500.0), 200.0, 1.0);
        let grid = column_optical_depth(
            &[p],
            DensityModel::Thresholded,
            &noise,
            0.01,
            GridSpec { origin: Vec2::ZERO, pixel: 50.0, n: 20 },
            1.0,
        );
        let centre = grid.tau[10 + 20 * 10]; // column at (525, 525)
        let mut direct = 0.0;
        for s in 0..4000 {
            let y = 1300.0 + (s as f32 + 0.5) * 0.1;
            direct += p.density_at(Vec3::new(525.0, y, 525.0), DensityModel::Thresholded, &noise) * 0.1 * 0.01;
        }
        assert!((centre - direct).abs() < 0.02 * direct, "{centre} vs {direct}");
        assert_eq!(grid.tau[0], 0.0);
    }
}
