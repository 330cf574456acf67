#!/usr/bin/env python3
"""Convergence experiment: MLT with local σ vs three baselines for the half-vector step.

A driver, not a unit test. Per scene and light setting (full / indirect-only) it renders a
path-traced reference once (cached under OUT/ref with a JSON of its parameters and command),
then runs `localsigma-render --integrator mlt --sigma MODE` for every mode of --modes (default:
global lobe median local; docs/renderer.md) interleaved — the order rotates with the seed index
(G B M L, B M L G, M L G B, ...) so that drift of the machine hits every mode alike — over a
series of wall-time budgets and seeds, compares each image with the reference
(`localsigma-imgcompare --json`) and with the other seed's image of the same cell (the
reference-free error), and writes

  OUT/runs.csv        one row per render
  OUT/sigma.csv       per run and material: global σ, the median-mode constant, the σ quantiles used
  OUT/speedup.csv     speed-up of local against each baseline, per scene/light/variant and
                      metric, with the seed spread, both fitted slopes and the equal-time ratio
  OUT/summary.md      the same tables as Markdown (pasted into docs/results.md)
  OUT/*.png           plots and equal-time image pairs

--small-step retrace|hslt is passed to every MLT render (omitted: the renderer's default).

Everything is computed from the CSV written by this run (or, with --analyse-only, a CSV of an
earlier run); no number is typed in by hand.

Speed-up of local against each baseline B, per metric (ΔE and relMSE vs the reference, the
reference-free relMSE(a, b)/2 when there are two or more seeds). Three figures are computed and
all of them are reported side by side (speedup.csv, summary.md, stdout):

  curve fit     per mode the error E(t) is fitted by a straight line in log–log (least squares
                over the time budgets, t = measured wall seconds of the run); the matched error E*
                is the geometric mean of all errors of both modes in the cell, inside both ranges;
                the speed-up is t_B(E*) / t_local(E*)
  slopes        the fitted log–log slopes of both curves (B and local)
  equal-time    the error ratio E_B / E_local at the longest budget (seed means)

The headline speed-up is the curve fit only if both slopes show 1/t convergence: relMSE and the
reference-free relMSE within [-1.3, -0.7] (1/t is -1), the mean ΔE, which goes as sqrt(MSE), within
[-0.65, -0.35] (SLOPE_BANDS; ±30 % of the ideal slope, about two standard errors of a clean curve's
fitted slope with 3 budgets a factor 2 apart and 15 % scatter per budget). Otherwise the cell is
flagged and the headline is the equal-time MSE ratio at the longest budget — the relMSE ratio, the
square of the ΔE ratio — which needs no curve and, for 1/t convergence, is the speed-up in time:
inverting a fitted line that barely falls turns a small error gap into a large, invented time
ratio. Each headline says which figure it is ("fit" or "equal-time"); flagged ones are listed with
their slopes. The spread is the same figure per seed (ΔE, relMSE) or per seed pair
(reference-free); the central value uses the seed-mean curves. speedup.csv has, per metric M and
baseline B, the headline M_vs_B with _min/_max, _source, _flagged, _slope_baseline, _slope_local,
_equal_time_ratio and _curve_fit (the fitted speed-up whatever the slopes: a diagnostic, not a
result, when flagged).
"""
import argparse
import csv
import hashlib
import json
import math
import os
import shlex
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

# Ablations: extra rows, the same protocol (and the same reference) for both modes.
# Name -> extra renderer flags, or a dict with "flags" and "scene" (built-in label -> scene file
# that replaces it; scenes without an entry are skipped for that ablation).
SCENES_DIR = os.path.join(ROOT, "examples", "scenes")
ABLATIONS = {
    "slice_difference": ["--slice", "difference"],
    "measure_bsdf": ["--measure", "bsdf"],
    "step_scale_0.5": ["--step-scale", "0.5"],
    "step_scale_2": ["--step-scale", "2"],
    "s_max_0.1": ["--s-max", "0.1"],
    # the global baseline with hindsight: global σ = the median local σ of the material
    # (same geometry and BSDFs; only the scene's "global_sigma" differs)
    "global_median": {"flags": [], "scene": {
        "ring": os.path.join(SCENES_DIR, "experiment_ring_median.json"),
        "ctd": os.path.join(SCENES_DIR, "experiment_ctd_median.json"),
        "coated": os.path.join(SCENES_DIR, "experiment_coated_median.json"),
        "coated_big": os.path.join(SCENES_DIR, "experiment_coated_big_median.json")}},
    # investigation knobs (not in the default list): MLT parameters, identical for both modes
    "large_step_0.1": ["--large-step", "0.1"],
    "pixel_step_0.003": ["--pixel-step", "0.003"],
    # without the light-side caustic move (docs/renderer.md §5.7): the eye-side small step only
    "caustic_off": ["--caustic-prob", "0"],
    # the HSLT move's image-space budget (docs/renderer.md §5.8): 10 % of max(W, H) instead of 2 %,
    # so that more glossy steps are capped by √(2/π)·σ instead of by the budget
    "footprint_0.1": ["--hslt-footprint", "0.1"],
    # the HSLT chain (docs/renderer.md §5.11): the whole path walked, or broken up at a vertex drawn
    # from the authors' pmf (lens sub-path re-traced, sub-chain walked, light vertex perturbed).
    # Both settings × the four σ modes: --ablations-everywhere chain_whole chain_breakup
    "chain_whole": ["--chain", "whole"],
    "chain_breakup": ["--chain", "breakup"],
}
# None by default: the four σ modes already quadruple the cost of a cell (and the "median" mode
# supersedes the global_median ablation). Run them with --ablations NAME... (and --ablation-modes).
DEFAULT_ABLATIONS = []
MODES = ["global", "lobe", "median", "local"]  # the order of the interleaving; "local" is the method
BASELINES = [m for m in MODES if m != "local"]
MODE_COLOURS = {"global": "tab:red", "lobe": "tab:orange", "median": "tab:green", "local": "tab:blue"}

