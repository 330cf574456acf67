#!/usr/bin/env python3
"""Self-test of the speed-up estimator of benchmarks/convergence.py, on synthetic error curves
(no renderer, no matplotlib; python3's standard library only). Run by CTest
(convergence_estimator_selftest) or directly: python3 benchmarks/test_convergence.py

1. Curves that barely fall (the ΔE of a cell flattening on the reference's noise): the curve fit
   turns a 10 % error gap into a several-fold "speed-up"; the estimator must flag the cell and
   make the headline the equal-time MSE ratio at the longest budget.
2. Clean 1/t curves with the baseline's MSE twice local's at every time: speed-up 2 from the
   fit, slopes -1 (MSE) and -1/2 (ΔE), nothing flagged.
"""
import csv
import math
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, HERE)
import convergence as cv  # noqa: E402

BUDGETS = [2.0, 4.0, 8.0]
SEEDS = [1, 2, 3]
# per-seed multiplicative scatter of the errors (deterministic, small, different per budget)
JITTER = {(1, 2.0): 1.03, (1, 4.0): 0.98, (1, 8.0): 1.01,
          (2, 2.0): 0.97, (2, 4.0): 1.02, (2, 8.0): 0.99,
          (3, 2.0): 1.00, (3, 4.0): 1.00, (3, 8.0): 1.00}


def rows_from(curves, seeds=SEEDS, scene="synthetic"):
    """curves: mode -> metric -> [error at each budget] -> runs.csv-like rows."""
    rows = []
    for mode, metrics in curves.items():
        for seed in seeds:
            for i, b in enumerate(BUDGETS):
                j = JITTER[(seed, b)]
                rows.append(dict(
                    scene=scene, light="full", mode=mode, variant="baseline", seed=seed, time_budget=b,
                    seconds=b * (1.0 + 0.002 * seed), bootstrap_seconds=0.05, mutations=1000000,
                    acceptance=0.5, small_acceptance=0.6, small_invalid_fraction=0.1,
                    perturbed_vertices_per_small_step=1.0, mutations_per_second=1e6,
                    mean_delta_e=metrics["mean_delta_e"][i] * math.sqrt(j),
                    relmse=metrics["relmse"][i] * j,
                    seed_relmse=2 * metrics["ref_free_error"][i] * j if len(seeds) > 1 else float("nan"),
                    ref_free_error=metrics["ref_free_error"][i] * j if len(seeds) > 1 else float("nan"),
                    image="/nonexistent/run.exr"))
    return rows


def run_analysis(rows):
    """analyse() and summary_md() in a scratch OUT dir -> (table, summary text, speedup.csv rows)."""
    with tempfile.TemporaryDirectory(prefix="convergence_selftest_") as out:
        sigma = os.path.join(out, "sigma.csv")
        with open(sigma, "w", newline="") as f:
            csv.writer(f).writerow(["scene", "light", "variant", "mode", "seed", "time_budget", "material",
                                    "global_sigma", "global_sigma_source", "median_sigma", "sigma_count",
                                    "sigma_p10", "sigma_p50", "sigma_p90"])
        table = cv.analyse(rows, out)
        text = cv.summary_md(table, sigma, out, ["synthetic"])
        with open(os.path.join(out, "speedup.csv")) as f:
            csv_rows = list(csv.DictReader(f))
    return table, text, csv_rows


def gmean_at(rows, mode, metric, budget):
    return cv.gmean([r[metric] for r in rows if r["mode"] == mode and r["time_budget"] == budget])


class BarelyFalling(unittest.TestCase):
    """ΔE lobe 8.2 -> 5.5, local 5.8 -> 5.0 from 2 s to 8 s; relMSE and the reference-free error
    as flat, with equal-time ratios 7.3 and 8.8 at 8 s."""

    @classmethod
    def setUpClass(cls):
        cls.rows = rows_from({
            "lobe": {"mean_delta_e": [8.2, 6.7, 5.5], "relmse": [1.00, 0.85, 0.73],
                     "ref_free_error": [0.95, 0.90, 0.88]},
            "local": {"mean_delta_e": [5.8, 5.4, 5.0], "relmse": [0.13, 0.11, 0.10],
                      "ref_free_error": [0.11, 0.105, 0.10]},
        })
        cls.table, cls.text, cls.csv = run_analysis(cls.rows)
        cls.r = cls.table[0]

    def test_curve_fit_would_invent_a_gain(self):
        # the premise: the fit of these curves claims far more than the 10 % ΔE gap at 8 s
        self.assertGreater(self.r["mean_delta_e_vs_lobe_curve_fit"], 2.5)

    def test_flagged_and_headline_is_equal_time(self):
        for m in ("mean_delta_e", "relmse", "ref_free_error"):
            k = f"{m}_vs_lobe"
            self.assertEqual(self.r[k + "_flagged"], 1, m)
            self.assertEqual(self.r[k + "_source"], "equal-time", m)
            ratio = gmean_at(self.rows, "lobe", m, 8.0) / gmean_at(self.rows, "local", m, 8.0)
            self.assertAlmostEqual(self.r[k + "_equal_time_ratio"], ratio, places=9)
            self.assertAlmostEqual(self.r[k], ratio ** cv.MSE_POWER[m], places=9)
            self.assertFalse(cv.in_band(self.r[k + "_slope_local"], m))
        self.assertAlmostEqual(self.r["mean_delta_e_vs_lobe_equal_time_ratio"], 1.10, delta=0.01)
        self.assertAlmostEqual(self.r["mean_delta_e_vs_lobe"], 1.21, delta=0.02)
        self.assertAlmostEqual(self.r["relmse_vs_lobe"], 7.3, delta=0.05)
        self.assertAlmostEqual(self.r["ref_free_error_vs_lobe"], 8.8, delta=0.05)
        # the seed range is over the same kind of figure
        self.assertLessEqual(self.r["relmse_vs_lobe_min"], self.r["relmse_vs_lobe"] + 1e-9)
        self.assertGreaterEqual(self.r["relmse_vs_lobe_max"], self.r["relmse_vs_lobe"] - 1e-9)
        self.assertLess(self.r["mean_delta_e_vs_lobe_max"], 1.5)

    def test_reported_beside_every_speedup(self):
        row = self.csv[0]
        for m in ("mean_delta_e", "relmse", "ref_free_error"):
            for suffix in ("", "_min", "_max", "_source", "_flagged", "_slope_baseline", "_slope_local",
                           "_equal_time_ratio", "_curve_fit"):
                self.assertIn(f"{m}_vs_lobe{suffix}", row)
        self.assertEqual(row["mean_delta_e_vs_lobe_source"], "equal-time")
        self.assertIn("ratio at t_max", self.text)
        self.assertIn("equal-time", self.text)
        self.assertIn(" out", self.text)
        self.assertIn("synthetic/full/baseline, ΔE vs lobe: slopes lobe -0.29, local -0.11", self.text)
        self.assertIn("headline = equal-time (ΔE ratio 1.10)² = 1.21 at 8 s", self.text)
        # the invented figure is not printed anywhere in the summary
        self.assertNotIn(cv.fmt(self.r["mean_delta_e_vs_lobe_curve_fit"]), self.text)


