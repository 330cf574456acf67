#!/usr/bin/env python3
"""Tables of the mixing sweep (scripts/mixing_sweep.sh; docs/results.md, "Why local σ lost").

    benchmarks/mixing_table.py OUT [--baseline global] [--imgcompare PATH]

Runs are OUT/<scene>_<design>_s<seed>.{exr,json}. Seeds pair up as (1, 2), (3, 4), …; the
reference-free error of a pair is relMSE(a, b)/2, symmetrised: (relMSE(a, b) + relMSE(b, a))/4
(localsigma-imgcompare --json, ε = 0.01), an estimate of one run's relMSE that needs no reference
(independent seeds, unbiased estimators). A design's error is the geometric mean over its pairs.
Speed-up against the baseline at equal time = baseline error / design error (relMSE ∝ 1/time),
with the range over the pairs matched by seed, and the noise band of each ratio (the
two-standard-error band of ln(ratio) over the matched pairs). The mixing columns are means over
the runs of the "mixing" object of --stats (docs/renderer.md §5.10).
"""
import argparse
import collections
import glob
import json
import math
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def geometric_mean(v):
    return math.exp(sum(math.log(x) for x in v) / len(v)) if v else float("nan")


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("out")
    p.add_argument("--baseline", default="global", help="the design the speed-ups are against [global]")
    p.add_argument("--imgcompare",
                   default=os.path.join(ROOT, "build", "experiment", "examples", "renderer", "localsigma-imgcompare"))
    a = p.parse_args()

    runs = collections.defaultdict(dict)
    for f in glob.glob(os.path.join(a.out, "*.json")):
        scene, rest = os.path.basename(f)[:-5].split("_", 1)
        design, seed = rest.rsplit("_s", 1)
        runs[(scene, design)][int(seed)] = f[:-5]

    def relmse(t, r):
        out = subprocess.run([a.imgcompare, t + ".exr", r + ".exr", "--json"], capture_output=True, text=True,
                             check=True).stdout
        return json.loads(out)["relmse"]

    cells = {}
    print("| scene | design | ref-free error (pairs) | mutations | small-step acc. | time in runs ≥ 256 | longest run |"
          " film ESJD (px²) | glossy ESJD/σ² | accepted σ-ratio moves > 4× |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for (scene, design), by_seed in sorted(runs.items()):
        pairs = [(s, s + 1) for s in sorted(by_seed) if s % 2 == 1 and s + 1 in by_seed]
        errors = {s: 0.25 * (relmse(by_seed[s], by_seed[t]) + relmse(by_seed[t], by_seed[s])) for s, t in pairs}
        stats = [json.load(open(by_seed[s] + ".json")) for s in sorted(by_seed)]
        mx = [j["mixing"] for j in stats]
        mean = lambda f: sum(f(m) for m in mx) / len(mx)
        extreme = lambda m: sum(c["proposal_share"] * c["acceptance"] for c in m["sigma_ratio_classes"]
                                if c["sigma_ratio"] in ("below 1/4", "above 4"))
        cells[(scene, design)] = errors
        print("| %s | %s | %.4f (%s) | %.2f M | %.0f %% | %.2f %% | %d | %.2f | %.1e | %.1e |" % (
            scene, design, geometric_mean(list(errors.values())), " ".join("%.4f" % e for e in errors.values()),
            sum(j["mutations"] for j in stats) / len(stats) / 1e6,
            100 * sum(j["small_acceptance"] for j in stats) / len(stats),
            100 * mean(lambda m: m["time_in_runs"]["at_least_256"]), max(m["longest_run"] for m in mx),
            mean(lambda m: m["small_step_esjd_film"]), mean(lambda m: m["glossy"].get("esjd_h_over_sigma2", 0)),
            mean(extreme)))
    breakup = {k: v for k, v in runs.items()
               if "breakup" in json.load(open(next(iter(v.values())) + ".json")).get("hslt", {})}
    if breakup:
        print()
        print("Break-up chains (means over the runs of the `breakup` object of --stats): the share of proposals that"
              " walk the whole path, cut at a lens length 0 (b = 1) or 1, and inside the walked sub-chains the glossy"
              " vertices' budget share and capped fraction (the budget, not √(2/π)·σ, sets the step), and the"
              " acceptance of whole-path and cut proposals:")
        print()
        print("| scene | design | whole path | lens 0 | lens 1 | glossy share | glossy capped | acc. whole | acc. cut |"
              " M mutations/s/core |")
        print("|---|---|---|---|---|---|---|---|---|---|")
        for (scene, design), by_seed in sorted(breakup.items()):
            stats = [json.load(open(by_seed[s] + ".json")) for s in sorted(by_seed)]
            bs = [j["hslt"]["breakup"] for j in stats]
            m = lambda f: sum(f(b) for b in bs) / len(bs)
            cut_acc = lambda b: (sum(x["steps"] * x["acceptance"] for x in b["lens_length"]) /
                                 max(1, sum(x["steps"] for x in b["lens_length"])))
            print("| %s | %s | %.2f | %.2f | %.2f | %.2f | %.2f | %.0f %% | %.0f %% | %.3f |" % (
                scene, design, m(lambda b: b["whole_path"]["share"]), m(lambda b: b["lens_length"][0]["share"]),
                m(lambda b: b["lens_length"][1]["share"]), m(lambda b: b["sub_chain_glossy"]["mean_budget_share"]),
                m(lambda b: b["sub_chain_glossy"]["budget_capped_fraction"]),
                100 * m(lambda b: b["whole_path"]["acceptance"]), 100 * m(cut_acc),
                sum(j["mutations_per_second_per_thread"] for j in stats) / len(stats) / 1e6))
    print()
    print("Speed-up at equal time against `%s` (reference-free error ratio; in brackets the range over the seed"
          " pairs):" % a.baseline)
    print()
    designs = sorted({d for _, d in cells if d != a.baseline})
    print("| scene | " + " | ".join(designs) + " |")
    print("|---|" + "---|" * len(designs))
    for scene in sorted({s for s, _ in cells}):
        base = cells.get((scene, a.baseline))
        if not base:
            continue
        row = []
        for d in designs:
            e = cells.get((scene, d))
            if not e:
                row.append("–")
                continue
            common = [s for s in e if s in base]
            r = [base[s] / e[s] for s in common]
            row.append("%.2f (%.2f–%.2f)" % (geometric_mean([base[s] for s in common]) /
                                             geometric_mean([e[s] for s in common]), min(r), max(r)))
        print("| %s | %s |" % (scene, " | ".join(row)))
    # The noise band of each ratio: over the n seed-matched pairs, the standard deviation sd of
    # ln(ratio) and the two-standard-error band exp(±2·sd/√n) around the ratio of geometric means
    # (on the null control, where every design's σ is the same, the band a ratio must leave to
    # count as a difference).
    print()
    print("Noise band of the speed-ups against `%s`: pairs n, sd of ln(ratio) over the matched pairs, and the"
          " two-standard-error band exp(±2·sd/√n):" % a.baseline)
    print()
    print("| scene | design | n | ratio | sd ln | ±2 SE band |")
    print("|---|---|---|---|---|---|")
    for scene in sorted({s for s, _ in cells}):
        base = cells.get((scene, a.baseline))
        if not base:
            continue
        for d in designs:
            e = cells.get((scene, d))
            common = [s for s in (e or {}) if s in base]
            if len(common) < 2:
                continue
            lr = [math.log(base[s] / e[s]) for s in common]
            mean = sum(lr) / len(lr)
            sd = math.sqrt(sum((x - mean) ** 2 for x in lr) / (len(lr) - 1))
            half = 2 * sd / math.sqrt(len(lr))
            print("| %s | %s | %d | %.2f | %.2f | %.2f–%.2f (±%.0f %%) |" % (
                scene, d, len(lr), math.exp(mean), sd, math.exp(mean - half), math.exp(mean + half),
                100 * (math.exp(half) - 1)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