# Built-in scenes (localsigma-render --help): the analytic ones and the mesh scenes modelled on
# the talk's Figure 1 (a lathe-built ring in the baked MERL gold, a 112 000-triangle vase in two
# coats, a car body in CTD paint on CTD aluminium).
ANALYTIC_SCENES = ["ring", "coated", "ctd", "null"]
MESH_SCENES = ["ring_mesh", "coated_mesh", "car"]

PRESETS = {
    # quick: must finish in < 10 minutes on 2 cores (scripts/experiment.sh --quick) including the
    # build: 4 scenes × 2 lights × 3 budgets × 2 seeds × 4 modes = 192 MLT renders of 1.75 s mean
    # budget (+ ≈ 0.07 s start-up each) ≈ 5.8 min, 8 references of 768 spp at 96² ≈ 0.5 min, a
    # clean Release build ≈ 2 min; no ablations. The mesh scenes are not in it: their 144 renders
    # would add ≈ 4.4 min, beyond the 10 minutes (run them with --quick --scenes ring_mesh
    # coated_mesh car: ≈ 4.5 min + references)
    "quick": dict(res=96, budgets=[0.75, 1.5, 3.0], seeds=[1, 2], ref_spp=768, scenes=ANALYTIC_SCENES,
                  ablation_scenes=["ctd"], ablation_lights=["full"], ablations_everywhere=[]),
    # full: the longer run, the analytic scenes and the mesh scenes (docs/renderer.md §2, the
    # talk's Figure 1 with meshes): 7 scenes × 2 lights × 4 budgets × 3 seeds × 4 modes = 672 MLT
    # renders of 7.5 s mean budget ≈ 84 min + references
    "full": dict(res=128, budgets=[2.0, 4.0, 8.0, 16.0], seeds=[1, 2, 3], ref_spp=8192,
                 scenes=ANALYTIC_SCENES + MESH_SCENES,
                 ablation_scenes=["ring", "coated", "ctd"], ablation_lights=["full"], ablations_everywhere=[]),
}


def log(msg):
    print(f"[convergence {time.strftime('%H:%M:%S')}] {msg}", flush=True)


def run(cmd, capture=True):
    r = subprocess.run(cmd, stdout=subprocess.PIPE if capture else None, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"command failed ({r.returncode}): {shlex.join(cmd)}\n{r.stderr}")
    return r.stdout


def scene_spec(entry):
    """'name' (built-in) or 'label=path/to/scene.json' -> (label, --scene argument, content hash)."""
    if "=" in entry:
        label, path = entry.split("=", 1)
        path = os.path.abspath(path)
        with open(path, "rb") as f:
            digest = hashlib.sha256(f.read()).hexdigest()[:16]
        return label, path, digest
    return entry, entry, "builtin"


