"""Bad input: errors carry the library's message; per-row problems are per-row statuses."""

import json
import struct

import numpy as np
import pytest

import localsigma as ls


@pytest.mark.parametrize(
    "desc, message",
    [
        ({"type": "beckmann", "alpha": -1}, r"material\.alpha: expected a number in \(0, 4\], got -1"),
        ({"type": "phong"}, r"material\.type"),
        ({"type": "beckmann", "alpha": 0.1, "colour": 1}, r"colour"),
        ({"type": "beckmann", "alpha": float("nan")}, r"material"),
        ({"type": "mix", "lobes": [{"weight": 1, "bsdf": {"type": "ggx", "alpha": 9}}]}, r"lobes\[0\]\.bsdf\.alpha"),
        ('{"type": "lambert", "reflectance": 0.5', r"invalid JSON|syntax|parse"),
        ('{"type": "lambert", "type": "lambert"}', r"duplicate"),
        ("[" * 100 + "]" * 100, r"nesting"),
    ],
)
def test_malformed_descriptions_raise_value_error(desc, message):
    with pytest.raises(ValueError, match=message):
        ls.material(desc)


def test_wrong_description_types_raise_type_error():
    with pytest.raises(TypeError):
        ls.material(42)
    with pytest.raises(TypeError):
        ls.material({"type": "lambert", "reflectance": object()})


def merl_header(a, b, c):
    return struct.pack("<iii", a, b, c)


@pytest.mark.parametrize(
    "content, message",
    [
        (b"", r"file ends after 0 bytes; a MERL header is 12 bytes"),
        (merl_header(90, 90, 180) + b"\0" * 100, r"truncated: 100 data bytes after the header"),
        (merl_header(0x7FFFFFFF, 0x7FFFFFFF, 0x7FFFFFFF), r"dims are 2147483647 .* the MERL format has 90 x 90 x 180"),  # a lying header
        (merl_header(90, 90, 360) + b"\0" * 64, r"dims are 90 x 90 x 360"),
    ],
    ids=["empty", "truncated", "huge", "wrong_dims"],
)
def test_hostile_merl_files_raise_value_error(tmp_path, content, message):
    p = tmp_path / "bad.binary"
    p.write_bytes(content)
    with pytest.raises(ValueError, match=message) as e:
        ls.material({"type": "merl", "path": str(p)})
    assert "material" in str(e.value)


def test_missing_merl_file(tmp_path):
    with pytest.raises(ValueError, match="material"):
        ls.material(json.dumps({"type": "merl", "path": str(tmp_path / "none.binary")}))


@pytest.fixture
def beckmann():
    return ls.material({"type": "beckmann", "alpha": 0.2})


def test_wrong_shapes(beckmann):
    with pytest.raises(ValueError, match="last axis has length 3"):
        beckmann.local_sigma(np.zeros((4, 2)), np.zeros((4, 3)))
    with pytest.raises(ValueError, match="last axis"):
        beckmann.eval(1.0, [0, 0, 1])
    with pytest.raises(ValueError, match="do not broadcast"):
        beckmann.local_sigma(np.ones((4, 3)), np.ones((5, 3)))
    with pytest.raises(TypeError, match="dtype"):
        beckmann.local_sigma(np.array([1 + 1j, 0, 1]), [0, 0, 1])
    with pytest.raises(TypeError, match="dtype"):
        beckmann.eval(["a", "b", "c"], [0, 0, 1])
    # an empty batch is a batch
    r = beckmann.local_sigma(np.zeros((0, 3)), [0, 0, 1])
    assert r.sigma.shape == (0,)


def test_bad_options(beckmann):
    d = ([0.1, 0, 1], [0, 0.1, 1])
    with pytest.raises(ValueError, match="unknown method"):
        beckmann.local_sigma(*d, method="exact")
    with pytest.raises(ValueError, match="unknown slice"):
        beckmann.local_sigma(*d, slice="outgoing")
    with pytest.raises(ValueError, match="unknown measure"):
        beckmann.local_sigma(*d, measure="pdf")
    with pytest.raises(ValueError, match="sigma options"):
        beckmann.local_sigma(*d, sigma_min=-1)
    with pytest.raises(ValueError, match="sigma options"):
        beckmann.local_sigma(*d, sigma_min=0.5, sigma_max=0.1)
    with pytest.raises(ValueError, match="sigma options"):
        beckmann.local_sigma(*d, sigma_max=float("nan"))
    with pytest.raises(ValueError, match="unknown channel"):
        beckmann.local_sigma(*d, channel="alpha")
    with pytest.raises(ValueError, match="sigma options"):
        beckmann.local_sigma(*d, channel=(0, 0, 0))
    with pytest.raises(ValueError, match="unknown fit"):
        beckmann.global_sigma(fit="median")
    with pytest.raises(ValueError, match="global_sigma options"):
        beckmann.global_sigma(samples=1)
    with pytest.raises(ValueError, match="diffuse"):
        beckmann.lobe_roughness(*d, diffuse=0)


def test_nan_directions_never_give_nan_sigma(beckmann):
    rng = np.random.default_rng(0)
    wi = rng.normal(size=(2000, 3))
    wo = rng.normal(size=(2000, 3))
    wi[rng.random(2000) < 0.1] = np.nan
    wo[rng.random(2000) < 0.05, 1] = np.inf
    wo[rng.random(2000) < 0.05] = 0.0
    for method in ("analytic", "dual", "finite_difference"):
        r = beckmann.local_sigma(wi, wo, method=method)
        assert not np.any(np.isnan(r.sigma))
        bad = ~(np.isfinite(wi).all(1) & np.isfinite(wo).all(1) & (np.abs(wo).sum(1) > 0))
        assert np.all(r.status[bad] == ls.Status.invalid_direction)
        above = ~bad & (wi[:, 2] > 0) & (wo[:, 2] > 0)
        assert np.all(r.status[~bad & ~above] == ls.Status.below_horizon)
        assert np.all(r.ok[above] | (r.status[above] == ls.Status.zero_value))
