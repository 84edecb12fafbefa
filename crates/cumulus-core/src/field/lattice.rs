//! The camera-centred ring lattice (Yusov 2014, "Particle generation"; method.md §4): concentric
//! square rings of world-anchored cells, the cell size doubling from ring to ring, each ring
//! leaving a hole that the ring inside it covers with an overlap band, and the LOD morph weights
//! that cross-fade the particles of two rings across that band.

use glam::{IVec2, Vec2};

/// Cells on each side of a ring's inner part that overlap the next ring (method.md §4: 4).
pub const EXTENSION: u32 = 4;

/// Ring geometry of one cloud layer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lattice {
    /// Number of rings, innermost first.
    pub rings: u32,
    /// Cells across the part of a ring the next ring does not cover (a multiple of 4).
    pub inner: u32,
    /// Particles per cell.
    pub layers: u32,
    /// Cell size of ring 0, metres.
    pub cell_size: f32,
}

impl Lattice {
    /// Cells across a ring: the inner part and the overlap band on both sides.
    #[must_use]
    pub fn dim(&self) -> u32 {
        self.inner + 2 * EXTENSION
    }

    /// Cell size of `ring`, metres: s_r = s_0 · 2^r.
    #[must_use]
    pub fn step(&self, ring: u32) -> f32 {
        self.cell_size * (1u32 << ring) as f32
    }

    /// Range of cell indices (per axis) of the hole in rings > 0: the cells the inner ring
    /// covers, `[EXT + inner/4, EXT + 3·inner/4)`, leaving 2·EXT/2 coarse cells of overlap.
    #[must_use]
    pub fn hole(&self) -> std::ops::Range<u32> {
        EXTENSION + self.inner / 4..EXTENSION + 3 * self.inner / 4
    }

    /// Whether cell (i, j) of `ring` lies in the hole the inner ring covers.
    #[must_use]
    pub fn in_hole(&self, ring: u32, i: u32, j: u32) -> bool {
        let hole = self.hole();
        ring > 0 && hole.contains(&i) && hole.contains(&j)
    }

    /// Cells of `ring`: dim² for ring 0, dim² − (inner/2)² for the others.
    #[must_use]
    pub fn cells_in_ring(&self, ring: u32) -> u32 {
        let d = self.dim();
        let hole = if ring > 0 { self.inner / 2 } else { 0 };
        d * d - hole * hole
    }

    /// Cells of every ring.
    #[must_use]
    pub fn cells(&self) -> u32 {
        (0..self.rings).map(|r| self.cells_in_ring(r)).sum()
    }

    /// Particle slots: cells × layers (the capacity of the particle buffer).
    #[must_use]
    pub fn slots(&self) -> u32 {
        self.cells() * self.layers
    }

    /// Half-width of the outermost ring's square around the camera, metres: the field's reach.
    #[must_use]
    pub fn reach(&self) -> f32 {
        0.5 * self.dim() as f32 * self.step(self.rings - 1)
    }

    /// The world cell index of cell (i, j) of `ring` for a camera at `camera` (x, z): the grid is
    /// centred on the camera's cell, so it moves by whole cells and every cell stays where it is
    /// in the world. `floor(x + 0.5)` rounds the same way on the CPU and in WGSL.
    #[must_use]
    pub fn cell(&self, ring: u32, i: u32, j: u32, camera: Vec2) -> IVec2 {
        let snapped = (camera / self.step(ring) + Vec2::splat(0.5)).floor().as_ivec2();
        snapped + IVec2::new(i as i32, j as i32) - IVec2::splat((self.dim() / 2) as i32)
    }

    /// Centre (x, z) of world cell `cell` of `ring`, metres.
    #[must_use]
    pub fn centre(&self, ring: u32, cell: IVec2) -> Vec2 {
        (cell.as_vec2() + Vec2::splat(0.5)) * self.step(ring)
    }

    /// Weight that fades ring `ring` out toward its outer edge, at Chebyshev distance `d` from the
    /// camera: 1 inside, 0 beyond `(inner/2 + EXT − 1)·s_r` (the outermost cells, which appear and
    /// disappear as the grid snaps, always weigh 0), linear over `(EXT − 1)·s_r`.
    #[must_use]
    pub fn outer_weight(&self, ring: u32, d: f32) -> f32 {
        let s = self.step(ring);
        let edge = (self.inner / 2 + EXTENSION - 1) as f32 * s;
        ((edge - d) / ((EXTENSION - 1) as f32 * s)).clamp(0.0, 1.0)
    }

