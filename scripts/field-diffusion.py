#!/usr/bin/env python3
"""The 3D diffusion of sunlight through an exported cloud field against the one-column slab.

Reads a density grid written by `cumulus export --volume FILE.vol --box ... --res N` (Mitsuba
.vol, x fastest, y up) and solves the same flux-limited, similarity-scaled diffusion as
`cumulus_core::field::diffusion` (red-black Gauss-Seidel, Marshak faces, Larsen's limiter with
|grad phi| / phi capped at one per cell). It then compares, over cloud cells one cell inside the
clouds' surface, the 3D solve's mean radiance with the two-stream slab along the sun's ray
through the same cell, raw and as the renderer takes it (nearness-weighted depths, far cloud
screening: field::transport::particle_light with the particle's own share added back), by the
orientation of the cloud surface. docs/lighting.md quotes its output.

usage: scripts/field-diffusion.py FILE.vol [--extinction 0.07] [--g 0.86]
       [--sun-elevation 40] [--sun-azimuth 150] [--layer 1000] [--iterations 600]
needs numpy.
"""
import argparse
import struct
import sys

import numpy as np


def load_vol(path):
    raw = open(path, "rb").read()
    if raw[:3] != b"VOL":
        sys.exit(f"{path}: not a Mitsuba .vol file")
    nx, ny, nz = struct.unpack("<3i", raw[8:20])
    bounds = struct.unpack("<6f", raw[24:48])
    values = np.frombuffer(raw[48:], dtype=np.float32)
    if values.size != nx * ny * nz:
        sys.exit(f"{path}: {values.size} values for {nx}x{ny}x{nz} voxels")
    cell = np.array([(bounds[3] - bounds[0]) / nx, (bounds[4] - bounds[1]) / ny, (bounds[5] - bounds[2]) / nz])
    return values.reshape(nz, ny, nx).astype(np.float64), cell


def march(sigma, cell, direction, nearness=None, step=25.0):
    """Optical depth from each cell centre along `direction` to the grid's edge; with
    `nearness` (m), each chord weighted by 1 / (1 + (t / L)^2) at distance t."""
    nz, ny, nx = sigma.shape
    z, y, x = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing="ij")
    p = [(x + 0.5) * cell[0], (y + 0.5) * cell[1], (z + 0.5) * cell[2]]
    tau = np.zeros_like(sigma)
    alive = np.ones(sigma.shape, bool)
    t = 0.0
    for i in range(100000):
        h = 0.5 * step if i == 0 else step
        p = [p[a] + direction[a] * h for a in range(3)]
        ix, iy, iz = (np.floor(p[a] / cell[a]).astype(int) for a in range(3))
        alive &= (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny) & (iz >= 0) & (iz < nz)
        if not alive.any():
            break
        weight = 1.0 if nearness is None else 1.0 / (1.0 + (t / nearness) ** 2)
        tau[alive] += sigma[iz[alive], iy[alive], ix[alive]] * h * weight
        t += h
    return tau


def solve(sigma_tr, source, cell, iterations):
    """Flux-limited diffusion: the fluence per unit sun flux."""
    nz, ny, nx = sigma_tr.shape
    z, y, x = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing="ij")
    colour = (x + y + z) % 2
    finest = cell.min()
    phi = np.zeros_like(sigma_tr)
    for _ in range(iterations):
        grad = [np.gradient(phi, cell[a], axis=2 - a) for a in range(3)]
        ratio = np.minimum(np.sqrt(sum(g * g for g in grad)) / np.maximum(phi, 1e-30), 1.0 / finest)
        d = 1.0 / (3.0 * sigma_tr + ratio)
        for c in (0, 1):
            diagonal = np.zeros_like(phi)
            off = np.zeros_like(phi)
            for a in range(3):
                axis, h = 2 - a, cell[a]
                for shift in (1, -1):
                    edge = np.zeros(phi.shape, bool)
                    index = [slice(None)] * 3
                    index[axis] = 0 if shift == 1 else -1
                    edge[tuple(index)] = True
                    face = 2.0 / (h / d + h / np.roll(d, shift, axis=axis))
                    coefficient = np.where(edge, 1.0 / (h * (0.5 * h / d + 2.0)), face / h)
                    diagonal += coefficient
                    off += np.where(edge, 0.0, coefficient * np.roll(phi, shift, axis=axis))
            m = colour == c
            phi[m] = np.maximum((source[m] + off[m]) / diagonal[m], 0.0)
    return phi


