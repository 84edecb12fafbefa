//! A 3D diffusion solve of the light that sunlight scatters into a cloud: the CPU prototype
//! of a grid pass (docs/lighting.md, "Left out, and what would be better"), with the same
//! similarity scaling and boundary conditions as the two-stream slab of [`super::transport`], so
//! that a laterally uniform column reproduces the slab and a finite cloud shows what the slab
//! misses.
//!
//! In the similarity-scaled medium (isotropic scattering, transport extinction
//! `σ_tr = (1 − g) σ`, conservative) the diffuse fluence `φ` per unit sun flux obeys
//! `−∇·(D ∇φ) = σ_tr T` with `D = 1 / (3 σ_tr)` and `T = e^{−s}` the scaled beam (`s` the scaled
//! optical depth toward the sun), and Marshak's condition `φ + 2 D ∂φ/∂n = 0` on the grid's
//! faces. The mean radiance is `φ / 4π`; times π per unit flux it is what
//! [`super::transport::slab_mean_radiance_collimated`] gives.

/// A box of cells, x fastest, then y (up), then z.
#[derive(Debug, Clone)]
pub struct Grid {
    pub res: [usize; 3],
    /// Cell size along each axis, m.
    pub cell: [f32; 3],
    /// Extinction per cell, 1/m.
    pub sigma: Vec<f32>,
    /// Per axis: periodic (a laterally infinite medium) instead of open to vacuum.
    pub periodic: [bool; 3],
}

impl Grid {
    #[must_use]
    pub fn index(&self, x: usize, y: usize, z: usize) -> usize {
        x + self.res[0] * (y + self.res[1] * z)
    }

    fn cells(&self) -> usize {
        self.res.iter().product()
    }

    /// The cell `step` cells from `c` along `axis`: wrapped on a periodic axis, `None` past an
    /// open face.
    fn neighbour(&self, c: [usize; 3], axis: usize, step: i64) -> Option<[usize; 3]> {
        let j = c[axis] as i64 + step;
        let n = self.res[axis] as i64;
        if !self.periodic[axis] && !(0..n).contains(&j) {
            return None;
        }
        let mut cj = c;
        cj[axis] = j.rem_euclid(n) as usize;
        Some(cj)
    }
}

/// The scaled beam `e^{−(1 − g) τ}` at every cell centre, `τ` the optical depth toward the sun
/// (`toward_sun`, unit) to the grid's edge, marched in steps of a quarter of the smallest cell
/// (periodic axes wrap).
#[must_use]
pub fn scaled_beam(grid: &Grid, toward_sun: [f32; 3], mean_cosine: f32) -> Vec<f32> {
    let step = 0.25 * grid.cell.iter().copied().fold(f32::INFINITY, f32::min);
    let extent: Vec<f32> = (0..3).map(|a| grid.res[a] as f32 * grid.cell[a]).collect();
    let mut out = vec![0.0; grid.cells()];
    for z in 0..grid.res[2] {
        for y in 0..grid.res[1] {
            for x in 0..grid.res[0] {
                let mut p =
                    [(x as f32 + 0.5) * grid.cell[0], (y as f32 + 0.5) * grid.cell[1], (z as f32 + 0.5) * grid.cell[2]];
                let mut tau = 0.0;
                // Half a step first: the cell's own half counts from its centre.
                let mut first = true;
                loop {
                    let h = if first { 0.5 * step } else { step };
                    first = false;
                    for a in 0..3 {
                        p[a] += toward_sun[a] * h;
                    }
                    let mut outside = false;
                    let mut c = [0usize; 3];
                    for a in 0..3 {
                        let mut v = p[a];
                        if grid.periodic[a] {
                            v = v.rem_euclid(extent[a]);
                        } else if v < 0.0 || v >= extent[a] {
                            outside = true;
                            break;
                        }
                        c[a] = ((v / grid.cell[a]) as usize).min(grid.res[a] - 1);
                    }
                    if outside {
                        break;
                    }
                    tau += grid.sigma[grid.index(c[0], c[1], c[2])] * h;
                    if tau > 200.0 {
                        break;
                    }
                }
                out[grid.index(x, y, z)] = (-(1.0 - mean_cosine) * tau).exp();
            }
        }
    }
    out
}

