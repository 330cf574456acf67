"""examples/python/sigma_map.py: its local Gaussians touch f at their anchors, its sigma map holds
both lobes' roughness, and it writes its figure."""

import importlib.util
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

import localsigma as ls

SRC = Path(os.environ.get("LOCALSIGMA_SOURCE_DIR", Path(__file__).resolve().parents[2]))
SCRIPT = SRC / "examples" / "python" / "sigma_map.py"


def load():
    spec = importlib.util.spec_from_file_location("sigma_map", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_local_gaussians_touch_f_at_their_anchors():
    ex = load()
    m = ls.material(ex.TWO_LOBES)
    theta_d = math.radians(20)
    for anchor in (math.radians(2), math.radians(30)):
        sigma, g = ex.local_gaussian(m, anchor, theta_d, np.array([anchor]))
        f = m.eval(*ex.directions(anchor, theta_d)) @ ex.LUMINANCE
        np.testing.assert_allclose(g, f, rtol=1e-9)  # the Gaussian's value at its own anchor is f


def test_the_map_holds_both_lobes():
    ex = load()
    th, td, sig = ex.sigma_map(ls.material(ex.TWO_LOBES), n_h=41, n_d=5)
    assert sig.shape == (5, 41)
    # near the peak the sharp lobe (alpha 0.04) rules, far out the broad one (alpha 0.3)
    assert abs(sig[0, 0] - 0.04) < 0.005
    assert abs(sig[0, -10] - 0.3) < 0.03


def test_it_writes_the_figure(tmp_path):
    out = tmp_path / "map.png"
    env = dict(os.environ, MPLBACKEND="Agg")
    subprocess.run([sys.executable, str(SCRIPT), "--output", str(out)], check=True, env=env, capture_output=True)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000