def collimated(s_above, s_below):
    s = s_above + s_below
    return 0.25 * (5 - (5 - np.exp(-s)) * (s_above + 2 / 3) / (s + 4 / 3) - 3 * np.exp(-s_above))


def diffuse(s_above, s_below):
    return (s_below + 2 / 3) / (s_above + s_below + 4 / 3)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("vol")
    ap.add_argument("--extinction", type=float, default=0.07)
    ap.add_argument("--g", type=float, default=0.86)
    ap.add_argument("--sun-elevation", type=float, default=40.0)
    ap.add_argument("--sun-azimuth", type=float, default=150.0)
    ap.add_argument("--layer", type=float, default=1000.0, help="nearness length L, m")
    ap.add_argument("--iterations", type=int, default=600)
    args = ap.parse_args()
    values, cell = load_vol(args.vol)
    sigma = args.extinction * values
    k = 1.0 - args.g
    el, az = np.radians(args.sun_elevation), np.radians(args.sun_azimuth)
    # World frame: x east, y up, z south; azimuth clockwise from north.
    sun = np.array([np.sin(az) * np.cos(el), np.sin(el), -np.cos(az) * np.cos(el)])
    up, down = march(sigma, cell, sun), march(sigma, cell, -sun)
    near_up, near_down = march(sigma, cell, sun, args.layer), march(sigma, cell, -sun, args.layer)
    sigma_tr = np.maximum(k * sigma, 1e-6)
    phi = solve(sigma_tr, sigma_tr * np.exp(-k * up), cell, args.iterations)
    mean_3d = phi / 4.0
    slab = collimated(k * up, k * down)
    far = k * np.maximum(up - near_up, 0.0)
    incident = (5 / 3 - (1 / 3) * np.exp(-far)) / (4 / 3 + far)
    screened = np.exp(-far)
    renderer = screened * collimated(k * near_up, k * near_down) + (incident - screened) * diffuse(
        k * near_up, k * near_down
    )
    # Cells one inside the surface: cloud, not next to air, next to a cell that is.
    cloud = values > 0.05

    def next_to(mask):
        out = np.zeros(mask.shape, bool)
        for axis in range(3):
            for shift in (1, -1):
                out |= np.roll(mask, shift, axis=axis)
        return out

    surface = cloud & next_to(~cloud)
    inner = cloud & ~surface & next_to(surface)
    for axis in range(3):
        index = [slice(None)] * 3
        for end in (slice(0, 2), slice(-2, None)):
            index[axis] = end
            inner[tuple(index)] = False
    grad = [np.gradient(sigma, cell[a], axis=2 - a) for a in range(3)]
    norm = np.sqrt(sum(g * g for g in grad)) + 1e-12
    toward_sun = -sum(grad[a] * sun[a] for a in range(3)) / norm
    upward = -grad[1] / norm
    print(f"{args.vol}: {values.shape[2]}x{values.shape[1]}x{values.shape[0]} cells of {cell[0]:.0f} m, "
          f"{inner.sum()} cells one inside the clouds' surface")
    print("| surface | cells | 3D diffusion | slab along the sun's ray | as the renderer takes it | 3D / renderer (quartiles) |")
    print("|---|---|---|---|---|---|")
    classes = [
        ("facing the sun", toward_sun > 0.5),
        ("along the sun's rays", np.abs(toward_sun) < 0.3),
        ("away from the sun", toward_sun < -0.5),
        ("bases", upward < -0.7),
        ("tops", upward > 0.7),
    ]
    for name, m in classes:
        m = m & inner
        r = mean_3d[m] / np.maximum(renderer[m], 1e-6)
        print(f"| {name} | {m.sum()} | {np.median(mean_3d[m]):.3f} | {np.median(slab[m]):.3f} | "
              f"{np.median(renderer[m]):.3f} | {np.median(r):.2f} ({np.quantile(r, .25):.2f}-{np.quantile(r, .75):.2f}) |")


if __name__ == "__main__":
    main()