/// The diffuse fluence per unit sun flux at every cell, by red-black over-relaxed Gauss-Seidel
/// (`iterations` sweeps), from `beam` ([`scaled_beam`]). Cells of no extinction take a floor of
/// `1e-6`/m, so `D` stays finite. With `limited`, `D` is flux-limited (Larsen's limiter in its
/// sum form, `D = 1 / (3 σ_tr + |∇φ| / φ)`, lagged one sweep): in clear air light then streams at
/// most at the speed of free flight (`|F| ≤ φ`) instead of diffusing through a medium of
/// almost infinite `D`, so clouds apart do not light each other as if they touched.
#[must_use]
pub fn solve(grid: &Grid, beam: &[f32], mean_cosine: f32, iterations: usize, limited: bool) -> Vec<f32> {
    let n = grid.cells();
    let sigma_tr: Vec<f32> = grid.sigma.iter().map(|s| ((1.0 - mean_cosine) * s).max(1e-6)).collect();
    let mut d: Vec<f32> = sigma_tr.iter().map(|s| 1.0 / (3.0 * s)).collect();
    let source: Vec<f32> = (0..n).map(|i| sigma_tr[i] * beam[i]).collect();
    let mut phi = vec![0.0f32; n];
    // Over-relaxation speeds the linear solve; the limited one, whose D follows the fluence, is
    // only stable without it.
    let omega = if limited { 1.0 } else { 1.85 };
    let [nx, ny, nz] = grid.res;
    for _ in 0..iterations {
        if limited {
            limit_diffusion(grid, &phi, &sigma_tr, &mut d);
        }
        for colour in 0..2 {
            for z in 0..nz {
                for y in 0..ny {
                    for x in 0..nx {
                        if (x + y + z) % 2 != colour {
                            continue;
                        }
                        let i = grid.index(x, y, z);
                        let c = [x, y, z];
                        let mut diagonal = 0.0;
                        let mut off = 0.0;
                        for a in 0..3 {
                            let h = grid.cell[a];
                            for dir in [-1i64, 1] {
                                if let Some(cj) = grid.neighbour(c, a, dir) {
                                    let k = grid.index(cj[0], cj[1], cj[2]);
                                    // Face coefficient: the two half cells in series.
                                    let face = 2.0 / (h / d[i] + h / d[k]);
                                    diagonal += face / h;
                                    off += face / h * phi[k];
                                } else {
                                    // Marshak: the flux out of the face is φ / (h / 2D + 2).
                                    diagonal += 1.0 / (h * (0.5 * h / d[i] + 2.0));
                                }
                            }
                        }
                        let target = (source[i] + off) / diagonal;
                        phi[i] = (phi[i] + omega * (target - phi[i])).max(0.0);
                    }
                }
            }
        }
    }
    phi
}

