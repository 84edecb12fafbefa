//! Deterministic tileable 3D value noise, made on the CPU from a seed (no image assets), the CPU
//! twin of the noise texture the particle shaders sample (`particle.wgsl`).
//!
//! As the reference samples' `Create3DNoise` (docs/method.md §1): random values on a 16³ lattice
//! (every 8th texel of a 128³ volume), expanded separably x → y → z with a wrapped 4-point cubic
//! Lagrange interpolant, clamped to [0, 255] and stored as bytes. The samples call `rand()`; here
//! each lattice value is a hash of (seed, lattice index), so the volume depends only on the seed.
//! The samples interpolate in place in the byte array; here the intermediate passes stay in f32
//! and only the final value is rounded, so the volume is quantised once.

use glam::Vec3;

/// Texels per side of the noise volume (method.md §1: 128³ R8_UNORM).
pub const NOISE_SIZE: u32 = 128;
/// Texels between lattice points (method.md §1: a random value on every 8th texel).
pub const LATTICE_STEP: u32 = 8;
/// Lattice points per side: the noise period is 16 lattice cells.
const LATTICE_SIZE: u32 = NOISE_SIZE / LATTICE_STEP;
/// Largest value of a texel; an R8Unorm texture maps it to 1.
const TEXEL_MAX: f32 = 255.0;
/// Frequency ratio of successive octaves of the fractal sum (method.md §1).
pub const OCTAVE_LACUNARITY: f32 = 1.7;

/// A tileable 3D value-noise volume: `size`³ bytes, x fastest, then y, then z (the layout of a
/// 3D texture upload). One texel is one unit of an R8Unorm texture.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NoiseVolume {
    pub size: u32,
    pub data: Vec<u8>,
}

impl NoiseVolume {
    /// The 128³ noise volume of `seed`. The same seed always gives the same bytes.
    #[must_use]
    pub fn new(seed: u32) -> Self {
        let n = NOISE_SIZE as usize;
        let step = LATTICE_STEP as usize;
        let index = |x: usize, y: usize, z: usize| x + n * (y + n * z);
        let mut volume = vec![0.0_f32; n * n * n];
        let seed_key = pcg_hash(seed);
        for z in (0..n).step_by(step) {
            for y in (0..n).step_by(step) {
                for x in (0..n).step_by(step) {
                    let lattice =
                        (x / step + LATTICE_SIZE as usize * (y / step + LATTICE_SIZE as usize * (z / step))) as u32;
                    volume[index(x, y, z)] = lattice_value(seed_key, lattice);
                }
            }
        }
        // x: along the lattice rows (y, z on the lattice), every x.
        for z in (0..n).step_by(step) {
            for y in (0..n).step_by(step) {
                interpolate_axis(&mut volume, |i| index(i, y, z));
            }
        }
        // y: every x, z on the lattice.
        for z in (0..n).step_by(step) {
            for x in 0..n {
                interpolate_axis(&mut volume, |i| index(x, i, z));
            }
        }
        // z: every x and y.
        for y in 0..n {
            for x in 0..n {
                interpolate_axis(&mut volume, |i| index(x, y, i));
            }
        }
        let data = volume.iter().map(|v| v.round().clamp(0.0, TEXEL_MAX) as u8).collect();
        Self { size: NOISE_SIZE, data }
    }

    /// The texel at integer coordinates, wrapped, as an R8Unorm value in [0, 1].
    fn texel(&self, x: i32, y: i32, z: i32) -> f32 {
        let s = self.size as i32;
        let (x, y, z) = (x.rem_euclid(s), y.rem_euclid(s), z.rem_euclid(s));
        f32::from(self.data[(x + s * (y + s * z)) as usize]) / TEXEL_MAX
    }

    /// Trilinear, wrapped fetch at texture coordinates `p` (one period per unit, texel centres at
    /// (i + 0.5)/size), in [0, 1]: what a linear/repeat sampler returns at mip 0 of the R8Unorm
    /// texture, exactly in real arithmetic. GPUs filter with fixed-point weights (8 fractional
    /// bits is common) and may round the result: lavapipe returns multiples of 1/255, within
    /// 1.4/255 of this value.
    #[must_use]
    pub fn sample_trilinear(&self, p: Vec3) -> f32 {
        let t = p * self.size as f32 - Vec3::splat(0.5);
        let base = t.floor();
        let f = t - base;
        let (x0, y0, z0) = (base.x as i32, base.y as i32, base.z as i32);
        let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
        let plane = |z: i32| {
            let row = |y: i32| lerp(self.texel(x0, y, z), self.texel(x0 + 1, y, z), f.x);
            lerp(row(y0), row(y0 + 1), f.y)
        };
        lerp(plane(z0), plane(z0 + 1), f.z)
    }

    /// Fractal sum N(p; f₀, K, a) = Σ_{k<K} a^k·(n(p·f₀·1.7^k) − 0.5) (method.md §1), with n the
    /// trilinear fetch above. Twin of `fractal_noise` in `particle.wgsl`.
    #[must_use]
    pub fn fractal(&self, p: Vec3, f0: f32, octaves: u32, gain: f32) -> f32 {
        let mut sum = 0.0;
        let mut frequency = f0;
        let mut amplitude = 1.0;
        for _ in 0..octaves {
            sum += amplitude * (self.sample_trilinear(p * frequency) - 0.5);
            frequency *= OCTAVE_LACUNARITY;
            amplitude *= gain;
        }
        sum
    }
}

