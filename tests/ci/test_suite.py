#!/usr/bin/env python3
"""ci/suite: its report on hand-made cells (no runs), and its run command's cells (--dry-run).

Run by ctest (label unit) from the repository root, or alone: python3 tests/ci/test_suite.py
"""

import json
import os
import re
import subprocess
import sys
import tempfile
import unittest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SUITE = os.path.join(REPO, "ci", "suite")
SENSOR = ["sensor.base=d435i-424", "sensor.depth.rate_hz=15"]


def metrics(scenario, mode, seed, ate, map_rmse=None, tracked=1.0, precision=None, correct=0, matched=0,
            match_rate=None, within_maps=None):
    matching = {"precision": precision, "match_rate": match_rate, "correct": correct, "matched": matched,
                "detected": 10} if precision is not None else {"precision": None, "match_rate": None,
                                                                "correct": None, "matched": None}
    return {"version": "0.test", "scenario": scenario, "mode": mode, "seed": seed, "frames": 100,
            "tracked_fraction": tracked, "failed": tracked < 0.5, "ate_rmse_m": ate,
            "ate_within_maps_rmse_m": within_maps, "map_rmse_m": map_rmse, "wall_matching": matching,
            "wall_detection": {"precision": 0.8, "recall": 0.6} if mode != "orb" else None}


def write_cell(root, tag, scenario, mode, seed, sets, m):
    cell = os.path.join(root, tag, scenario, mode, "seed%d" % seed)
    run = os.path.join(cell, scenario, mode, "run%d" % (seed - 1))
    os.makedirs(run)
    with open(os.path.join(run, "metrics.json"), "w") as f:
        json.dump(m, f)
    command = ("build/bench/bimslam run scenarios/%s.yaml --mode %s --first-run %d --runs 1 --threads 1 %s "
               "--out out/suite/%s/%s/%s/seed%d" % (scenario, mode, seed - 1, " ".join("--set " + s for s in sets),
                                                    tag, scenario, mode, seed))
    with open(os.path.join(cell, "cell.json"), "w") as f:
        json.dump({"commit": "abc1234", "machine": "2 cores, Test CPU, 8.0 GiB", "date": "2025-01-01 00:00 UTC",
                   "tag": tag, "mode": mode, "seed": seed, "sets": sets, "command": command, "exit_code": 0}, f)
    record_path = os.path.join(root, tag, "suite.json")
    record = {"tag": tag, "sets": sets, "invocations": []}
    if os.path.exists(record_path):
        with open(record_path) as f:
            record = json.load(f)
    invocation = "ci/suite --tag %s scenarios/%s.yaml" % (tag, scenario)
    if invocation not in record["invocations"]:
        record["invocations"].append(invocation)
    with open(record_path, "w") as f:
        json.dump(record, f)


def report(*folders):
    result = subprocess.run(["bash", SUITE, "report"] + list(folders), cwd=REPO, capture_output=True, text=True)
    if result.returncode != 0:
        raise AssertionError(result.stderr)
    return result.stdout


def first_table(md):
    """The lines of the first Markdown table."""
    lines = md.splitlines()
    start = next(i for i, l in enumerate(lines) if l.startswith("|"))
    end = next((i for i in range(start, len(lines)) if not lines[i].startswith("|")), len(lines))
    return lines[start:end]


