"""The HSLT helpers against their definitions (docs/hslt.md), written out in NumPy here."""

import math

import numpy as np
import pytest

import localsigma as ls
from conftest import random_configurations


def test_half_vector_slope_is_the_slope_of_the_half_vector(configs):
    wi, wo = configs
    h, ok = ls.half_vector_slope(wi, wo)
    assert h.shape == (256, 2) and ok.all()
    m = wi / np.linalg.norm(wi, axis=1, keepdims=True) + wo / np.linalg.norm(wo, axis=1, keepdims=True)
    np.testing.assert_allclose(h, m[:, :2] / m[:, 2:], rtol=1e-12, atol=1e-15)


def test_outgoing_from_slope_inverts_reflection(configs):
    wi, wo = configs
    h, _ = ls.half_vector_slope(wi, wo)
    back, failure = ls.outgoing_from_slope(wi, h)
    assert np.all(failure == ls.InverseFailure.none)
    np.testing.assert_allclose(back, wo, atol=1e-12)


def test_refraction_round_trip_and_snell():
    eta = 1.5  # into glass: o below the surface
    wi, _ = random_configurations(64, seed=5, max_theta_h=0.6, max_theta_d=0.6)
    rng = np.random.default_rng(1)
    h = rng.normal(scale=0.2, size=(64, 2))
    wo, failure = ls.outgoing_from_slope(wi, h, eta=eta)
    good = failure == ls.InverseFailure.none
    assert good.mean() > 0.9
    assert np.all(wo[good, 2] < 0)
    m = np.concatenate([h, np.ones((64, 1))], axis=1)
    m /= np.linalg.norm(m, axis=1, keepdims=True)
    cos_i = np.abs(np.sum(wi * m, axis=1))
    cos_t = np.abs(np.sum(wo * m, axis=1))
    np.testing.assert_allclose(np.sqrt(1 - cos_i**2)[good], (eta * np.sqrt(1 - cos_t**2))[good], rtol=1e-9, atol=1e-12)
    h2, ok = ls.half_vector_slope(wi, wo, eta=eta)
    np.testing.assert_allclose(h2[good], h[good], rtol=1e-9, atol=1e-12)
    assert np.all(np.isnan(wo[~good]))


def test_inverse_failures_are_per_row():
    wi = np.array([[0, 0, 1.0], [np.nan, 0, 1], [0, 0, 1.0]])
    h = np.array([[0.1, 0.0], [0.0, 0.0], [50.0, 0.0]])  # the last reflects below the horizon
    wo, failure = ls.outgoing_from_slope(wi, h)
    assert [ls.InverseFailure(f).name for f in failure] == ["none", "invalid_input", "wrong_side"]
    assert np.all(np.isfinite(wo[0])) and np.all(np.isnan(wo[1:]))
    with pytest.raises(ValueError, match="eta"):
        ls.outgoing_from_slope(wi, h, eta=-1)


def test_step_from_sigma():
    sigma = np.array([1e-6, 0.01, 0.3, 5.0, 50.0, np.nan])
    s, kind = ls.step_from_sigma(sigma)
    c = math.sqrt(2 / math.pi)
    assert [ls.VertexClass(k).name for k in kind] == ["specular", "glossy", "glossy", "glossy", "diffuse", "diffuse"]
    np.testing.assert_allclose(s[1:3], c * sigma[1:3], rtol=1e-15)
    assert s[0] == 0 and s[3] == 1.7 and s[4] == 1.7 and s[5] == 1.7  # clamped to s_max, diffuse: s_max
    s2, _ = ls.step_from_sigma(0.3, scale=0.5, s_max=2.0)
    assert float(s2) == pytest.approx(0.5 * c * 0.3, rel=1e-15)
    with pytest.raises(ValueError, match="step options"):
        ls.step_from_sigma(0.3, s_min=1.0, s_max=0.5)


def log_gauss(to, frm, s):
    d2 = np.sum((np.asarray(to) - np.asarray(frm)) ** 2, axis=-1)
    return -d2 / (2 * s**2) - np.log(2 * math.pi * s**2)


def test_proposal_density_and_its_asymmetric_ratio():
    rng = np.random.default_rng(2)
    hx, hy = rng.normal(size=(100, 2)) * 0.1, rng.normal(size=(100, 2)) * 0.1
    sx, sy = rng.uniform(0.01, 0.2, 100), rng.uniform(0.01, 0.2, 100)
    np.testing.assert_allclose(ls.log_proposal_density(hy, hx, sx), log_gauss(hy, hx, sx), rtol=1e-12)
    ratio = ls.log_proposal_ratio(hx, hy, sx, sy)
    np.testing.assert_allclose(ratio, log_gauss(hx, hy, sy) - log_gauss(hy, hx, sx), rtol=1e-10, atol=1e-12)
    # equal steps: a symmetric proposal, ratio 0
    np.testing.assert_allclose(ls.log_proposal_ratio(hx, hy, sx, sx), 0, atol=1e-12)
    # broadcasting: one origin, many targets, one step
    d = ls.log_proposal_density(hy, [0.0, 0.0], 0.1)
    np.testing.assert_allclose(d, log_gauss(hy, [0.0, 0.0], 0.1), rtol=1e-12)
    assert ls.log_proposal_density([0.0, 0.0], [0.0, 0.0], 0.0) == -np.inf


def test_a_local_step_integrates_to_one():
    # the density of the step drawn at sigma from local_sigma is a proper density: a grid sum ~ 1
    m = ls.material({"type": "ggx", "alpha": 0.3})
    r = m.local_sigma([0.2, 0.0, 1.0], [-0.1, 0.3, 1.0])
    s, _ = ls.step_from_sigma(r.sigma)
    g = np.linspace(-8 * float(s), 8 * float(s), 401)
    to = np.stack(np.meshgrid(g, g), axis=-1)
    p = np.exp(ls.log_proposal_density(to, [0.0, 0.0], s))
    assert p.shape == (401, 401)
    assert abs(p.sum() * (g[1] - g[0]) ** 2 - 1) < 1e-6