/// Fills one line of the volume (texels `at(0..NOISE_SIZE)`) from its lattice points (every
/// `LATTICE_STEP`-th texel) with the wrapped 4-point cubic Lagrange interpolant through the lattice
/// points −1, 0, 1, 2 around each texel (method.md §1 gives the weights).
fn interpolate_axis(volume: &mut [f32], at: impl Fn(usize) -> usize) {
    let step = LATTICE_STEP as usize;
    let lattice = LATTICE_SIZE as usize;
    let knots: Vec<f32> = (0..lattice).map(|k| volume[at(k * step)]).collect();
    for i in 0..NOISE_SIZE as usize {
        let k = i / step;
        let t = (i % step) as f32 / step as f32;
        let (t2, t3) = (t * t, t * t * t);
        let weights = [
            -t / 3.0 + t2 / 2.0 - t3 / 6.0,
            1.0 - t / 2.0 - t2 + t3 / 2.0,
            t + t2 / 2.0 - t3 / 2.0,
            -t / 6.0 + t3 / 6.0,
        ];
        let knot = |offset: usize| knots[(k + lattice + offset - 1) % lattice];
        volume[at(i)] = (0..4).map(|j| weights[j] * knot(j)).sum();
    }
}

/// The random value in [0, 255] of lattice point `index` for the hashed seed `seed_key`: the top
/// byte of a PCG hash of the two, so neighbouring indices and seeds are uncorrelated.
fn lattice_value(seed_key: u32, index: u32) -> f32 {
    f32::from((pcg_hash(index ^ seed_key) >> 24) as u8)
}

/// The PCG integer hash (RXS-M-XS output of one LCG step; Jarkko and Olano, "Hash Functions for
/// GPU Rendering", JCGT 9(3), 2020, whose tests rank it the best quality-per-cost 1D hash).
fn pcg_hash(input: u32) -> u32 {
    let state = input.wrapping_mul(747_796_405).wrapping_add(2_891_336_453);
    let word = ((state >> ((state >> 28) + 4)) ^ state).wrapping_mul(277_803_737);
    (word >> 22) ^ word
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_volume_other_seed_differs() {
        let a = NoiseVolume::new(7);
        assert_eq!(a, NoiseVolume::new(7));
        let b = NoiseVolume::new(8);
        let differing = a.data.iter().zip(&b.data).filter(|(x, y)| x != y).count();
        assert!(differing > a.data.len() * 9 / 10, "{differing} of {} texels differ", a.data.len());
    }

    #[test]
    fn lattice_points_keep_their_random_values() {
        let noise = NoiseVolume::new(3);
        let key = pcg_hash(3);
        let n = NOISE_SIZE as usize;
        for (x, y, z) in [(0, 0, 0), (8, 16, 120), (120, 64, 8)] {
            let lattice = (x / 8 + 16 * (y / 8 + 16 * (z / 8))) as u32;
            assert_eq!(f32::from(noise.data[x + n * (y + n * z)]), lattice_value(key, lattice));
        }
    }

    #[test]
    fn noise_tiles_with_period_one() {
        let noise = NoiseVolume::new(11);
        for p in [Vec3::new(0.13, 0.71, 0.42), Vec3::new(0.999, 0.001, 0.5), Vec3::new(-0.3, 0.25, 0.8)] {
            let a = noise.sample_trilinear(p);
            for shift in [Vec3::X, Vec3::Y, Vec3::Z, Vec3::splat(-2.0)] {
                assert!((a - noise.sample_trilinear(p + shift)).abs() < 1e-5, "at {p} + {shift}");
            }
        }
    }

    #[test]
    fn trilinear_fetch_hits_texel_centres_and_interpolates() {
        let noise = NoiseVolume::new(5);
        let n = noise.size as f32;
        let centre = |i: f32, j: f32, k: f32| Vec3::new((i + 0.5) / n, (j + 0.5) / n, (k + 0.5) / n);
        assert_eq!(noise.sample_trilinear(centre(3.0, 4.0, 5.0)), noise.texel(3, 4, 5));
        // Halfway between two x-neighbours (across the wrap) is their mean.
        let mid = noise.sample_trilinear(centre(127.5, 9.0, 2.0));
        assert!((mid - 0.5 * (noise.texel(127, 9, 2) + noise.texel(0, 9, 2))).abs() < 1e-6);
    }

    #[test]
    fn noise_is_smooth_and_spans_the_range() {
        let noise = NoiseVolume::new(1);
        let n = NOISE_SIZE as usize;
        let max_step = noise
            .data
            .chunks(n)
            .flat_map(|row| (0..n).map(move |i| (i32::from(row[i]) - i32::from(row[(i + 1) % n])).abs()))
            .max()
            .unwrap();
        // Interpolating 8 texels per lattice cell keeps neighbours close (a white-noise volume
        // would jump by up to 255).
        assert!(max_step < 96, "largest step between x-neighbours {max_step}");
        let mean = noise.data.iter().map(|&v| f64::from(v)).sum::<f64>() / noise.data.len() as f64;
        assert!((mean - 127.5).abs() < 10.0, "mean {mean}");
    }

    #[test]
    fn fractal_sum_is_zero_mean_and_bounded() {
        let noise = NoiseVolume::new(2);
        let bound: f32 = (0..4).map(|k| 0.5 * 0.7_f32.powi(k)).sum();
        let mut sum = 0.0;
        let count = 1000;
        for i in 0..count {
            let p = Vec3::new(i as f32 * 0.137, i as f32 * 0.291, i as f32 * 0.053);
            let v = noise.fractal(p, 0.15, 4, 0.7);
            assert!(v.abs() <= bound + 1e-6);
            sum += v;
        }
        assert!((sum / count as f32).abs() < 0.05, "mean {}", sum / count as f32);
    }
}
