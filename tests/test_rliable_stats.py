"""rliable's statistics across seeds: score matrices (runs x towns), known values, seeded intervals, and
the tables and files eval and sweep write."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import stats as scipy_stats

from covlm_mj.evaluation.heldout import POOLED_TOWN
from covlm_mj.evaluation.rliable_stats import (
    HELDOUT_POOL,
    POOLED,
    RliableConfig,
    aggregate_rows,
    improvement_pairs,
    improvement_rows,
    rliable_summary,
    run_scores,
    score_matrices,
    write_rliable,
)

FAST = RliableConfig(reps=300)


def result(method: str, seed: int, town: str, sr: float) -> tuple[list, dict]:
    return [], {"method": method, "run": f"{method}-seed{seed}", "town": town, "SR": sr}


def test_scores_are_runs_by_towns_and_pooled_takes_the_towns_every_run_has():
    results = [result("covlm", s, t, 0.1 * s + (t == "b")) for s in range(3) for t in ("a", "b")]
    results += [result("rl", s, "a", 0.2) for s in range(2)] + [result("rl", 0, "b", 0.3)]
    results.append(result("covlm", 0, POOLED_TOWN, 0.9))  # a pooled held-out row is no task
    results.append(([], {"method": "expert", "run": "expert", "town": "a", "SR": 1.0}))  # nor the expert
    per_town = run_scores(results, FAST, lambda m: m["method"])
    assert set(per_town) == {"a", "b"} and len(per_town["a"]["covlm"]) == 3 and "expert" not in per_town["a"]
    matrices = score_matrices(per_town)
    assert matrices["a"]["covlm"].shape == (3, 1) and matrices["b"]["rl"].shape == (1, 1)
    assert POOLED not in matrices  # rl-seed1 has no town b: no town set all runs share but one
    per_town["b"]["rl"]["rl-seed1"] = 0.4
    pooled = score_matrices(per_town)[POOLED]
    assert pooled["covlm"].shape == (3, 2) and pooled["rl"].shape == (2, 2)
    np.testing.assert_allclose(pooled["covlm"][:, 1] - pooled["covlm"][:, 0], 1.0)


def test_the_held_out_pool_leaves_the_unseen_town_and_the_other_towns_out():
    """`covlm eval --town heldout` also drives the unseen town (its own eval routes): the pool's task
    takes the held-out towns alone, so its P(x > y) does not count the unseen row's episodes twice."""
    towns = ("carla_town02", "carla_town03", "carla_town01", "carla_town10hd", "proc_grid_1000000")
    results = [
        result(m, s, t, 0.1 * s + i) for m in ("covlm", "rl") for s in range(3) for i, t in enumerate(towns)
    ]
    matrices = score_matrices(run_scores(results, FAST, lambda m: m["method"]))
    assert matrices[POOLED]["covlm"].shape == (3, 5)
    pool = matrices[HELDOUT_POOL]["rl"]
    assert pool.shape == (3, 3)  # Town01, Town10HD, the grid: not the seen or the unseen town
    np.testing.assert_allclose(pool[:, 0], [2.0, 2.1, 2.2])
    only_pool = [r for r in results if r[1]["town"] not in towns[:2]]
    assert HELDOUT_POOL not in score_matrices(run_scores(only_pool, FAST, lambda m: m["method"]))  # = pooled
    summary = rliable_summary(results, FAST, first="covlm")
    assert "covlm > rl" in summary["tasks"][HELDOUT_POOL]["improvement"]


def test_known_values_iqm_and_a_method_that_always_wins():
    sr = [0.0, 0.1, 0.5, 0.55, 0.6, 0.65, 0.9, 0.95]  # all below covlm's 1.0: P(covlm > rl) = 1
    results = [result("covlm", s, "a", 1.0) for s in range(4)]
    results += [result("rl", s, "a", v) for s, v in enumerate(sr)]
    summary = rliable_summary(results, FAST, first="covlm")
    task = summary["tasks"]["a"]
    assert task["methods"]["covlm"]["IQM"] == [1.0, 1.0, 1.0]
    assert task["methods"]["covlm"]["optimality gap"] == [0.0, 0.0, 0.0]
    iqm, lo, hi = task["methods"]["rl"]["IQM"]
    assert iqm == pytest.approx(scipy_stats.trim_mean(sr, 0.25)) and lo <= iqm <= hi and lo < hi
    assert task["methods"]["rl"]["mean"][0] == pytest.approx(np.mean(sr))
    # rliable's median is over tasks of the runs' mean: with one town, the mean
    assert task["methods"]["rl"]["median"][0] == pytest.approx(np.mean(sr))
    assert task["improvement"] == {"covlm > rl": [1.0, 1.0, 1.0]}
    profile = task["profiles"]["rl"]
    assert profile["fraction"][0] == pytest.approx(7 / 8) and profile["tau"][-1] == 1.0  # SR > 0: 7 of 8
    assert rliable_summary(results, FAST, first="covlm") == summary  # seeded: the same intervals


def test_no_statistics_over_single_runs_and_pairs_start_from_covlm():
    assert rliable_summary([result("covlm", 0, "a", 0.5), result("rl", 0, "a", 0.2)], FAST) is None
    assert improvement_pairs(["rl", "covlm", "mrl"], "covlm") == [("covlm", "rl"), ("covlm", "mrl")]
    assert improvement_pairs(["rl", "mrl"], "covlm") == [("rl", "mrl")] and improvement_pairs(["rl"]) == []
    assert improvement_pairs(["x RL", "x COVLM-RL"], "COVLM-RL") == [("x COVLM-RL", "x RL")]  # labelled


def test_tables_and_files(tmp_path):
    results = [
        result(m, s, t, 0.2 * s) for m in ("covlm", "rl") for s in range(3) for t in ("carla_town02", "x")
    ]
    summary = rliable_summary(results, FAST, first="covlm")
    header, rows = aggregate_rows(summary)
    assert header == ["town", "method", "runs", "IQM", "mean", "median", "optimality gap"]
    assert [r[:3] for r in rows[:2]] == [
        ["carla_town02 (seen)", "covlm", "3"],
        ["carla_town02 (seen)", "rl", "3"],
    ]
    assert {r[0] for r in rows} == {"carla_town02 (seen)", "x", POOLED}
    assert [r[:2] for r in improvement_rows(summary)[1]] == [
        [t, "covlm > rl"] for t in ("carla_town02 (seen)", "x", POOLED)
    ]
    paths = write_rliable(tmp_path, summary)
    assert json.loads(paths[0].read_text()) == json.loads(json.dumps(summary))
    assert "| pooled | covlm > rl | 0.50 [" in paths[1].read_text()  # equal scores: P = 0.5
    assert write_rliable(tmp_path / "none", None) == []
