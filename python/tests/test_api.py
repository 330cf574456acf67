"""localsigma's Python API against closed forms and against itself by other routes.

Every expected value here is independent of the code under test: a closed form (the NDF
lobes' sigma, Lambert's f), another method of the library (analytic against dual and finite
differences), the same call on a single row (broadcasting), or the same values in another dtype."""

import json
import math

import numpy as np
import pytest

import localsigma as ls
from conftest import directions_from_angles, random_configurations


def tan_theta_h(wi, wo):
    h = wi / np.linalg.norm(wi, axis=-1, keepdims=True) + wo / np.linalg.norm(wo, axis=-1, keepdims=True)
    return np.hypot(h[..., 0], h[..., 1]) / h[..., 2]


@pytest.mark.parametrize("alpha", [0.05, 0.2, 0.7])
@pytest.mark.parametrize("slice_", ["difference", "incident"])
def test_beckmann_ndf_lobe_sigma_is_alpha(alpha, slice_):
    # docs/math.md section 5: in the slope measure a Beckmann NDF lobe is exactly Gaussian, sigma = alpha
    # (theta_h kept where f = exp(-t^2/alpha^2)/(pi alpha^2 cos^4) is a normal double: t <= 20 alpha)
    configs = random_configurations(256, seed=11, max_theta_h=math.atan(20 * alpha))
    m = ls.material({"type": "beckmann_ndf", "alpha": alpha})
    r = m.local_sigma(*configs, slice=slice_)
    assert r.sigma.shape == (256,)
    assert np.all(r.status == ls.Status.ok)
    np.testing.assert_allclose(r.sigma, alpha, rtol=1e-9)


