"""Shared helpers of the Python module's tests (python/tests/)."""

import math

import numpy as np
import pytest


def directions_from_angles(theta_h, phi_h, theta_d, phi_d):
    """(wi, wo) from Rusinkiewicz half/difference angles (radians), as arrays (..., 3).

    Written from the definition (Rusinkiewicz 1998), independently of the library's
    core/half_vector.hpp: the difference vector d = (sin td cos pd, sin td sin pd, cos td) is
    rotated by theta_h about y, then by phi_h about z; wi = that, wo = its reflection about h."""
    th, ph, td, pd = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (theta_h, phi_h, theta_d, phi_d)))
    d = np.stack([np.sin(td) * np.cos(pd), np.sin(td) * np.sin(pd), np.cos(td)], axis=-1)

    def rot_y(v, a):
        c, s = np.cos(a), np.sin(a)
        return np.stack([c * v[..., 0] + s * v[..., 2], v[..., 1], -s * v[..., 0] + c * v[..., 2]], axis=-1)

    def rot_z(v, a):
        c, s = np.cos(a), np.sin(a)
        return np.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1], v[..., 2]], axis=-1)

    wi = rot_z(rot_y(d, th), ph)
    h = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], axis=-1)
    wo = 2 * np.sum(wi * h, axis=-1, keepdims=True) * h - wi
    return wi, wo


def random_configurations(n, seed, max_theta_h=1.2, max_theta_d=1.2):
    """n configurations above the horizon (both z > 0.05), from a fixed seed."""
    rng = np.random.default_rng(seed)
    wis, wos = [], []
    while sum(len(w) for w in wis) < n:
        wi, wo = directions_from_angles(
            rng.uniform(0.01, max_theta_h, n),
            rng.uniform(0, 2 * math.pi, n),
            rng.uniform(0, max_theta_d, n),
            rng.uniform(0, 2 * math.pi, n),
        )
        keep = (wi[:, 2] > 0.05) & (wo[:, 2] > 0.05)
        wis.append(wi[keep])
        wos.append(wo[keep])
    return np.concatenate(wis)[:n], np.concatenate(wos)[:n]


@pytest.fixture
def configs():
    return random_configurations(256, seed=7)