    /// LOD morph weight of a particle of `ring` at `centre` (x, z) for a camera at `camera`: the
    /// ring's outer fade times, for r > 0, one minus the inner ring's, so that where two rings
    /// cross-fade their weights sum to one. Both come from the exact camera position, so they
    /// change continuously as it moves. The hole's cells (all within `inner/4 · s_r` of the
    /// camera) weigh 0, so the hole's snapping never shows.
    #[must_use]
    pub fn morph(&self, ring: u32, centre: Vec2, camera: Vec2) -> f32 {
        let offset = (centre - camera).abs();
        let d = offset.x.max(offset.y);
        let inner = if ring > 0 { 1.0 - self.outer_weight(ring - 1, d) } else { 1.0 };
        self.outer_weight(ring, d) * inner
    }

    /// Particle id: i | j << 12 | ring << 24 | layer << 28 (method.md §4).
    #[must_use]
    pub fn id(ring: u32, i: u32, j: u32, layer: u32) -> u32 {
        i | j << 12 | ring << 24 | layer << 28
    }

    /// (ring, i, j, layer) of a particle id.
    #[must_use]
    pub fn unpack_id(id: u32) -> (u32, u32, u32, u32) {
        ((id >> 24) & 0xf, id & 0xfff, (id >> 12) & 0xfff, id >> 28)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lattice() -> Lattice {
        Lattice { rings: 4, inner: 128, layers: 4, cell_size: 183.8 }
    }

    #[test]
    fn counts_match_the_method() {
        // method.md §4: 18,496 cells in ring 0 and 14,400 in each other ring; 61,696 for 4 rings.
        let l = lattice();
        assert_eq!(l.dim(), 136);
        assert_eq!(l.cells_in_ring(0), 18_496);
        assert_eq!(l.cells_in_ring(1), 14_400);
        assert_eq!(l.cells(), 61_696);
        assert_eq!(l.slots(), 246_784);
        let counted: u32 =
            (0..l.dim()).flat_map(|i| (0..l.dim()).map(move |j| (i, j))).filter(|&(i, j)| !l.in_hole(2, i, j)).count()
                as u32;
        assert_eq!(counted, l.cells_in_ring(2));
    }

    #[test]
    fn cells_are_world_anchored() {
        let l = lattice();
        let a = l.centre(1, l.cell(1, 10, 20, Vec2::new(100.0, -50.0)));
        // The camera moves by exactly one ring-1 cell in x: the same world cell is one index over.
        let s = l.step(1);
        let b = l.centre(1, l.cell(1, 9, 20, Vec2::new(100.0 + s, -50.0)));
        assert!((a - b).length() < 1e-3, "{a} vs {b}");
    }

    #[test]
    fn morph_weights_cross_fade_to_one() {
        let l = lattice();
        let camera = Vec2::new(37.0, -12.0);
        for r in 1..l.rings {
            // Along a line through the overlap band, the inner ring's outer weight and this
            // ring's inner weight sum to one.
            for k in 0..200 {
                let d = l.step(r) * (l.inner as f32 / 4.0 + 2.0 * k as f32 / 200.0 * EXTENSION as f32);
                let p = camera + Vec2::new(d, 0.3 * d);
                let inner = l.morph(r - 1, p, camera);
                let outer = l.morph(r, p, camera);
                if l.outer_weight(r, d) == 1.0 {
                    assert!((inner + outer - 1.0).abs() < 1e-5, "ring {r}, d {d}: {inner} + {outer}");
                }
            }
        }
    }

    #[test]
    fn hole_cells_weigh_nothing() {
        let l = lattice();
        for camera in [Vec2::ZERO, Vec2::new(0.49, 0.49) * l.step(3), Vec2::new(-0.5, 0.3) * l.step(3)] {
            for r in 1..l.rings {
                for i in l.hole() {
                    for j in l.hole() {
                        let c = l.centre(r, l.cell(r, i, j, camera));
                        assert!(l.morph(r, c, camera) < 1e-5, "ring {r} cell {i},{j}");
                    }
                }
                // Edge cells of the ring, which appear and disappear as the grid snaps, weigh nothing.
                let c = l.centre(r, l.cell(r, 0, l.dim() / 2, camera));
                // (Zero but for rounding: the camera may sit exactly on a snapping boundary.)
                assert!(l.morph(r, c, camera) < 1e-5);
            }
        }
    }
}
