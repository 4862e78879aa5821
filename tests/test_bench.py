"""`covlm bench`: the JSON it writes has every section's keys; figures are medians with spread."""

import json
import subprocess
import sys

import pytest

from covlm_mj.bench.env import overhead_ratio
from covlm_mj.bench.suite import SECTIONS, BenchConfig, table_rows
from covlm_mj.bench.timing import Figure


def test_figure_is_median_and_spread():
    fig = Figure.of([3.0, 1.0, 10.0, 2.0])
    assert fig.median == 2.5 and fig.spread == (1.0, 10.0) and fig.repeats == 4
    assert fig.to_dict(0) == {"median": 2.0, "spread": [1.0, 10.0]}  # round(2.5) = 2, banker's rounding
    with pytest.raises(ValueError, match="at least one"):
        Figure.of([])


def test_overhead_ratio_is_step_time_over_the_floor():
    # 10 substeps at 50k/s = 200 us, + 300 us render = 500 us floor; 1000 steps/s = 1000 us -> 2.0
    assert overhead_ratio(1000.0, 50_000.0, 10, 300e-6) == pytest.approx(2.0)
    assert overhead_ratio(5000.0, 50_000.0, 10, 0.0) == pytest.approx(1.0)


def test_bad_config_names_the_value():
    with pytest.raises(ValueError, match="unknown bench section.*'?gpu'?.*allowed: physics"):
        BenchConfig(sections=("gpu",))
    with pytest.raises(ValueError, match="unknown town 'atlantis'"):
        BenchConfig.quick(towns=("atlantis",))


def _check_physics(data, town):
    assert data["physics"][town]["mj_substeps_per_s"]["median"] > 0


def _check_env(data, town):
    assert set(data["env"][town]) == {"empty", "regular", "front", "all", "covlm"}
    for mode in ("regular", "front", "all"):
        assert data["env"][town][mode]["overhead_ratio"] > 0


def _check_render(data, town):
    assert {"env", "seg_vlm", "internvl"} <= set(data["render"][town])


def _check_vlm(data, town):
    assert data["vlm"]["seg"]["median"] > 0 and data["vlm"]["oracle"]["median"] > 0
    emb = data["vlm"]["embedding"]
    assert emb["reasoner"] == "v4" and 1 <= emb["distinct"] <= emb["plans"] == data["vlm"]["queries"]
    assert emb["computed"]["median"] > 0 and emb["stored"]["median"] > 0


def _check_train(data, town):
    assert set(data["train"]) == {"rl", "mrl", "covlm"}
    assert data["train"]["rl"]["1"]["train_steps_per_s"]["median"] > 0


def _check_memory(data, town):
    assert data["memory"]["env_process_peak_mb"] > 0


def _check_peers(data, town):
    assert "published" in data["peers"] or "skipped" in data["peers"]


def _check_batched(data, town):
    b = data["batched"]
    assert b["town"] == town and {"regular", "covlm", "processes", "train"} <= set(b)
    for mode in ("regular", "covlm"):
        assert b[mode]["single env"]["world_steps_per_s"]["median"] > 0
        assert all(r["x_single"] > 0 for k, r in b[mode].items() if k.startswith("K="))
    assert all(r["overhead_ratio"] > 0 for k, r in b["regular"].items() if k.startswith("K="))


CHECKS = {name[len("_check_") :]: fn for name, fn in list(globals().items()) if name.startswith("_check_")}


def run_quick_bench(tmp_path, sections: tuple[str, ...]) -> str:
    """`covlm bench --quick` over `sections` in a process of its own, as a user runs it (the bench's
    single-threaded llvmpipe stays out of this one); checks the JSON, the table and the markdown."""
    out = tmp_path / "bench.json"
    md = tmp_path / "bench.md"
    picked = [a for s in sections for a in ("--section", s)]
    args = ["bench", "--quick", "--repeats", "1", "--out", str(out), "--md", str(md), *picked]
    result = subprocess.run(
        [sys.executable, "-m", "covlm_mj.cli.main", *args], capture_output=True, text=True
    )
    output = result.stdout + result.stderr
    assert result.returncode == 0, output
    data = json.loads(out.read_text())
    assert set(sections) <= set(data)
    for key in ("cpu", "cores", "mujoco", "torch", "MUJOCO_GL", "gl_renderer"):
        assert key in data["machine"]
    town = data["config"]["towns"][0]
    for section in sections:
        CHECKS[section](data, town)
    rows = table_rows(data)
    assert {r[0] for r in rows} == set(sections)
    assert "steps/s" in output
    table = md.read_text().splitlines()
    assert table[0].startswith("Machine: ") and len(table) == 4 + len(rows)
    return output


def test_bench_quick_writes_the_fast_sections(tmp_path):
    output = run_quick_bench(tmp_path, ("physics", "render", "vlm", "peers"))
    assert "panoramas/s" in output


@pytest.mark.slow
def test_bench_quick_writes_every_section(tmp_path):
    assert set(CHECKS) == set(SECTIONS)
    run_quick_bench(tmp_path, SECTIONS)
