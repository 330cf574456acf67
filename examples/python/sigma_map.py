#!/usr/bin/env python3
"""Local sigma over the (theta_h, theta_d) plane of a two-lobe material, and f along theta_h with
two local Gaussians, in the manner of Holzschuch et al.'s Figure 2 (MERL nickel approximated by
two local Gaussians). The material is a mixture of a sharp and a broad Beckmann lobe over nickel-
like Fresnel: near the peak the sharp lobe rules and sigma is its alpha; in the tail the broad
lobe takes over and sigma grows towards its alpha. Any description of docs/materials.md works
(--material), a MERL table included ({"type": "merl", "path": "nickel.binary"}).

    PYTHONPATH=build/ci/python python3 examples/python/sigma_map.py --output docs/python_sigma_map.png

Needs NumPy and matplotlib (Debian: python3-numpy, python3-matplotlib) and the module localsigma
(docs/python.md)."""

import argparse
import json
import math

import numpy as np

import localsigma as ls

TWO_LOBES = {
    "type": "mix",
    "lobes": [
        {"weight": 0.5, "bsdf": {"type": "beckmann", "alpha": 0.04, "fresnel": {"type": "conductor", "preset": "copper"}}},
        {"weight": 0.5, "bsdf": {"type": "beckmann", "alpha": 0.3, "fresnel": {"type": "conductor", "preset": "copper"}}},
    ],
}
LUMINANCE = np.array([0.2126, 0.7152, 0.0722])


def directions(theta_h, theta_d, phi_d=math.pi / 2):
    """(wi, wo) at phi_h = 0 from Rusinkiewicz angles (radians), broadcast against each other."""
    th, td = np.broadcast_arrays(np.asarray(theta_h, float), np.asarray(theta_d, float))
    d = np.stack([np.sin(td) * np.cos(phi_d), np.sin(td) * np.sin(phi_d), np.cos(td)], axis=-1)
    c, s = np.cos(th)[..., None], np.sin(th)[..., None]
    wi = np.concatenate([c * d[..., :1] + s * d[..., 2:], d[..., 1:2], -s * d[..., :1] + c * d[..., 2:]], axis=-1)
    h = np.stack([np.sin(th), np.zeros_like(th), np.cos(th)], axis=-1)
    wo = 2 * np.sum(wi * h, axis=-1, keepdims=True) * h - wi
    return wi, wo


def sigma_map(material, n_h=181, n_d=91, theta_max=80.0):
    """theta_h, theta_d grids (degrees) and the local sigma on them (NaN where there is none)."""
    th = np.radians(np.linspace(0, theta_max, n_h))
    td = np.radians(np.linspace(0, 80, n_d))
    wi, wo = directions(th[None, :], td[:, None])
    r = material.local_sigma(wi, wo)
    return np.degrees(th), np.degrees(td), np.where(r.ok, r.sigma, np.nan)


def responsible_lobes(material, n_h=181, n_d=91, theta_max=80.0):
    """The responsible lobe's nominal roughness (lobe_roughness) on the same grid as sigma_map."""
    th = np.radians(np.linspace(0, theta_max, n_h))
    td = np.radians(np.linspace(0, 80, n_d))
    return material.lobe_roughness(*directions(th[None, :], td[:, None]))


def local_gaussian(material, theta_h_anchor, theta_d, theta_h):
    """f (luminance) along theta_h at theta_d, and the local Gaussian fitted at theta_h_anchor,
    written back from the slope measure: f ~ k exp(-t^2/sigma^2) / cos^4(theta_h)."""
    r = material.local_sigma(*directions(theta_h_anchor, theta_d))
    t = np.tan(theta_h)
    return float(r.sigma), float(r.k) * np.exp(-(t**2) / float(r.sigma) ** 2) * (1 + t**2) ** 2


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--material", help="a JSON material description (default: the two-lobe mixture)")
    ap.add_argument("--theta-d", type=float, default=20.0, help="theta_d of the f panel, degrees [20]")
    ap.add_argument("--anchors", type=float, nargs=2, default=[2.0, 30.0], help="theta_h of the two Gaussians [2 30]")
    ap.add_argument("--theta-max", type=float, default=80.0, help="largest theta_h of the map, degrees [80]")
    ap.add_argument("--lobe-boundaries", action="store_true", help="draw where the responsible lobe changes")
    ap.add_argument("--output", default="sigma_map.png")
    args = ap.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    material = ls.material(json.loads(args.material) if args.material else TWO_LOBES)
    th, td, sig = sigma_map(material, theta_max=args.theta_max)

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    im = a.pcolormesh(th, td, sig, shading="auto", norm=LogNorm(vmin=np.nanmin(sig), vmax=np.nanmax(sig)), cmap="viridis")
    fig.colorbar(im, ax=a, label="local σ")
    if args.lobe_boundaries:
        lobe = responsible_lobes(material, theta_max=args.theta_max)
        values = np.unique(lobe)
        ids = np.searchsorted(values, lobe)
        if len(values) > 1:
            a.contour(th, td, ids, levels=np.arange(len(values) - 1) + 0.5, colors="white", linewidths=1.2)
        for k, v in enumerate(values):  # label each region at its largest extent in theta_h
            rows, cols = np.nonzero(ids == k)
            r = rows[len(rows) // 2]
            c = int(np.median(cols[rows == r]))
            edge = "left" if c < len(th) // 10 else "center"  # (a region at the left edge: start the label there)
            a.text(th[c], td[r], f"lobe α {v:g}", color="white", fontsize=8, ha=edge)
    a.set_xlabel("θh (degrees)")
    a.set_ylabel("θd (degrees)")
    a.set_title("local Beckmann roughness σ(θh, θd), φd = 90°")

    theta_d = math.radians(args.theta_d)
    grid = np.radians(np.linspace(0, min(60.0, args.theta_max), 601))
    f = material.eval(*directions(grid, theta_d)) @ LUMINANCE
    b.semilogy(np.degrees(grid), f, "k", lw=2, label="f (luminance)")
    for anchor, colour in zip(args.anchors, ("tab:blue", "tab:orange")):
        s, g = local_gaussian(material, math.radians(anchor), theta_d, grid)
        b.semilogy(np.degrees(grid), g, "--", color=colour, label=f"local Gaussian at θh = {anchor:g}°: σ = {s:.3f}")
        b.axvline(anchor, color=colour, lw=0.8, alpha=0.5)
    b.set_ylim(max(f.min(), f.max() * 1e-6), f.max() * 3)
    b.set_xlabel("θh (degrees)")
    b.set_ylabel("f (1/sr)")
    b.set_title(f"f along θh at θd = {args.theta_d:g}°, and two local Gaussians")
    b.legend(fontsize=8)
    fig.savefig(args.output, dpi=110)
    print(f"sigma_map.py: wrote {args.output}; sigma from {np.nanmin(sig):.4g} to {np.nanmax(sig):.4g}")


if __name__ == "__main__":
    main()
