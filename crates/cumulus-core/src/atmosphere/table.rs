//! [`Table`]: a 2D grid of RGB values sampled like a GPU texture, the model's cache.

use glam::{DVec2, DVec3};
use rayon::prelude::*;

/// RGB values at the texel centres of a 2D grid, sampled like a GPU texture with a linear filter
/// and clamp-to-edge addressing. The model's caches are tables.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    pub(super) size: [u32; 2],
    pub(super) texels: Vec<DVec3>,
}

impl Table {
    /// A table of `size[0] * size[1]` texels, row by row from `v = 0` (as a GPU texture is read
    /// back).
    ///
    /// # Panics
    /// If the number of texels does not match the size.
    pub fn new(size: [u32; 2], texels: Vec<DVec3>) -> Self {
        assert_eq!(texels.len(), (size[0] * size[1]) as usize, "texel count of a {size:?} table");
        Self { size, texels }
    }

    /// Evaluates `f` at every texel centre, `uv` in (0, 1)^2, rows shared among the cores.
    pub(super) fn build(size: [u32; 2], f: impl Fn(DVec2) -> DVec3 + Sync) -> Self {
        let [w, h] = size;
        let row = |y: u32| -> Vec<DVec3> {
            (0..w)
                .map(|x| f(DVec2::new((f64::from(x) + 0.5) / f64::from(w), (f64::from(y) + 0.5) / f64::from(h))))
                .collect()
        };
        // A table is built on first use, which can come from inside a caller's parallel loop (the
        // reference renderer's sky table). A rayon worker waiting for the rows would meanwhile
        // take on the caller's other iterations, which wait for this same table: a deadlock. So
        // the rows run on a pool of their own, entered from a thread that belongs to no pool.
        let pool = rayon::ThreadPoolBuilder::new().build().expect("thread pool for a table's rows");
        let rows: Vec<Vec<DVec3>> = std::thread::scope(|s| {
            s.spawn(|| pool.install(|| (0..h).into_par_iter().map(&row).collect())).join().expect("table rows")
        });
        // `collect` keeps the rows in order of `y`.
        Self { size, texels: rows.concat() }
    }

    /// `[width, height]` in texels.
    pub fn size(&self) -> [u32; 2] {
        self.size
    }

    /// The value at texel `(x, y)`.
    pub fn texel(&self, x: u32, y: u32) -> DVec3 {
        self.texels[(y * self.size[0] + x) as usize]
    }

    /// Bilinear sample at `uv` (texel centres at `(i + 0.5) / n`), clamped to the edge texels.
    pub fn sample(&self, uv: DVec2) -> DVec3 {
        // Lower texel index and weight of the upper one along an axis of n texels.
        let axis = |u: f64, n: u32| -> (u32, f64) {
            let x = (u * f64::from(n) - 0.5).clamp(0.0, f64::from(n - 1));
            let i = (x.floor() as u32).min(n.saturating_sub(2));
            (i, x - f64::from(i))
        };
        let [w, h] = self.size;
        let (x0, fx) = axis(uv.x, w);
        let (y0, fy) = axis(uv.y, h);
        let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
        let bottom = self.texel(x0, y0).lerp(self.texel(x1, y0), fx);
        let top = self.texel(x0, y1).lerp(self.texel(x1, y1), fx);
        bottom.lerp(top, fy)
    }
}