/// Larsen's flux-limited diffusion coefficient from the current fluence (central differences,
/// one-sided at the grid's faces).
fn limit_diffusion(grid: &Grid, phi: &[f32], sigma_tr: &[f32], d: &mut [f32]) {
    let [nx, ny, nz] = grid.res;
    let finest = grid.cell.iter().copied().fold(f32::INFINITY, f32::min);
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                let i = grid.index(x, y, z);
                let c = [x, y, z];
                let mut gradient_squared = 0.0;
                for a in 0..3 {
                    // Past an open face the cell itself stands in: a one-sided difference.
                    let (lo, hi) = (grid.neighbour(c, a, -1), grid.neighbour(c, a, 1));
                    let at = |cj: Option<[usize; 3]>| {
                        let cj = cj.unwrap_or(c);
                        phi[grid.index(cj[0], cj[1], cj[2])]
                    };
                    let span = (usize::from(lo.is_some()) + usize::from(hi.is_some())).max(1) as f32;
                    let g = (at(hi) - at(lo)) / (span * grid.cell[a]);
                    gradient_squared += g * g;
                }
                // |∇φ| / φ no steeper than the grid resolves: where the light has not arrived
                // yet (φ = 0) the cell would otherwise shut itself off for good.
                let ratio = (gradient_squared.sqrt() / phi[i].max(1e-30)).min(1.0 / finest);
                d[i] = 1.0 / (3.0 * sigma_tr[i] + ratio);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::transport::slab_mean_radiance_collimated;
    use super::*;

    const G: f32 = 0.86;

    fn column(cells: usize, sigma: f32, height: f32) -> Grid {
        Grid {
            res: [1, cells, 1],
            cell: [100.0, height / cells as f32, 100.0],
            sigma: vec![sigma; cells],
            periodic: [true, false, true],
        }
    }

    #[test]
    fn a_laterally_uniform_column_is_the_two_stream_slab() {
        // 1 km of cloud at 0.07/m: scaled depth 9.8, sun overhead.
        let grid = column(160, 0.07, 1000.0);
        let beam = scaled_beam(&grid, [0.0, 1.0, 0.0], G);
        let phi = solve(&grid, &beam, G, 4000, false);
        let s_total = (1.0 - G) * 0.07 * 1000.0;
        for y in [0usize, 20, 80, 140, 159] {
            let s_above = s_total * (1.0 - (y as f32 + 0.5) / 160.0);
            let slab = slab_mean_radiance_collimated(s_above, s_total - s_above);
            let grid_j = phi[grid.index(0, y, 0)] / 4.0;
            assert!((grid_j - slab).abs() < 0.03 * slab.max(0.1), "cell {y}: grid {grid_j}, slab {slab}");
        }
    }

    #[test]
    fn a_finite_cloud_holds_less_light_at_its_lit_faces_than_the_slab() {
        // A cube of 1 km at 0.07/m in vacuum, the sun 40 degrees up over +z: its light leaks out
        // of every face, so where sunlight enters, the diffuse light is below the laterally
        // infinite slab's along the same ray (docs/lighting.md gives the figures).
        let n = 24;
        let grid =
            Grid { res: [n, n, n], cell: [1000.0 / n as f32; 3], sigma: vec![0.07; n * n * n], periodic: [false; 3] };
        let e = 40f32.to_radians();
        let sun = [0.0, e.sin(), e.cos()];
        let beam = scaled_beam(&grid, sun, G);
        let away = scaled_beam(&grid, sun.map(|c| -c), G);
        let phi = solve(&grid, &beam, G, 600, false);
        let m = n / 2;
        let cells = [
            ("top", m, n - 1, m),
            ("sunward face", m, m, n - 1),
            ("far face", m, m, 0),
            ("base", m, 0, m),
            ("side", 0, m, m),
        ];
        let mut ratios = Vec::new();
        for (name, x, y, z) in cells {
            let i = grid.index(x, y, z);
            let slab = slab_mean_radiance_collimated(-beam[i].ln(), -away[i].ln());
            let j = phi[i] / 4.0;
            println!("{name}: grid {j:.3}, slab along the sun's ray {slab:.3}");
            ratios.push(j / slab);
        }
        // Every face holds less than the slab says: the lit ones a little, the shaded ones about
        // a third, and the side along the sun's rays, whose column runs deep into the cube
        // while its light escapes sideways, least of all.
        assert!(ratios[0] < 0.9 && ratios[1] < 0.9, "lit faces: {ratios:?}");
        assert!(ratios[2] < 0.6 && ratios[3] < 0.6, "shaded faces: {ratios:?}");
        assert!(ratios[4] < 0.3 && ratios.iter().all(|r| *r > 0.05), "{ratios:?}");
    }

    #[test]
    fn clear_air_around_a_cloud_is_not_a_conductor() {
        // The same cube in a box with 500 m of clear air round it: flux-limited, the cube's faces
        // hold what they hold in vacuum; with plain diffusion the air (D all but infinite) evens
        // the light out between the faces.
        let (inner, margin) = (12usize, 6usize);
        let cell = 1000.0 / inner as f32;
        let e = 40f32.to_radians();
        let sun = [0.0, e.sin(), e.cos()];
        let vacuum = Grid { res: [inner; 3], cell: [cell; 3], sigma: vec![0.07; inner.pow(3)], periodic: [false; 3] };
        let faces = |grid: &Grid, phi: &[f32], o: usize| {
            let m = o + inner / 2;
            let hi = o + inner - 1;
            [(m, hi, m), (m, m, hi), (m, m, o), (m, o, m), (o, m, m)].map(|(x, y, z)| phi[grid.index(x, y, z)] / 4.0)
        };
        let reference = faces(&vacuum, &solve(&vacuum, &scaled_beam(&vacuum, sun, G), G, 400, false), 0);
        let n = inner + 2 * margin;
        let mut boxed = Grid { res: [n; 3], cell: [cell; 3], sigma: vec![0.0; n.pow(3)], periodic: [false; 3] };
        for z in margin..margin + inner {
            for y in margin..margin + inner {
                for x in margin..margin + inner {
                    let i = boxed.index(x, y, z);
                    boxed.sigma[i] = 0.07;
                }
            }
        }
        let beam = scaled_beam(&boxed, sun, G);
        let limited = faces(&boxed, &solve(&boxed, &beam, G, 800, true), margin);
        let plain = faces(&boxed, &solve(&boxed, &beam, G, 800, false), margin);
        for k in 0..5 {
            let r = limited[k] / reference[k];
            assert!(r > 0.85 && r < 1.2, "face {k}: limited {} against vacuum {}", limited[k], reference[k]);
            assert!(plain[k] < 0.6 * reference[k], "face {k}: plain {} against vacuum {}", plain[k], reference[k]);
        }
    }
}