class Experiment:
    def __init__(self, a):
        self.a = a
        self.out = os.path.abspath(a.out)
        os.makedirs(os.path.join(self.out, "ref"), exist_ok=True)
        os.makedirs(os.path.join(self.out, "runs"), exist_ok=True)
        self.renders = 0

    # -- helpers -------------------------------------------------------------------------------
    def base_cmd(self, scene_arg, light):
        c = [self.a.render, "--scene", scene_arg, "--width", str(self.a.res), "--height", str(self.a.res),
             "--threads", str(self.a.threads), "--no-progress"]
        if light == "indirect":
            c.append("--indirect-only")
        return c

    def compare(self, test, ref):
        return json.loads(run([self.a.imgcompare, test, ref, "--json"]))

    def reference(self, label, scene_arg, digest, light):
        stem = os.path.join(self.out, "ref", f"{label}_{light}")
        cmd = self.base_cmd(scene_arg, light) + ["--integrator", "pt", "--spp", str(self.a.ref_spp),
                                                  "--seed", "9001", "--out", stem, "--stats", stem + ".stats.json"]
        params = {"scene": label, "scene_arg": scene_arg, "scene_hash": digest, "light": light,
                  "width": self.a.res, "height": self.a.res, "spp": self.a.ref_spp, "seed": 9001}
        meta = stem + ".json"
        if os.path.exists(meta) and os.path.exists(stem + ".exr"):
            with open(meta) as f:
                old = json.load(f)
            if old.get("params") == params:
                log(f"reference {label}/{light}: cached ({old['spp']} spp, {old['seconds']:.1f} s)")
                return stem + ".exr"
        log(f"reference {label}/{light}: rendering {self.a.ref_spp} spp")
        t0 = time.time()
        run(cmd)
        with open(stem + ".stats.json") as f:
            st = json.load(f)
        with open(meta, "w") as f:
            json.dump({"params": params, "spp": self.a.ref_spp, "paths": st["paths"], "seconds": time.time() - t0,
                       "command": shlex.join(cmd)}, f, indent=2)
        return stem + ".exr"

    def mlt(self, label, scene_arg, light, variant, flags, mode, seed, budget):
        stem = os.path.join(self.out, "runs", f"{label}_{light}_{variant}_{mode}_s{seed}_t{budget:g}")
        cmd = self.base_cmd(scene_arg, light) + ["--integrator", "mlt", "--sigma", mode, "--time", f"{budget:g}",
                                                  "--mpp", "1e9", "--seed", str(seed), "--out", stem,
                                                  "--stats", stem + ".json"] + flags
        if self.a.small_step:
            cmd += ["--small-step", self.a.small_step]
        run(cmd)
        self.renders += 1
        with open(stem + ".json") as f:
            st = json.load(f)
        return stem, st, shlex.join(cmd)

    # -- the protocol --------------------------------------------------------------------------
    def cells(self):
        scenes = [scene_spec(s) for s in self.a.scenes]
        for light in self.a.lights:
            for label, scene_arg, digest in scenes:
                yield light, label, scene_arg, digest, "baseline", []
        for light in self.a.ablation_lights:
            for label, scene_arg, digest in scenes:
                names = self.a.ablations if label in self.a.ablation_scenes else []
                names = names + [n for n in self.a.ablations_everywhere if n not in names]
                for name in names:
                    ab = ABLATIONS[name]
                    if isinstance(ab, dict):
                        if label not in ab["scene"]:
                            continue
                        yield light, label, ab["scene"][label], digest, name, ab["flags"]
                    else:
                        yield light, label, scene_arg, digest, name, ab

    def run_all(self):
        rows, sigma_rows = [], []
        refs = {}
        cells = list(self.cells())
        for light, label, _, _, _, _ in cells:
            if (label, light) not in refs:
                # the reference is always the cell's base scene (ablation scene files change only σ)
                _, base_arg, base_digest = next(sc for sc in map(scene_spec, self.a.scenes) if sc[0] == label)
                refs[(label, light)] = self.reference(label, base_arg, base_digest, light)
        for light, label, scene_arg, digest, variant, flags in cells:
            ref = refs[(label, light)]
            modes = self.a.modes if variant == "baseline" else self.a.ablation_modes
            log(f"cell {label}/{light}/{variant}: {' '.join(modes)}")
            for budget in self.a.budgets:
                images = {}
                for k, seed in enumerate(self.a.seeds):
                    # interleave: the order rotates with the seed index, so drift hits every mode
                    r = k % len(modes)
                    order = modes[r:] + modes[:r]
                    for mode in order:
                        stem, st, cmd = self.mlt(label, scene_arg, light, variant, flags, mode, seed, budget)
                        cmp = self.compare(stem + ".exr", ref)
                        mut_s = st["mutations"] / max(1e-9, st["seconds"] - st["bootstrap_seconds"])
                        row = dict(scene=label, light=light, mode=mode, variant=variant, seed=seed,
                                   time_budget=budget, seconds=st["seconds"], bootstrap_seconds=st["bootstrap_seconds"],
                                   mutations=int(st["mutations"]), acceptance=st["acceptance"],
                                   small_acceptance=st["small_acceptance"],
                                   small_invalid_fraction=st["small_invalid"] / max(1, st["small_steps"]),
                                   perturbed_vertices_per_small_step=st["perturbed_vertices_per_small_step"],
                                   mean_delta_e=cmp["mean_delta_e"], relmse=cmp["relmse"],
                                   seed_relmse=float("nan"), ref_free_error=float("nan"),
                                   mutations_per_second=mut_s, extra_flags=" ".join(flags),
                                   small_step=self.a.small_step or "default", image=stem + ".exr")
                        rows.append(row)
                        images[(mode, seed)] = (stem + ".exr", row)
                        for m in st.get("materials", []):
                            if m["vertex"] != "glossy":
                                continue
                            # σ actually used at the glossy vertices of the small steps (every mode
                            # records it; older renderers: local mode only, keys local_sigma_*)
                            def used(q):
                                return m.get(f"sigma_{q}", m.get(f"local_sigma_{q}", float("nan")))
                            sigma_rows.append(dict(scene=label, light=light, variant=variant, mode=mode, seed=seed,
                                                   time_budget=budget, material=m["name"],
                                                   global_sigma=m["global_sigma"],
                                                   global_sigma_source=m["global_sigma_source"],
                                                   median_sigma=m.get("median_sigma", float("nan")),
                                                   sigma_count=m.get("sigma_count", m.get("local_sigma_count", 0)),
                                                   sigma_p10=used("p10"), sigma_p50=used("p50"),
                                                   sigma_p90=used("p90")))
                # reference-free error: relMSE between seed s and the next seed (cyclic), symmetrised
                n = len(self.a.seeds)
                if n >= 2:
                    for mode in modes:
                        for k, seed in enumerate(self.a.seeds):
                            other = self.a.seeds[(k + 1) % n]
                            ia, row = images[(mode, seed)]
                            ib, _ = images[(mode, other)]
                            x = 0.5 * (self.compare(ia, ib)["relmse"] + self.compare(ib, ia)["relmse"])
                            row["seed_relmse"] = x
                            row["ref_free_error"] = x / 2
            self.write_csv("runs.csv", rows)
            self.write_csv("sigma.csv", sigma_rows)
        return rows

    def write_csv(self, name, rows):
        if not rows:
            return
        with open(os.path.join(self.out, name), "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
            w.writeheader()
            w.writerows(rows)


# ---------------------------------------------------------------------------------------------
# Analysis (from the CSV only)
# ---------------------------------------------------------------------------------------------
def read_csv(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for k in ("time_budget", "seconds", "acceptance", "small_acceptance", "mean_delta_e", "relmse", "seed_relmse",
                  "ref_free_error", "mutations_per_second", "perturbed_vertices_per_small_step",
                  "small_invalid_fraction", "bootstrap_seconds"):
            if k in r:
                r[k] = float(r[k])
        r["seed"] = int(r["seed"])
        r["mutations"] = int(float(r["mutations"]))
    return rows


def fit_loglog(ts, es):
    """Least-squares line log e = c + k log t; returns (c, k) or None."""
    pts = [(math.log(t), math.log(e)) for t, e in zip(ts, es) if t > 0 and e > 0 and math.isfinite(e)]
    if len(pts) < 2:
        return None
    mx = sum(p[0] for p in pts) / len(pts)
    my = sum(p[1] for p in pts) / len(pts)
    sxx = sum((p[0] - mx) ** 2 for p in pts)
    if sxx <= 0:
        return None
    k = sum((p[0] - mx) * (p[1] - my) for p in pts) / sxx
    return my - k * mx, k


def speedup_from_curves(tg, eg, tl, el):
    """t_global(E*)/t_local(E*) on log–log fitted curves; E* = geometric mean of all errors."""
    fg, fl = fit_loglog(tg, eg), fit_loglog(tl, el)
    # a curve that does not fall (slope > -0.1: noise floor of the reference, or noise) has no
    # usable inverse; such cells are reported as "–"
    if not fg or not fl or fg[1] > -0.1 or fl[1] > -0.1:
        return float("nan")
    allv = [e for e in eg + el if e > 0 and math.isfinite(e)]
    le = sum(math.log(e) for e in allv) / len(allv)
    # keep E* within both observed ranges
    lo = max(min(math.log(e) for e in eg), min(math.log(e) for e in el))
    hi = min(max(math.log(e) for e in eg), max(math.log(e) for e in el))
    if lo <= hi:
        le = min(max(le, lo), hi)
    ltg = (le - fg[0]) / fg[1]
    ltl = (le - fl[0]) / fl[1]
    return math.exp(ltg - ltl)


def gmean(xs):
    xs = [x for x in xs if x > 0 and math.isfinite(x)]
    return math.exp(sum(math.log(x) for x in xs) / len(xs)) if xs else float("nan")


METRICS = (("mean_delta_e", "ΔE"), ("relmse", "relMSE"), ("ref_free_error", "ref-free relMSE"))

# Convergence check before a fitted curve is inverted. An unbiased estimator's MSE falls as 1/t
# (log–log slope -1), so relMSE and the reference-free relMSE must fall with slope ≈ -1 and the
# mean ΔE, which goes as sqrt(MSE), with slope ≈ -1/2. The bands are ±30 % of those slopes: with
# three budgets a factor 2 apart and a 15 % scatter of the seed-mean MSE per budget, the fitted
# slope of a clean Monte Carlo curve has a standard error of about 0.15 (MSE) / 0.08 (ΔE), so a
# clean curve stays inside at about 2 standard errors (four budgets: more); a curve outside is
# dominated by something else — the reference's own noise or bias (ΔE and relMSE flatten on it), a
# start-up transient (steeper than 1/t), a firefly in one budget — and the time at which it reaches
# an error is then not a cost, so its fit gives no speed-up: inverting a nearly flat line turns a
# small error gap into a large time ratio.
SLOPE_BANDS = {"mean_delta_e": (-0.65, -0.35), "relmse": (-1.3, -0.7), "ref_free_error": (-1.3, -0.7)}
# error ∝ MSE^(1/k): the equal-time error ratio to the power k is the equal-time MSE ratio, which
# for 1/t convergence is the speed-up in time
MSE_POWER = {"mean_delta_e": 2, "relmse": 1, "ref_free_error": 1}


def mode_curve(rs, mode, metric, seed=None):
    """(seconds, error) of one mode: one seed's runs sorted by time, or (seed=None) the per-budget
    geometric means over the seeds."""
    if seed is not None:
        sel = sorted([r for r in rs if r["mode"] == mode and r["seed"] == seed], key=lambda r: r["seconds"])
        return [r["seconds"] for r in sel], [r[metric] for r in sel]
    t, e = [], []
    for b in sorted({r["time_budget"] for r in rs}):
        sel = [r for r in rs if r["mode"] == mode and r["time_budget"] == b]
        if sel:
            t.append(gmean([r["seconds"] for r in sel]))
            e.append(gmean([r[metric] for r in sel]))
    return t, e


def in_band(slope, metric):
    lo, hi = SLOPE_BANDS[metric]
    return math.isfinite(slope) and lo <= slope <= hi


def error_at(rs, mode, metric, budget, seed=None):
    """The error of one mode at one time budget: one seed's, or the geometric mean over the seeds."""
    return gmean([r[metric] for r in rs if r["mode"] == mode and r["time_budget"] == budget
                  and (seed is None or r["seed"] == seed)])


def estimate(rs, base, metric, seed=None):
    """Local against baseline `base` on one metric, from the seed-mean curves (seed=None) or one
    seed's. Returns the curve-fitted speed-up (`fit`), both fitted log–log slopes, the equal-time
    error ratio base ÷ local at the longest budget (`ratio`), whether a slope is outside
    SLOPE_BANDS (`flagged`; an unfittable curve counts as outside), and the headline: the fit if
    both curves converge as 1/t, else the equal-time MSE ratio ratio**MSE_POWER (source
    "equal-time"), which needs no curve and equals the speed-up in time for 1/t convergence."""
    tb, eb = mode_curve(rs, base, metric, seed)
    tl, el = mode_curve(rs, "local", metric, seed)
    fb, fl = fit_loglog(tb, eb), fit_loglog(tl, el)
    nan = float("nan")
    sb, sl = (fb[1] if fb else nan), (fl[1] if fl else nan)
    fit = speedup_from_curves(tb, eb, tl, el)
    tmax = max(r["time_budget"] for r in rs)
    eb_max, el_max = error_at(rs, base, metric, tmax, seed), error_at(rs, "local", metric, tmax, seed)
    ratio = eb_max / el_max if el_max > 0 and math.isfinite(eb_max) and math.isfinite(el_max) else nan
    flagged = not (in_band(sb, metric) and in_band(sl, metric))
    if flagged or not math.isfinite(fit):
        headline, source = ratio ** MSE_POWER[metric], "equal-time"
    else:
        headline, source = fit, "fit"
    return dict(fit=fit, slope_base=sb, slope_local=sl, ratio=ratio, flagged=flagged, headline=headline,
                source=source, longest_budget=tmax)


def hslt_stats(row):
    """The HSLT move's counters of one MLT run (the "hslt" object of its --stats JSON, next to the
    image), or None for the retrace move and for runs whose JSON is gone."""
    stem = os.path.splitext(row.get("image", ""))[0]
    try:
        with open(stem + ".json") as f:
            return json.load(f).get("hslt")
    except (OSError, ValueError):
        return None


# per-mode HSLT counters reported in the summary: (key, label, function of the "hslt" object)
HSLT_COLUMNS = (
    ("hslt_newton_failures", "Newton failures",
     lambda h: h["newton_failures"] / max(1, h["steps"] - h["film_only_steps"])),
    ("hslt_iterations", "Newton iterations", lambda h: h["mean_iterations"]),
    ("hslt_glossy_share", "glossy budget share", lambda h: h["glossy"]["mean_budget_share"]),
    ("hslt_glossy_capped", "glossy capped by the budget", lambda h: h["glossy"]["budget_capped_fraction"]),
    ("hslt_diffuse_capped", "diffuse capped by the budget", lambda h: h["diffuse"]["budget_capped_fraction"]),
)


def analyse(rows, out):
    groups = {}
    for r in rows:
        groups.setdefault((r["scene"], r["light"], r["variant"]), []).append(r)
    table = []
    for (scene, light, variant), rs in groups.items():
        seeds = sorted({r["seed"] for r in rs})
        modes = [m for m in MODES if any(r["mode"] == m for r in rs)]
        res = dict(scene=scene, light=light, variant=variant, modes=" ".join(modes))
        res["longest_budget"] = max(r["time_budget"] for r in rs)
        for base in [m for m in BASELINES if m in modes and "local" in modes]:
            for metric, _ in METRICS:
                central = estimate(rs, base, metric)
                per_seed = []
                for s in seeds:
                    e = estimate(rs, base, metric, s)
                    # the range is over the central value's kind of figure, seed by seed
                    per_seed.append(e["fit"] if central["source"] == "fit" else e["headline"])
                    if metric == "ref_free_error" and len(seeds) == 2:
                        break  # with two seeds both rows hold the same pair value
                key = f"{metric}_vs_{base}"
                res[key] = central["headline"]
                fin = [x for x in per_seed if math.isfinite(x)]
                res[key + "_min"] = min(fin) if fin else float("nan")
                res[key + "_max"] = max(fin) if fin else float("nan")
                res[key + "_source"] = central["source"]
                res[key + "_flagged"] = int(central["flagged"])
                res[key + "_slope_baseline"] = central["slope_base"]
                res[key + "_slope_local"] = central["slope_local"]
                res[key + "_equal_time_ratio"] = central["ratio"]
                # the fitted speed-up whatever the slopes: a diagnostic, the headline only if not flagged
                res[key + "_curve_fit"] = central["fit"]
        mps = {m: gmean([r["mutations_per_second"] for r in rs if r["mode"] == m]) for m in modes}
        for base in [m for m in BASELINES if m in modes and "local" in modes]:
            res[f"cost_ratio_vs_{base}"] = mps[base] / mps["local"]  # local cost per mutation / baseline's
        for mode in modes:
            sel = [r for r in rs if r["mode"] == mode]
            res[f"mutations_per_second_{mode}"] = mps[mode]
            res[f"acceptance_{mode}"] = statistics.mean(r["acceptance"] for r in sel)
            res[f"small_acceptance_{mode}"] = statistics.mean(r["small_acceptance"] for r in sel)
            res[f"small_invalid_{mode}"] = statistics.mean(r["small_invalid_fraction"] for r in sel)
            hs = [h for h in map(hslt_stats, sel) if h]
            for key, _, get in HSLT_COLUMNS:
                if hs:
                    res[f"{key}_{mode}"] = statistics.mean(get(h) for h in hs)
        res["glossy_vertices_per_small_step"] = statistics.mean(r["perturbed_vertices_per_small_step"] for r in rs)
        table.append(res)
    fields = []
    for r in table:
        fields += [k for k in r if k not in fields]
    with open(os.path.join(out, "speedup.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields, restval="nan")
        w.writeheader()
        w.writerows(table)
    return table


def fmt(x, d=2):
    return "–" if not math.isfinite(x) else f"{x:.{d}f}"


def summary_md(table, sigma_path, out, scenes_order):
    nan = float("nan")
    order = {s: i for i, s in enumerate(scenes_order)}
    table = sorted(table, key=lambda r: (r["variant"] != "baseline", r["variant"], r["light"], order.get(r["scene"], 99)))
    bases = [b for b in BASELINES if any(f"mean_delta_e_vs_{b}" in r for r in table)]
    modes = [m for m in MODES if any(f"acceptance_{m}" in r for r in table)]

    def cell(r, key):
        return f"{fmt(r.get(key, nan))} ({fmt(r.get(key + '_min', nan))}–{fmt(r.get(key + '_max', nan))})"

    def has(m):
        return any(math.isfinite(r.get(f"{m}_vs_{b}_equal_time_ratio", nan)) for r in table for b in bases)

    metrics = [m for m, _ in METRICS if has(m)]
    names = dict(METRICS)
    budgets = sorted({r["longest_budget"] for r in table if "longest_budget" in r})
    tmax = " / ".join(f"{t:g}" for t in budgets) or "–"
    lines = []
    lines.append(
        "Speed-up of local σ against each baseline, per metric: the headline figure (central value; in brackets "
        "the range over the seeds, or the seed pairs for the reference-free relMSE) and which figure it is, the "
        "fitted log–log slopes of error against time (baseline / local), and the equal-time error ratio "
        f"baseline ÷ local at the longest budget ({tmax} s). \"fit\" = the time ratio at matched error on the "
        "fitted curves, used only when both slopes are in the 1/t band (relMSE, reference-free relMSE: "
        f"[{SLOPE_BANDS['relmse'][0]:g}, {SLOPE_BANDS['relmse'][1]:g}]; ΔE ≈ sqrt(MSE): "
        f"[{SLOPE_BANDS['mean_delta_e'][0]:g}, {SLOPE_BANDS['mean_delta_e'][1]:g}]); otherwise (slopes marked "
        "\"out\") the headline is \"equal-time\": the equal-time MSE ratio at the longest budget (the relMSE "
        "ratio, the square of the ΔE ratio), which for 1/t convergence is the speed-up in time and needs no fit:")
    lines.append("")
    head = ["scene", "light", "variant", "vs"]
    for m in metrics:
        head += [f"{names[m]} speed-up", f"{names[m]} slopes", f"{names[m]} ratio at t_max"]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "---|" * len(head))
    flagged = []
    for r in table:
        for b in bases:
            if f"mean_delta_e_vs_{b}" not in r:
                continue
            cells = []
            for m in metrics:
                k = f"{m}_vs_{b}"
                src = r.get(k + "_source", "fit")
                mark = " out" if int(float(r.get(k + "_flagged", 0))) else ""
                cells += [f"{cell(r, k)} {src}",
                          f"{fmt(r.get(k + '_slope_baseline', nan))} / {fmt(r.get(k + '_slope_local', nan))}{mark}",
                          fmt(r.get(k + "_equal_time_ratio", nan))]
                if src != "fit":
                    flagged.append((r, b, m))
            lines.append(f"| {r['scene']} | {r['light']} | {r['variant']} | {b} | " + " | ".join(cells) + " |")
    lines.append("")
    if flagged:
        lines.append("Headlines from the equal-time ratio, not the curve fit, and why:")
        lines.append("")
        for r, b, m in flagged:
            k = f"{m}_vs_{b}"
            lo, hi = SLOPE_BANDS[m]
            ratio = r.get(k + "_equal_time_ratio", nan)
            what = (f"(ΔE ratio {fmt(ratio)})² = {fmt(r.get(k, nan))}" if MSE_POWER[m] == 2
                    else f"{names[m]} ratio {fmt(ratio)}")
            lines.append(f"- {r['scene']}/{r['light']}/{r['variant']}, {names[m]} vs {b}: slopes {b} "
                         f"{fmt(r.get(k + '_slope_baseline', nan))}, local {fmt(r.get(k + '_slope_local', nan))} "
                         f"(band [{lo:g}, {hi:g}]); headline = equal-time {what} at {r['longest_budget']:g} s")
        lines.append("")
    # cost and acceptance per mode
    abbrev = " / ".join(modes)
    lines.append(f"Cost and acceptance per mode (values for {abbrev}; cost = local's time per mutation ÷ "
                 "the baseline's):")
    lines.append("")
    # the retrace move counts the glossy vertices a small step perturbs; the HSLT move perturbs every
    # inner vertex of every path and has its own counters (table below)
    hslt = any(f"hslt_iterations_{m}" in r for r in table for m in modes)
    head = (["scene", "light", "variant"] + [f"cost local÷{b}" for b in bases] +
            ["acceptance", "small-step acceptance", "small-step invalid"] +
            ([] if hslt else ["glossy vertices / small step"]))
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "---|" * len(head))
    for r in table:
        def per_mode(k):
            return " / ".join(fmt(100 * r.get(f"{k}_{m}", nan), 0) for m in modes) + " %"
        lines.append(f"| {r['scene']} | {r['light']} | {r['variant']} | " +
                     " | ".join(fmt(r.get(f"cost_ratio_vs_{b}", nan)) for b in bases) +
                     f" | {per_mode('acceptance')} | {per_mode('small_acceptance')} | {per_mode('small_invalid')} |" +
                     ("" if hslt else f" {fmt(r['glossy_vertices_per_small_step'])} |"))
    if hslt:
        lines.append("")
        lines.append(f"HSLT move per mode (values for {abbrev}; Newton failures per walked proposal; budget share "
                     "= a vertex's σ_j/Σσ_k; capped = the image-space budget, not √(2/π)·σ_j, set the step):")
        lines.append("")
        head = ["scene", "light", "variant"] + [label for _, label, _ in HSLT_COLUMNS]
        lines.append("| " + " | ".join(head) + " |")
        lines.append("|" + "---|" * len(head))
        for r in table:
            cells = []
            for key, _, _ in HSLT_COLUMNS:
                pct = key != "hslt_iterations"
                vals = [r.get(f"{key}_{m}", nan) for m in modes]
                cells.append(" / ".join(fmt(100 * v if pct else v, 0 if pct else 2) for v in vals) +
                             (" %" if pct else ""))
            lines.append(f"| {r['scene']} | {r['light']} | {r['variant']} | " + " | ".join(cells) + " |")
    # averages over the three test scenes (not the null control), baseline rows
    lines.append("")
    for light in sorted({r["light"] for r in table}):
        base = [r for r in table if r["variant"] == "baseline" and r["light"] == light and r["scene"] != "null"]
        if not base:
            continue
        for b in bases:
            for m in metrics:
                name = {"mean_delta_e": "ΔE vs reference", "relmse": "relMSE vs reference",
                        "ref_free_error": "reference-free relMSE"}[m]
                vals = [r.get(f"{m}_vs_{b}", nan) for r in base]
                fin = [v for v in vals if math.isfinite(v)]
                am = statistics.mean(fin) if fin else nan
                neq = sum(1 for r in base if r.get(f"{m}_vs_{b}_source") == "equal-time")
                lines.append(f"- {light} light, {name}, local vs {b}: mean speed-up over "
                             f"{', '.join(r['scene'] for r in base)} = {fmt(am)} (geometric mean {fmt(gmean(vals))}; "
                             f"min {fmt(min(fin) if fin else nan)}, max {fmt(max(fin) if fin else nan)}; "
                             f"{len(base) - neq} from the curve fit, {neq} equal-time ratios)")
    # σ per material and mode
    with open(sigma_path) as f:
        rows = list(csv.DictReader(f))
    agg = {}
    for r in rows:
        if r["variant"] != "baseline":
            continue
        agg.setdefault((r["scene"], r["light"], r["material"]), []).append(r)
    used_modes = [m for m in modes if m != "global" and m != "median"]
    lines.append("")
    lines.append("σ per material: the global value (fit or scene), the median-mode constant, and the σ used at the "
                 "glossy vertices of the small steps (p10 / p50 / p90, count-weighted over the runs):")
    lines.append("")
    head = ["scene", "light", "material", "global σ (source)", "median constant"] + \
           [f"{m} σ p10 / p50 / p90" for m in used_modes] + ["samples (local)"]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "---|" * len(head))
    for (scene, light, mat), rs in sorted(agg.items(), key=lambda kv: (kv[0][1], order.get(kv[0][0], 99), kv[0][2])):
        def wq(mode, k):
            sel = [r for r in rs if r["mode"] == mode and int(float(r["sigma_count"])) > 0]
            tot = sum(int(float(r["sigma_count"])) for r in sel)
            pts = sorted((float(r[k]), int(float(r["sigma_count"]))) for r in sel)
            acc = 0
            for v, c in pts:
                acc += c
                if acc >= tot / 2:
                    return v
            return nan
        med = [float(r["median_sigma"]) for r in rs if r["mode"] == "median" and math.isfinite(float(r["median_sigma"]))]
        loc = sum(int(float(r["sigma_count"])) for r in rs if r["mode"] == "local")
        lines.append(f"| {scene} | {light} | {mat} | {float(rs[0]['global_sigma']):.3g} ({rs[0]['global_sigma_source']}) | "
                     + (f"{statistics.median(med):.3g} ({min(med):.3g}–{max(med):.3g})" if med else "–") + " | "
                     + " | ".join(f"{wq(m, 'sigma_p10'):.3g} / {wq(m, 'sigma_p50'):.3g} / {wq(m, 'sigma_p90'):.3g}"
                                  for m in used_modes) + f" | {loc} |")
    text = "\n".join(lines) + "\n"
    with open(os.path.join(out, "summary.md"), "w") as f:
        f.write(text)
    return text


def small_png(fname):
    """Re-save a PNG with a 256-colour palette (keeps the committed figures small), if PIL exists."""
    try:
        from PIL import Image
    except ImportError:
        return
    Image.open(fname).convert("RGB").quantize(colors=256).save(fname, optimize=True)


def plots(rows, out, a, scenes_order):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    lights = [l for l in ("full", "indirect") if any(r["light"] == l for r in rows)]
    scenes = [s for s in scenes_order if any(r["scene"] == s for r in rows)]
    for metric, ylabel, fname in (("mean_delta_e", "mean CIE76 ΔE vs reference", "convergence_delta_e.png"),
                                  ("ref_free_error", "relMSE(seed a, seed b) / 2", "convergence_ref_free.png")):
        fig, axes = plt.subplots(len(lights), len(scenes), figsize=(3.0 * len(scenes), 2.6 * len(lights)),
                                 squeeze=False, dpi=80)
        for i, light in enumerate(lights):
            for j, scene in enumerate(scenes):
                ax = axes[i][j]
                for mode in [m for m in MODES if any(r["mode"] == m for r in rows)]:
                    colour = MODE_COLOURS[mode]
                    sel = [r for r in rows if r["scene"] == scene and r["light"] == light and r["mode"] == mode
                           and r["variant"] == "baseline"]
                    if not sel:
                        continue
                    ax.loglog([r["seconds"] for r in sel], [r[metric] for r in sel], ".", color=colour, alpha=0.5)
                    bs = sorted({r["time_budget"] for r in sel})
                    t = [gmean([r["seconds"] for r in sel if r["time_budget"] == b]) for b in bs]
                    e = [gmean([r[metric] for r in sel if r["time_budget"] == b]) for b in bs]
                    ax.loglog(t, e, "-", color=colour, label=f"{mode} σ")
                ax.set_title(f"{scene}, {light}", fontsize=9)
                ax.xaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
                ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
                ax.yaxis.set_major_locator(matplotlib.ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
                ax.yaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
                ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
                ax.set_xticks(sorted({r["time_budget"] for r in rows}))
                ax.tick_params(labelsize=6, which="both")
                if i == len(lights) - 1:
                    ax.set_xlabel("seconds", fontsize=8)
                if j == 0:
                    ax.set_ylabel(ylabel, fontsize=8)
                if i == 0 and j == 0:
                    ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(os.path.join(out, fname))
        plt.close(fig)

    # equal-time pairs (Figure 1 analogue): largest budget, first seed, baseline, full light (and indirect)
    import matplotlib.image as mpimg
    tmax = max(r["time_budget"] for r in rows)
    seed = min(r["seed"] for r in rows)
    shown = [m for m in MODES if any(r["mode"] == m for r in rows)]
    for light in lights:
        n = len(shown)
        fig, axes = plt.subplots(len(scenes), 2 * n, figsize=(3.2 * n, 1.75 * len(scenes)), squeeze=False, dpi=64)
        for j, scene in enumerate(scenes):
            ref = os.path.join(a.out, "ref", f"{scene}_{light}.exr")
            for k, mode in enumerate(shown):
                sel = [r for r in rows if r["scene"] == scene and r["light"] == light and r["mode"] == mode
                       and r["variant"] == "baseline" and r["time_budget"] == tmax and r["seed"] == seed]
                if not sel:
                    continue
                img = sel[0]["image"]
                png, dpng = img[:-4] + ".view.png", img[:-4] + ".de.png"
                run([a.imgcompare, "--to-png", img, png])
                run([a.imgcompare, img, ref, "--delta-e-png", dpng, "--delta-e-max", "20"])
                axes[j][k].imshow(mpimg.imread(png), interpolation="nearest")
                axes[j][k].set_title(f"{scene} {mode} σ, {sel[0]['seconds']:.1f} s", fontsize=8)
                axes[j][n + k].imshow(mpimg.imread(dpng), interpolation="nearest")
                axes[j][n + k].set_title(f"ΔE {mode}: {sel[0]['mean_delta_e']:.2f}", fontsize=8)
            for ax in axes[j]:
                ax.set_xticks([])
                ax.set_yticks([])
        fig.tight_layout()
        fname = os.path.join(out, f"equal_time_{light}.png")
        fig.savefig(fname)
        plt.close(fig)
        small_png(fname)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="the < 10 minute preset (default: full)")
    p.add_argument("--out", default=os.path.join(ROOT, "build", "experiment-out"))
    p.add_argument("--build", default=os.path.join(ROOT, "build", "experiment"), help="build dir with the binaries")
    p.add_argument("--render", help="localsigma-render binary [BUILD/examples/renderer/localsigma-render]")
    p.add_argument("--imgcompare", help="localsigma-imgcompare binary")
    p.add_argument("--threads", type=int, default=2, help="threads per render; one render at a time [2]")
    p.add_argument("--scenes", nargs="+",
                   help="built-in names or label=scene.json [quick: %s; full: also %s]" %
                   (" ".join(ANALYTIC_SCENES), " ".join(MESH_SCENES)))
    p.add_argument("--lights", nargs="+", default=["full", "indirect"], choices=["full", "indirect"])
    p.add_argument("--res", type=int)
    p.add_argument("--budgets", type=float, nargs="+", help="time budgets (s)")
    p.add_argument("--seeds", type=int, nargs="+")
    p.add_argument("--ref-spp", type=int)
    p.add_argument("--ablations", nargs="*", default=DEFAULT_ABLATIONS, choices=list(ABLATIONS))
    p.add_argument("--ablation-scenes", nargs="*")
    p.add_argument("--ablation-lights", nargs="*", choices=["full", "indirect"])
    p.add_argument("--ablations-everywhere", nargs="*", choices=list(ABLATIONS),
                   help="ablations run on every scene (in the ablation lights), not only --ablation-scenes")
    p.add_argument("--modes", nargs="+", default=MODES, choices=MODES,
                   help="σ modes of the baseline cells (interleaved in this order, rotated per seed) [%(default)s]")
    p.add_argument("--ablation-modes", nargs="+", choices=MODES, help="σ modes of the ablation cells [--modes]")
    p.add_argument("--small-step", choices=["retrace", "hslt"],
                   help="MLT small step passed to every render (omitted: the renderer's default)")
    p.add_argument("--analyse-only", action="store_true", help="only analyse OUT/runs.csv")
    a = p.parse_args()
    preset = PRESETS["quick" if a.quick else "full"]
    for k, v in preset.items():
        if getattr(a, k) is None:
            setattr(a, k, v)
    a.modes = [m for m in MODES if m in a.modes]  # canonical order
    a.ablation_modes = [m for m in MODES if m in (a.ablation_modes or a.modes)]
    a.render = a.render or os.path.join(a.build, "examples", "renderer", "localsigma-render")
    a.imgcompare = a.imgcompare or os.path.join(a.build, "examples", "renderer", "localsigma-imgcompare")
    a.out = os.path.abspath(a.out)
    os.makedirs(a.out, exist_ok=True)
    scenes_order = [scene_spec(s)[0] for s in a.scenes]
    t0 = time.time()
    if not a.analyse_only:
        with open(os.path.join(a.out, "config.json"), "w") as f:
            json.dump({k: v for k, v in vars(a).items()}, f, indent=2)
        ex = Experiment(a)
        ex.run_all()
        log(f"{ex.renders} MLT renders in {time.time() - t0:.0f} s")
    rows = read_csv(os.path.join(a.out, "runs.csv"))
    table = analyse(rows, a.out)
    text = summary_md(table, os.path.join(a.out, "sigma.csv"), a.out, scenes_order)
    plots(rows, a.out, a, scenes_order)
    print(text)
    log(f"done in {time.time() - t0:.0f} s; results in {a.out}")


if __name__ == "__main__":
    sys.exit(main())