class CleanOneOverT(unittest.TestCase):
    """MSE ∝ 1/t, the baseline's twice local's at every t (ΔE ∝ sqrt(MSE)): speed-up 2."""

    @classmethod
    def setUpClass(cls):
        def curves(c):
            mse = [c / t for t in BUDGETS]
            return {"mean_delta_e": [10 * math.sqrt(x) for x in mse], "relmse": mse,
                    "ref_free_error": [0.5 * x for x in mse]}
        cls.rows = rows_from({"global": curves(0.2), "local": curves(0.1)})
        cls.table, cls.text, cls.csv = run_analysis(cls.rows)
        cls.r = cls.table[0]

    def test_speedup_two_from_the_fit(self):
        for m, slope in (("mean_delta_e", -0.5), ("relmse", -1.0), ("ref_free_error", -1.0)):
            k = f"{m}_vs_global"
            self.assertEqual(self.r[k + "_flagged"], 0, m)
            self.assertEqual(self.r[k + "_source"], "fit", m)
            self.assertAlmostEqual(self.r[k], 2.0, delta=0.05, msg=m)
            self.assertAlmostEqual(self.r[k + "_slope_baseline"], slope, delta=0.03, msg=m)
            self.assertAlmostEqual(self.r[k + "_slope_local"], slope, delta=0.03, msg=m)
            self.assertAlmostEqual(self.r[k + "_equal_time_ratio"] ** cv.MSE_POWER[m], 2.0, delta=0.02, msg=m)
            self.assertLess(self.r[k + "_min"], self.r[k + "_max"] + 1e-12)
        self.assertNotIn("Headlines from the equal-time ratio", self.text)
        self.assertIn("2.00", self.text)
        self.assertIn("-1.00 / -1.00", self.text)


class OneSeed(unittest.TestCase):
    """One seed: no reference-free error, so no such columns; a single budget cannot be fitted and
    is flagged (equal-time headline)."""

    def test_no_reference_free_columns(self):
        rows = rows_from({"global": {"mean_delta_e": [4, 2.83, 2], "relmse": [0.4, 0.2, 0.1],
                                     "ref_free_error": [0, 0, 0]},
                          "local": {"mean_delta_e": [2.83, 2, 1.41], "relmse": [0.2, 0.1, 0.05],
                                    "ref_free_error": [0, 0, 0]}}, seeds=[1])
        table, text, _ = run_analysis(rows)
        self.assertNotIn("ref-free relMSE speed-up", text)
        self.assertEqual(table[0]["relmse_vs_global_source"], "fit")

    def test_single_budget_flagged(self):
        rows = [r for r in rows_from({"global": {"mean_delta_e": [4, 3, 2], "relmse": [0.4, 0.3, 0.2],
                                                 "ref_free_error": [0.2, 0.15, 0.1]},
                                      "local": {"mean_delta_e": [2, 1.5, 1], "relmse": [0.1, 0.075, 0.05],
                                                "ref_free_error": [0.05, 0.04, 0.025]}})
                if r["time_budget"] == 8.0]
        table, _, _ = run_analysis(rows)
        self.assertEqual(table[0]["relmse_vs_global_source"], "equal-time")
        self.assertAlmostEqual(table[0]["relmse_vs_global"], 4.0, delta=0.01)


class Cli(unittest.TestCase):
    def test_help(self):
        r = subprocess.run([sys.executable, os.path.join(HERE, "convergence.py"), "--help"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.assertEqual(r.returncode, 0, r.stderr)
        for opt in ("--quick", "--analyse-only", "--out", "--modes", "equal-time"):
            self.assertIn(opt, r.stdout)


if __name__ == "__main__":
    unittest.main(verbosity=2)