@pytest.mark.parametrize("alpha", [0.1, 0.4])
def test_ggx_ndf_lobe_closed_form(alpha, configs):
    # P22 of GGX ~ (alpha^2 + t^2)^-2: d ln P22 / d(t^2) = -2/(alpha^2 + t^2), so sigma^2 = (alpha^2 + t^2)/2
    m = ls.material({"type": "ggx_ndf", "alpha": alpha})
    r = m.local_sigma(*configs)
    t = tan_theta_h(*configs)
    np.testing.assert_allclose(r.t, t, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(r.sigma, np.sqrt((alpha**2 + t**2) / 2), rtol=1e-9)


def test_k_is_the_amplitude_of_the_local_gaussian(configs):
    # k exp(-t^2/sigma^2) equals the measure f cos^4(theta_h) at the configuration itself
    m = ls.material({"type": "beckmann", "alpha": 0.3, "fresnel": {"type": "conductor", "preset": "gold"}})
    r = m.local_sigma(*configs)
    f = m.eval(*configs) @ np.array([0.2126, 0.7152, 0.0722])
    c4 = 1 / (1 + r.t**2) ** 2
    np.testing.assert_allclose(r.k * np.exp(-(r.t**2) / r.sigma**2), f * c4, rtol=1e-9)
    np.testing.assert_allclose(np.log(r.k), r.ln_k, rtol=1e-12, atol=1e-12)


def test_lambert_eval_is_rho_over_pi(configs):
    m = ls.material({"type": "lambert", "reflectance": [0.2, 0.5, 0.8]})
    f = m.eval(*configs)
    assert f.shape == (256, 3)
    np.testing.assert_allclose(f, np.broadcast_to(np.array([0.2, 0.5, 0.8]) / math.pi, f.shape), rtol=1e-14)


MODELS = [
    {"type": "beckmann", "alpha": 0.2, "fresnel": {"type": "conductor", "preset": "copper"}},
    {"type": "ggx", "alpha_x": 0.15, "alpha_y": 0.3, "fresnel": {"type": "dielectric", "eta": 1.5}},
    {"type": "ctd", "preset": "satin_gold"},
    {"type": "layered", "coat": {"alpha": 0.1, "eta": 1.5}, "base": {"type": "lambert", "reflectance": 0.5}},
    {
        "type": "mix",
        "lobes": [
            {"weight": 0.6, "bsdf": {"type": "beckmann", "alpha": 0.05}},
            {"weight": 0.4, "bsdf": {"type": "ggx", "alpha": 0.4}},
        ],
    },
]


@pytest.mark.parametrize("desc", MODELS, ids=lambda d: d["type"])
def test_the_three_methods_agree(desc, configs):
    m = ls.material(desc)
    a = m.local_sigma(*configs, method="analytic")
    d = m.local_sigma(*configs, method="dual")
    f = m.local_sigma(*configs, method="finite_difference")
    assert a.method == "analytic" and d.method == "dual" and f.method == "finite_difference"
    assert m.local_sigma(*configs).method == "analytic"  # best for every built-in model
    ok = a.ok & (a.status != ls.Status.clamped_max)
    assert ok.mean() > 0.9
    np.testing.assert_array_equal(a.status, d.status)
    np.testing.assert_allclose(a.sigma[ok], d.sigma[ok], rtol=1e-9)
    np.testing.assert_allclose(a.sigma[ok], f.sigma[ok], rtol=1e-4)


def test_dict_and_json_text_give_the_same_material(configs):
    desc = MODELS[0]
    r1 = ls.material(desc).local_sigma(*configs)
    r2 = ls.material(json.dumps(desc)).local_sigma(*configs)
    r3 = ls.material(json.dumps(desc).encode()).local_sigma(*configs)
    np.testing.assert_array_equal(r1.sigma, r2.sigma)
    np.testing.assert_array_equal(r1.sigma, r3.sigma)


def test_broadcasting_matches_row_by_row():
    m = ls.material(MODELS[2])
    wi, _ = random_configurations(5, seed=3)
    _, wo = random_configurations(4, seed=4)
    r = m.local_sigma(wi[:, None, :], wo)  # (5, 1, 3) with (4, 3) -> (5, 4)
    assert r.sigma.shape == (5, 4) and r.status.shape == (5, 4)
    f = m.eval(wi[:, None, :], wo)
    assert f.shape == (5, 4, 3)
    for a in range(5):
        for b in range(4):
            one = m.local_sigma(wi[a], wo[b])
            assert one.sigma.shape == ()
            assert float(one.sigma) == r.sigma[a, b]
            assert float(one.k) == r.k[a, b]
            np.testing.assert_array_equal(m.eval(wi[a], wo[b]), f[a, b])
    # one direction against many
    r1 = m.local_sigma(wi[0], wo)
    np.testing.assert_array_equal(r1.sigma, r.sigma[0])


def test_dtypes(configs):
    m = ls.material(MODELS[1])
    wi32, wo32 = (c.astype(np.float32) for c in configs)
    r32 = m.local_sigma(wi32, wo32)
    r64 = m.local_sigma(wi32.astype(np.float64), wo32.astype(np.float64))
    assert r32.sigma.dtype == np.float64
    np.testing.assert_array_equal(r32.sigma, r64.sigma)  # float32 is converted exactly
    # integers and lists are accepted; the result is float64
    ri = m.local_sigma([0, 0, 1], [[1, 0, 2], [0, 1, 3]])
    rf = m.local_sigma(np.array([0.0, 0.0, 1.0]), np.array([[1.0, 0, 2], [0, 1, 3]]))
    np.testing.assert_array_equal(ri.sigma, rf.sigma)
    # strided and non-contiguous inputs
    big = np.concatenate([configs[0], configs[1]], axis=1)  # (256, 6)
    rs = m.local_sigma(big[:, :3], big[:, 3:])
    np.testing.assert_array_equal(rs.sigma, m.local_sigma(*configs).sigma)


def test_directions_need_not_be_unit(configs):
    m = ls.material(MODELS[0])
    r = m.local_sigma(*configs)
    r2 = m.local_sigma(configs[0] * 3.0, configs[1] * 0.25)
    np.testing.assert_allclose(r2.sigma, r.sigma, rtol=1e-12)
    np.testing.assert_allclose(m.eval(configs[0] * 3.0, configs[1]), m.eval(*configs), rtol=1e-12)


def test_bad_rows_get_a_status_not_an_exception():
    m = ls.material(MODELS[0])
    wi = np.array([[0.3, 0.1, 1.0], [np.nan, 0, 1], [0, 0, 0], [0.1, 0, 1], [np.inf, 0, 1], [0.2, 0.1, 1.0]])
    wo = np.array([[-0.2, 0.2, 1.0], [0, 0, 1], [0, 0, 1], [0.2, 0, -1], [0, 0, 1], [-0.1, 0.0, 1.0]])
    r = m.local_sigma(wi, wo)
    assert [ls.Status(s).name for s in r.status] == [
        "ok",
        "invalid_direction",
        "invalid_direction",
        "below_horizon",
        "invalid_direction",
        "ok",
    ]
    assert list(r.status_names) == [ls.Status(s).name for s in r.status]
    assert not np.any(np.isnan(r.sigma))
    assert np.all(r.sigma[~r.ok] == 100.0)  # sigma_max, the documented fallback
    f = m.eval(wi, wo)
    assert np.all(np.isnan(f[[1, 2, 4]])) and np.all(np.isfinite(f[[0, 3, 5]]))
    assert np.all(f[3] == 0)  # below the horizon: no reflection
    lr = m.lobe_roughness(wi, wo)
    assert np.all(np.isnan(lr[[1, 2, 4]])) and np.all(lr[[0, 5]] == 0.2)


def test_options_reach_the_estimator(configs):
    m = ls.material({"type": "beckmann_ndf", "alpha": 0.2})
    r = m.local_sigma(*configs, sigma_min=0.3)
    assert np.all(r.status == ls.Status.clamped_min) and np.all(r.sigma == 0.3)
    r = m.local_sigma(*configs, sigma_max=0.1)
    assert np.all(r.status == ls.Status.clamped_max) and np.all(r.sigma == 0.1)
    # bsdf measure: f = D itself; ln D = -t^2/alpha^2 - 4 ln cos(theta_h) + c = -u/alpha^2 + 2 ln(1 + u) + c
    # (u = t^2), so sigma^2 = -1/(d ln D/du) = 1/(1/alpha^2 - 2/(1 + t^2))
    t = tan_theta_h(*configs)
    r = m.local_sigma(*configs, measure="bsdf")
    np.testing.assert_allclose(r.sigma, 1 / np.sqrt(1 / 0.04 - 2 / (1 + t**2)), rtol=1e-9)
    # channel: a material whose channels differ, red alone against the luminance
    gold = ls.material({"type": "beckmann", "alpha": 0.3, "fresnel": {"type": "conductor", "preset": "gold"}})
    red = gold.local_sigma(*configs, channel="r")
    red_w = gold.local_sigma(*configs, channel=(1, 0, 0))
    np.testing.assert_array_equal(red.sigma, red_w.sigma)
    assert np.any(red.sigma != gold.local_sigma(*configs).sigma)


def test_global_sigma_fits():
    m = ls.material({"type": "beckmann_ndf", "alpha": 0.25})
    g = m.global_sigma()
    assert g.status == ls.Status.ok and g.fit == "least_squares"
    assert abs(g.sigma - 0.25) < 1e-9  # ln m is affine in t^2: the fit is exact
    # the second slope moment of the NDF extracted from a Beckmann BRDF's f(h, h) is alpha^2
    # (sigma/global.hpp: exact up to the masking of grazing slopes, < 1e-6 for alpha <= 0.2)
    brdf = ls.material({"type": "beckmann", "alpha": 0.2, "fresnel": {"type": "none"}})
    g2 = brdf.global_sigma(fit="ndf_moment")
    assert abs(float(g2) - 0.2) < 1e-6
    assert g2.samples_used > 0 and g2.fit == "ndf_moment"


def test_lobe_roughness_picks_the_larger_contribution():
    w1, a1, w2, a2 = 0.6, 0.05, 0.4, 0.4
    mix = ls.material(
        {
            "type": "mix",
            "lobes": [
                {"weight": w1, "bsdf": {"type": "beckmann", "alpha": a1}},
                {"weight": w2, "bsdf": {"type": "beckmann", "alpha": a2}},
            ],
        }
    )
    one = ls.material({"type": "beckmann", "alpha": a1})
    two = ls.material({"type": "beckmann", "alpha": a2})
    wi, wo = directions_from_angles(np.linspace(0.0, 1.0, 41), 0.3, 0.4, 1.0)
    y = np.array([0.2126, 0.7152, 0.0722])
    expected = np.where(w1 * (one.eval(wi, wo) @ y) >= w2 * (two.eval(wi, wo) @ y), a1, a2)
    got = mix.lobe_roughness(wi, wo)
    np.testing.assert_array_equal(got, expected)
    assert got[0] == a1 and got[-1] == a2  # both lobes are responsible somewhere on this sweep
