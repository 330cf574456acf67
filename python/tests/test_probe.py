"""The module against the C++ probe (examples/probe, docs/probe.md) on the same inputs: the same
material text, the same directions (JSON numbers round-trip doubles exactly), the same options.
The two share the library but not the code around it (parsing, normalisation, option handling,
array plumbing), so any difference is a bug in one of them. Skipped when the probe is not built."""

import json
import math
import os
import subprocess

import numpy as np
import pytest

import localsigma as ls
from conftest import random_configurations

PROBE = os.environ.get("LOCALSIGMA_PROBE")
pytestmark = pytest.mark.skipif(not PROBE, reason="LOCALSIGMA_PROBE is not set (the probe is not built)")


def run_probe(material_text, wi, wo, *args):
    queries = "".join(json.dumps({"i": list(map(float, a)), "o": list(map(float, b))}) + "\n" for a, b in zip(wi, wo))
    out = subprocess.run(
        [PROBE, "--material", material_text, *args], input=queries, capture_output=True, text=True, check=True
    )
    return [json.loads(line) for line in out.stdout.splitlines()]


def number(v):
    return math.nan if v is None else v


def write_merl(path):
    """A smooth measured-looking table: a Gaussian in the theta_h index plus a floor (MERL layout,
    docs/merl.md: int32 dims 90 x 90 x 180, then three channels of float64)."""
    th = np.arange(90)[:, None, None]
    f = 0.02 + np.exp(-((th / 12.0) ** 2)) * np.ones((90, 90, 180))
    scale = np.array([1 / 1500, 1.15 / 1500, 1.66 / 1500])  # the format's channel scales
    with open(path, "wb") as fh:
        fh.write(np.array([90, 90, 180], dtype="<i4").tobytes())
        for c in range(3):
            fh.write((f / scale[c]).astype("<f8").tobytes())


MATERIALS = {
    "beckmann_gold": {"type": "beckmann", "alpha": 0.2, "fresnel": {"type": "conductor", "preset": "gold"}},
    "ggx_aniso": {"type": "ggx", "alpha_x": 0.1, "alpha_y": 0.3},
    "ctd": {"type": "ctd", "preset": "satin_gold"},
    "coat": {"type": "layered", "coat": {"alpha": 0.1, "eta": 1.5}, "base": {"type": "lambert", "reflectance": 0.4}},
    "dielectric": {"type": "dielectric", "eta": 1.5, "alpha": 0.2},
    "principled": {
        "type": "principled",
        "base_color": [0.6, 0.05, 0.05],
        "metallic": 0.9,
        "roughness": 0.35,
        "clearcoat": 1,
        "clearcoat_gloss": 0.9,
        "specular_transmission": 0.3,
    },
}


@pytest.mark.parametrize("name", list(MATERIALS) + ["merl"])
@pytest.mark.parametrize(
    "method, slice_, measure",
    [("best", "difference", "slope"), ("dual", "incident", "bsdf"), ("finite_difference", "difference", "slope")],
)
def test_module_and_probe_agree(tmp_path, name, method, slice_, measure):
    if name == "merl":
        write_merl(tmp_path / "t.binary")
        desc = {"type": "merl", "path": str(tmp_path / "t.binary")}
    else:
        desc = MATERIALS[name]
    text = json.dumps(desc)
    wi, wo = random_configurations(40, seed=13)
    wo[::7, 2] *= -1  # some below the horizon (transmission for the dielectric)
    wi[::5] *= 2.5  # not unit length
    lines = run_probe(text, wi, wo, "--method", method, "--slice", slice_, "--measure", measure)
    r = ls.material(text).local_sigma(wi, wo, method=method, slice=slice_, measure=measure)
    assert len(lines) == len(wi)
    assert [line["status"] for line in lines] == list(r.status_names)
    assert {line["method"] for line in lines} == {r.method}
    np.testing.assert_array_equal([line["sigma"] for line in lines], r.sigma)
    np.testing.assert_array_equal([number(line["ln_k"]) for line in lines], np.where(np.isfinite(r.ln_k), r.ln_k, np.nan))
    np.testing.assert_array_equal([number(line["k"]) for line in lines], np.where(np.isfinite(r.k), r.k, np.nan))
    assert r.ok.sum() >= 25  # most rows are real estimates, not fallbacks


def test_global_sigma_agrees_with_the_probe():
    text = json.dumps(MATERIALS["ctd"])
    for fit in ("least_squares", "ndf_moment"):
        out = subprocess.run(
            [PROBE, "--material", text, "--global", "--global-fit", fit], capture_output=True, text=True, check=True
        )
        g = json.loads(out.stdout.splitlines()[0])
        mine = ls.material(text).global_sigma(fit=fit)
        assert g["global_sigma"] == mine.sigma and g["status"] == mine.status.name
        assert g["samples_used"] == mine.samples_used
