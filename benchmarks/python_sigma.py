#!/usr/bin/env python3
"""The cost of local sigma from Python against the same C++ loop, side by side in one run.

For each material: ROWS configurations (fixed seed) are written to a file; the C++ loop
(localsigma-bench-python-baseline, Google Benchmark, the module's loop without Python) and
Material.local_sigma on NumPy arrays (best of REPEATS, wall time, including the conversions and
the result arrays) run on them; the table prints both times, the ratio python/c++ and the goal
(<= 1.2). Both must come from the same build (a Release build for figures, docs/python.md):

    cmake -S . -B build/bench -G Ninja -DCMAKE_BUILD_TYPE=Release -DLOCALSIGMA_BUILD_TESTS=OFF \\
      -DLOCALSIGMA_BUILD_EXAMPLES=OFF -DLOCALSIGMA_BUILD_PYTHON=ON -DPython_EXECUTABLE=/usr/bin/python3
    cmake --build build/bench --target localsigma_python_core localsigma-bench-python-baseline
    PYTHONPATH=build/bench/python taskset -c 1 python3 benchmarks/python_sigma.py \\
      --baseline build/bench/benchmarks/localsigma-bench-python-baseline
"""

import argparse
import json
import math
import os
import subprocess
import tempfile
import time

import numpy as np

import localsigma as ls

MATERIALS = {
    "beckmann": {"type": "beckmann", "alpha": 0.2, "fresnel": {"type": "conductor", "preset": "copper"}},
    "ggx": {"type": "ggx", "alpha": 0.2, "fresnel": {"type": "conductor", "preset": "copper"}},
    "ctd": {"type": "ctd", "preset": "satin_gold"},
    "coat_over_copper": {
        "type": "layered",
        "coat": {"alpha": 0.1, "eta": 1.5},
        "base": {"type": "beckmann", "alpha": 0.3, "fresnel": {"type": "conductor", "preset": "copper"}},
    },
    "principled": {
        "type": "principled",
        "base_color": [0.6, 0.05, 0.05],
        "metallic": 0.9,
        "roughness": 0.35,
        "clearcoat": 1,
        "clearcoat_gloss": 0.9,
    },
    "mix": {
        "type": "mix",
        "lobes": [
            {"weight": 0.6, "bsdf": {"type": "beckmann", "alpha": 0.05}},
            {"weight": 0.4, "bsdf": {"type": "ggx", "alpha": 0.4}},
        ],
    },
}


def configurations(n, seed=1):
    """n pairs of directions on the upper hemisphere, cosine-distributed, fixed seed."""
    rng = np.random.default_rng(seed)

    def hemi(k):
        u1, u2 = rng.random(k), rng.random(k)
        r, phi = np.sqrt(u1), 2 * math.pi * u2
        return np.stack([r * np.cos(phi), r * np.sin(phi), np.sqrt(np.maximum(0, 1 - u1))], axis=1)

    return hemi(n), hemi(n)


def cpp_ms(baseline, path, text, repeats):
    out = subprocess.run(
        [
            baseline,
            path,
            text,
            "--benchmark_format=json",
            f"--benchmark_repetitions={repeats}",
            "--benchmark_min_time=0.05",
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    head, _, tail = out.stdout.rpartition("\n}")
    runs = json.loads(head + "\n}")["benchmarks"]
    times = [b["real_time"] for b in runs if b.get("run_type") == "iteration"]
    checksum = float(tail.split()[-1])
    return min(times), checksum


def python_ms(m, wi, wo, repeats):
    best, r = math.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        r = m.local_sigma(wi, wo)
        best = min(best, time.perf_counter() - t0)
    return best * 1e3, r


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--baseline", required=True, help="path of localsigma-bench-python-baseline")
    ap.add_argument("--rows", type=int, default=1_000_000)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    wi, wo = configurations(args.rows)
    print(f"local sigma on {args.rows} configurations (method best, difference slice, slope measure)")
    print(f"{'material':18s} {'c++ ms':>10s} {'python ms':>10s} {'python/c++':>11s}  goal <= 1.2")
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "configs.bin")
        with open(path, "wb") as fh:
            fh.write(np.int64(args.rows).tobytes())
            fh.write(np.ascontiguousarray(wi).tobytes())
            fh.write(np.ascontiguousarray(wo).tobytes())
        for name, desc in MATERIALS.items():
            text = json.dumps(desc)
            c, checksum = cpp_ms(args.baseline, path, text, args.repeats)
            p, r = python_ms(ls.material(text), wi, wo, args.repeats)
            same = math.isclose(float(np.sum(r.sigma)), checksum, rel_tol=1e-12)
            verdict = "PASS" if p <= 1.2 * c else "MISS"
            print(f"{name:18s} {c:10.2f} {p:10.2f} {p / c:11.3f}  {verdict}{'' if same else '  (results differ!)'}")
            if not same:
                raise SystemExit("python_sigma.py: the module and the C++ loop disagree")


if __name__ == "__main__":
    main()
