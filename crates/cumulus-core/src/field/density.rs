//! The summed density field of a particle set: what the particles stand for as one medium. Each
//! particle contributes the reference particle's density (`particle::density`, in its own
//! unit-sphere space) times its density scale and morph weight; overlapping particles add. The
//! reference path tracer and `cumulus export --volume` read the field through this module.

use super::generate::Particle;
use crate::noise::NoiseVolume;
use crate::particle;
use crate::scene::DensityModel;
use glam::{Quat, Vec3};
use rayon::prelude::*;

impl Particle {
    /// Point `p` (world) in the particle's unit-sphere space.
    #[must_use]
    pub fn to_local(&self, p: Vec3) -> Vec3 {
        let rotation = Quat::from_array(self.rotation);
        rotation.inverse() * (p - Vec3::from(self.center)) / Vec3::from(self.semi_axes)
    }

    /// This particle's density at world point `p` (0 outside it), before the layer's extinction.
    #[must_use]
    pub fn density_at(&self, p: Vec3, model: DensityModel, noise: &NoiseVolume) -> f32 {
        let q = self.to_local(p);
        if q.length_squared() >= 1.0 {
            return 0.0;
        }
        particle::density(model, q, noise) * self.density * self.morph
    }
}

/// An axis-aligned box, world metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    pub min: Vec3,
    pub max: Vec3,
}

/// The field sampled at voxel centres of `res` voxels over `bounds`, x fastest, then y, then z.
#[must_use]
pub fn voxelise(
    particles: &[Particle],
    model: DensityModel,
    noise: &NoiseVolume,
    bounds: Bounds,
    res: [u32; 3],
) -> Vec<f32> {
    let [nx, ny, nz] = res.map(|n| n as usize);
    let voxel = (bounds.max - bounds.min) / Vec3::new(nx as f32, ny as f32, nz as f32);
    let centre = |i: usize, j: usize, k: usize| bounds.min + (Vec3::new(i as f32, j as f32, k as f32) + 0.5) * voxel;
    // Index range of voxel centres within [lo, hi] along one axis.
    let span = |lo: f32, hi: f32, axis: usize, n: usize| {
        let first = ((lo - bounds.min[axis]) / voxel[axis] - 0.5).ceil().max(0.0) as usize;
        let last = (((hi - bounds.min[axis]) / voxel[axis] - 0.5).floor() + 1.0).clamp(0.0, n as f32) as usize;
        first..last.max(first)
    };
    let mut data = vec![0.0f32; nx * ny * nz];
    data.par_chunks_mut(nx * ny).enumerate().for_each(|(k, slab)| {
        let z = centre(0, 0, k).z;
        for p in particles {
            let (c, r) = (Vec3::from(p.center), p.radius());
            if (z - c.z).abs() >= r {
                continue;
            }
            for j in span(c.y - r, c.y + r, 1, ny) {
                for i in span(c.x - r, c.x + r, 0, nx) {
                    slab[i + nx * j] += p.density_at(centre(i, j, k), model, noise);
                }
            }
        }
    });
    data
}

/// A Mitsuba grid volume (`.vol`): "VOL", version 3, encoding 1 (float32), resolution, 1
/// channel, the bounding box, then the values x fastest, all little-endian.
#[must_use]
pub fn encode_mitsuba_vol(values: &[f32], res: [u32; 3], bounds: Bounds) -> Vec<u8> {
    let mut out = Vec::with_capacity(48 + 4 * values.len());
    out.extend_from_slice(b"VOL");
    out.push(3);
    out.extend_from_slice(&1i32.to_le_bytes());
    for n in res {
        out.extend_from_slice(&(n as i32).to_le_bytes());
    }
    out.extend_from_slice(&1i32.to_le_bytes());
    for v in bounds.min.to_array().into_iter().chain(bounds.max.to_array()) {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for v in values {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sphere(center: Vec3, radius: f32, density: f32) -> Particle {
        Particle::sphere(center, radius, density)
    }

    #[test]
    fn voxels_add_overlapping_particles() {
        let noise = NoiseVolume::new(1);
        let a = sphere(Vec3::ZERO, 100.0, 0.5);
        let b = sphere(Vec3::new(10.0, 0.0, 0.0), 100.0, 0.25);
        let bounds = Bounds { min: Vec3::splat(-200.0), max: Vec3::splat(200.0) };
        let res = [8, 8, 8];
        let both = voxelise(&[a, b], DensityModel::Pyroclastic, &noise, bounds, res);
        let one = voxelise(&[a], DensityModel::Pyroclastic, &noise, bounds, res);
        let other = voxelise(&[b], DensityModel::Pyroclastic, &noise, bounds, res);
        for i in 0..both.len() {
            assert!((both[i] - one[i] - other[i]).abs() < 1e-6);
        }
        // The voxel at (25, 25, 25) is in both; the corner voxel in neither.
        let centre = 4 + 8 * (4 + 8 * 4);
        assert!((both[centre] - 0.75).abs() < 1e-6, "{}", both[centre]);
        assert_eq!(both[0], 0.0);
    }

    #[test]
    fn vol_header_is_mitsubas() {
        let bytes = encode_mitsuba_vol(&[1.0, 2.0], [2, 1, 1], Bounds { min: Vec3::ZERO, max: Vec3::ONE });
        assert_eq!(&bytes[..4], b"VOL\x03");
        assert_eq!(i32::from_le_bytes(bytes[4..8].try_into().unwrap()), 1);
        assert_eq!(i32::from_le_bytes(bytes[8..12].try_into().unwrap()), 2);
        assert_eq!(i32::from_le_bytes(bytes[20..24].try_into().unwrap()), 1);
        assert_eq!(f32::from_le_bytes(bytes[36..40].try_into().unwrap()), 1.0);
        assert_eq!(bytes.len(), 48 + 8);
        assert_eq!(f32::from_le_bytes(bytes[52..56].try_into().unwrap()), 2.0);
    }
}