class Report(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.root = os.path.join(self.tmp.name, "suite")
        # Two scenarios, walls and bim, two seeds each; the bim runs of s2 lose track at seed 2
        # and have a flattering within-maps ATE that must never show.
        for seed, (w1, b1, w2, b2) in {1: (0.200, 0.100, 0.400, 0.300), 2: (0.300, 0.140, 0.500, 9.0)}.items():
            write_cell(self.root, "base", "s1", "walls", seed, SENSOR, metrics("s1", "walls", seed, w1, 0.050))
            write_cell(self.root, "base", "s1", "bim", seed, SENSOR,
                       metrics("s1", "bim", seed, b1, 0.040, precision=0.9 if seed == 1 else 1.0,
                               correct=9 if seed == 1 else 10, matched=10, match_rate=1.0, within_maps=0.011))
            write_cell(self.root, "base", "s2", "walls", seed, SENSOR, metrics("s2", "walls", seed, w2, 0.080))
            write_cell(self.root, "base", "s2", "bim", seed, SENSOR,
                       metrics("s2", "bim", seed, b2, 0.060, tracked=1.0 if seed == 1 else 0.9, precision=0.5,
                               correct=5, matched=10, match_rate=0.8, within_maps=0.013))
            # The prior omitting a fifth of its walls: s1's mean ATE 20 % up, s2's 10 %.
            omit = SENSOR + ["prior.omit=0.2"]
            write_cell(self.root, "base+omit-0.2", "s1", "bim", seed, omit,
                       metrics("s1", "bim", seed, 0.144, precision=1.0, correct=1, matched=1, match_rate=0.5))
            write_cell(self.root, "base+omit-0.2", "s2", "bim", seed, omit,
                       metrics("s2", "bim", seed, 5.115, precision=1.0, correct=1, matched=1, match_rate=0.5))

    def tearDown(self):
        self.tmp.cleanup()

    def test_first_table_is_the_full_ate(self):
        md = report(self.root)
        table = first_table(md)
        self.assertIn("**full ATE (mm)**", table[0])
        self.assertLess(table[0].index("full ATE"), table[0].index("map RMSE"))
        self.assertNotIn("within", md.lower())
        self.assertNotIn("11.0", md)  # the within-maps figures
        # mean ± sample std over the seeds, with the counts behind the strict precision.
        self.assertIn("| s1 | bim | 2 | 120.0 ± 28.3 | 40.0 ± 0.0 | 95.0 ± 7.1 | 19 / 20 | 80.0 ± 0.0 | "
                      "60.0 ± 0.0 | 100.0 ± 0.0 |", md)
        self.assertIn("| s1 | walls | 2 | 250.0 ± 70.7 | 50.0 ± 0.0 | – | – |", md)
        self.assertIn("| s2 | bim | 2 | 4650.0 ± 6151.8 |", md)
        # The mean row per mode averages the scenarios' means.
        self.assertIn("| **mean** (2 scenarios) | bim |  | 2385.0 | 50.0 | 72.5 |", md)

    def test_diff_against_walls_as_the_paper(self):
        md = report(self.root)
        # s1: (250 - 120) / 250 = +52.0 %; s2: (450 - 4650) / 450 = -933.3 %; mean of the two.
        self.assertIn("| s1 | 250.0 | 120.0 | +52.0 % | 50.0 | 40.0 | +20.0 % |", md)
        self.assertIn("| s2 | 450.0 | 4650.0 | -933.3 % | 80.0 | 60.0 | +25.0 % |", md)
        self.assertIn("| **mean** (2 scenarios) | 350.0 | 2385.0 | -440.7 % | 65.0 | 50.0 | +22.5 % |", md)

    def test_robustness_against_the_unperturbed_tag(self):
        md = report(self.root)
        self.assertIn("## Robustness of bim to the prior (nominal: tag `base`)", md)
        self.assertIn("omit 0.2 = tag `base+omit-0.2`", md)
        self.assertIn("| s1 | 120.0 ± 28.3 | 100.0 | 144.0 ± 0.0 | 50.0 | +20.0 % |", md)
        self.assertIn("| s2 | 4650.0 ± 6151.8 | 80.0 | 5115.0 ± 0.0 | 50.0 | +10.0 % |", md)
        self.assertIn("| **mean** (2 scenarios) | 2385.0 | 90.0 | 2629.5 | 50.0 | +15.0 % |", md)

    def test_failed_runs_are_dashes(self):
        write_cell(self.root, "lost", "s1", "bim", 1, SENSOR, metrics("s1", "bim", 1, 0.5, 0.1, tracked=0.3))
        write_cell(self.root, "lost", "s1", "bim", 2, SENSOR, metrics("s1", "bim", 2, 0.5, 0.1, tracked=0.4))
        md = report(self.root)
        self.assertIn("| s1 | bim | 2 (2 failed) | – | – |", md)

    def test_cells_that_crashed_are_named(self):
        cell = os.path.join(self.root, "base", "s1", "bim", "seed3")
        os.makedirs(cell)
        with open(os.path.join(cell, "cell.json"), "w") as f:
            json.dump({"tag": "base", "scenario": "scenarios/s1.yaml", "mode": "bim", "seed": 3, "exit_code": 3}, f)
        md = report(self.root)
        self.assertIn("**Cells without results** (not in the tables): base s1 bim seed 3 (exit 3).", md)
        self.assertIn("| s1 | bim | 2 |", md)

    def test_stamped_without_absolute_paths(self):
        md = report(self.root)
        self.assertRegex(md, r"at commit \S+ on \d{4}-\d\d-\d\d \d\d:\d\d UTC \(\d+ cores, ")
        self.assertIn("made at commit abc1234", md)
        self.assertIn("ci/suite --tag base scenarios/s1.yaml", md)
        self.assertIn("--first-run 0 --runs 1", md)
        self.assertNotIn(self.tmp.name, md)
        self.assertIsNone(re.search(r"(^|[\s`(])/(work|tmp|home|root)/", md), md)


class Run(unittest.TestCase):
    def test_cells_vary_the_noise_seed_and_keep_the_building(self):
        with tempfile.TemporaryDirectory() as tmp:
            result = subprocess.run(["bash", SUITE, "--dry-run", "--mode", "walls,bim", "--seeds", "1-2", "--tag", "t",
                                     "--set", "slam.walls.segmenter=geometric", "--out", tmp, "scenarios/default.yaml"],
                                    cwd=REPO, capture_output=True, text=True)
            self.assertEqual(result.returncode, 0, result.stderr)
            lines = result.stdout.splitlines()
            self.assertEqual(len(lines), 4, result.stdout)
            self.assertIn("build/bench/bimslam run scenarios/default.yaml --mode walls --first-run 0 --runs 1 ", lines[0])
            self.assertIn(" --first-run 1 --runs 1 ", lines[1])
            for line in lines:
                self.assertNotIn("--set seed=", line)
                self.assertIn("--set sensor.base=d435i-424 --set sensor.depth.rate_hz=15 "
                              "--set slam.walls.segmenter=geometric --out ", line)
                self.assertNotIn(tmp, line)
            self.assertTrue(lines[3].endswith("/t/default/bim/seed2"), lines[3])
            self.assertEqual(os.listdir(tmp), [])  # a dry run writes nothing

    def test_robustness_tags(self):
        result = subprocess.run(["bash", SUITE, "robustness", "--dry-run", "--seeds", "1", "--out", "out/suite-test",
                                 "scenarios/default.yaml"], cwd=REPO, capture_output=True, text=True)
        self.assertEqual(result.returncode, 0, result.stderr)
        lines = result.stdout.splitlines()
        self.assertEqual([l.split("--out ")[1] for l in lines],
                         ["out/suite-test/%s/default/bim/seed1" % t for t in
                          ("base", "base+omit-0.2", "base+omit-0.3", "base+deviate-moderate", "base+deviate-severe")])
        self.assertIn("--set prior.omit=0.3 --out", lines[2])
        self.assertIn("--set prior.deviate=severe --out", lines[4])

    def test_a_tag_keeps_its_overrides(self):
        with tempfile.TemporaryDirectory() as tmp:
            os.makedirs(os.path.join(tmp, "t"))
            with open(os.path.join(tmp, "t", "suite.json"), "w") as f:
                json.dump({"tag": "t", "sets": SENSOR, "invocations": []}, f)
            result = subprocess.run(["bash", SUITE, "--dry-run", "--tag", "t", "--set", "slam.walls.segmenter=geometric",
                                     "--out", tmp, "scenarios/default.yaml"], cwd=REPO, capture_output=True, text=True)
            self.assertEqual(result.returncode, 2)
            self.assertIn("choose another --tag", result.stderr)


if __name__ == "__main__":
    unittest.main(verbosity=2)
