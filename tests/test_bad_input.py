"""The bad-input suite: every CLI command and every town-file field, given bad values, answers with one
line on stderr that names the value, a non-zero exit, no traceback and no files left behind; fuzzed town
files and `--set` values never raise anything but the package's own errors."""

from __future__ import annotations

import copy
import json
import os
import sys
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from covlm_mj.cli.main import main
from covlm_mj.towns.schema import TownFileError, parse_town_spec
from covlm_mj.training.config import ConfigError, flatten, resolve_config

BASE_TOWN = {
    "name": "tee",
    "nodes": {"w": [0, 0], "c": [80, 0], "e": [160, 0], "n": [80, 90]},
    "roads": [
        {"id": "wc", "from": "w", "to": "c"},
        {"id": "ce", "from": "c", "to": "e"},
        {"id": "cn", "from": "c", "to": "n", "via": [[85, 45]]},
    ],
    "junctions": [{"node": "c"}],
    "crosswalks": [{"road": "wc", "s": 20}],
    "buildings": [{"center": [40, 30], "size": [10, 10]}],
    "building_rows": [{"start": [100, 20], "end": [150, 20]}],
    "parks": [{"polygon": [[100, -30], [150, -30], [150, -60]], "trees": 3}],
    "tree_rows": [{"start": [0, -20], "end": [60, -20]}],
    "props": [{"type": "cone", "at": [20, 2]}],
    "street_lights": [{"road": "ce"}],
    "construction_zones": [{"road": "ce", "start": 20, "end": 40}],
}


def _set(path: str, value):
    """A mutation of BASE_TOWN: the value at a dotted path (list indices as numbers) replaced."""

    def mutate(town: dict) -> dict:
        node = town
        *parents, leaf = [int(p) if p.isdigit() else p for p in path.split(".")]
        for p in parents:
            node = node[p]
        node[leaf] = value
        return town

    return mutate


#: (case id, mutation, text the error line must contain)
TOWN_CASES = [
    ("coordinate-huge", _set("nodes.e", [1e12, 0]), "1000000000000"),
    ("coordinate-inf", _set("nodes.e", [float("inf"), 0]), "inf"),
    ("coordinate-nan", _set("nodes.e", [float("nan"), 0]), "nan"),
    ("coordinate-text", _set("nodes.e", ["east", 0]), "east"),
    ("node-arity", _set("nodes.e", [1, 2, 3]), "nodes.e"),
    ("nodes-coincide", _set("nodes.e", [80.2, 0.1]), "'c' and 'e'"),
    ("zero-length-road", _set("roads.2.via", [[80, 0]]), "'cn'"),
    ("overlapping-roads", _set("roads.2.via", [[120, 0.5], [120, 60]]), "'ce' and 'cn'"),
    ("unknown-node", _set("roads.0.to", "nowhere"), "nowhere"),
    ("same-node", _set("roads.0.to", "w"), "'w'"),
    ("duplicate-road", _set("roads.1.id", "wc"), "'wc'"),
    ("lanes-none", _set("roads.0.lanes", [0, 0]), "[0, 0]"),
    ("lanes-many", _set("roads.0.lanes", [9, 1]), "[9, 1]"),
    ("lane-width", _set("roads.0.lane_width", 100), "100"),
    ("sidewalk", _set("roads.0.sidewalk", -1), "-1"),
    ("speed-limit", _set("roads.0.speed_limit_kmh", 0), "speed_limit_kmh"),
    ("junction-node", _set("junctions.0.node", "zz"), "zz"),
    ("junction-type", _set("junctions.0.type", "spiral"), "spiral"),
    ("junction-radius", _set("junctions.0.radius", 1), "radius"),
    ("crosswalk-road", _set("crosswalks.0.road", "zz"), "zz"),
    ("crosswalk-width", _set("crosswalks.0.width", 0), "width"),
    ("building-size", _set("buildings.0.size", [0.1, 10]), "0.1"),
    ("building-height", _set("buildings.0.height", 1000), "1000"),
    ("building-kind", _set("buildings.0.kind", "castle"), "castle"),
    ("building-row-depth", _set("building_rows.0.depth", 0), "depth"),
    ("park-polygon", _set("parks.0.polygon", [[0, 0], [1, 1]]), "polygon"),
    ("park-trees", _set("parks.0.trees", -3), "-3"),
    ("tree-row-spacing", _set("tree_rows.0.spacing", 0), "spacing"),
    ("prop-type", _set("props.0.type", "rocket"), "rocket"),
    ("street-light-road", _set("street_lights.0.road", "zz"), "zz"),
    ("street-light-spacing", _set("street_lights.0.spacing", 1), "spacing"),
    ("construction-order", _set("construction_zones.0.end", 10), "end (10"),
    ("construction-road", _set("construction_zones.0.road", "zz"), "zz"),
    ("unknown-key", _set("roads.0.colour", "red"), "colour"),
    ("top-level-key", _set("weather", "rain"), "weather"),
    ("lane-width-town", _set("lane_width", 1), "lane_width"),
    ("no-roads", _set("roads", []), "roads"),
]


def run_cli(args: list[str], cwd: Path, capsys) -> tuple[int, str, str]:
    """`covlm ARGS` as the console script runs it, in `cwd`: (exit code, stdout, stderr)."""
    old_argv, old_cwd = sys.argv, os.getcwd()
    sys.argv = ["covlm", *args]
    os.chdir(cwd)
    try:
        with pytest.raises(SystemExit) as exited:
            main()
    finally:
        sys.argv = old_argv
        os.chdir(old_cwd)
    out, err = capsys.readouterr()
    return int(exited.value.code or 0), out, err


def assert_one_line(code: int, err: str, expected: str) -> None:
    assert code != 0
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:"), err
    assert expected in lines[0], (expected, lines[0])
    assert "Traceback" not in err


def files_under(folder: Path) -> set[Path]:
    return {p for p in folder.rglob("*")}


@pytest.mark.parametrize(("case", "mutate", "expected"), TOWN_CASES, ids=[c[0] for c in TOWN_CASES])
def test_town_field_errors_are_one_line(case, mutate, expected, tmp_path, capsys):
    town = tmp_path / "town.yaml"
    town.write_text(yaml.safe_dump(mutate(copy.deepcopy(BASE_TOWN))))
    before = files_under(tmp_path)
    code, out, err = run_cli(["towns", "show", str(town), "--out", "map.png"], tmp_path, capsys)
    assert code == 2
    assert_one_line(code, err, expected)
    assert str(town) in err  # the file is named
    assert files_under(tmp_path) == before  # no map.png


def test_the_base_town_is_valid(tmp_path, capsys):
    town = tmp_path / "town.yaml"
    town.write_text(yaml.safe_dump(BASE_TOWN))
    code, out, err = run_cli(["towns", "show", str(town), "--out", "map.png"], tmp_path, capsys)
    assert code == 0, err
    assert (tmp_path / "map.png").is_file()


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        (b"name: t\nnodes: {a: [0, 0]\n", "not valid YAML"),
        (b"- just\n- a list\n", "mapping at top level"),
        ("name: caf\u00e9\n".encode("latin-1"), "not UTF-8"),
        (b"", "mapping at top level"),
    ],
    ids=["yaml-syntax", "top-level-list", "latin-1", "empty"],
)
def test_unreadable_town_files_are_one_line(content, expected, tmp_path, capsys):
    town = tmp_path / "town.yaml"
    town.write_bytes(content)
    code, _, err = run_cli(["towns", "show", str(town), "--out", "map.png"], tmp_path, capsys)
    assert code == 2
    assert_one_line(code, err, expected)
    assert str(town) in err


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """A finished 128-step mrl run (shared by the cases that need a run directory)."""
    from test_train import tiny_config

    from covlm_mj.training.train import train

    return train(tiny_config("mrl", tmp_path_factory.mktemp("runs"), timesteps=128), progress=False)


def corrupt_copy(run: Path, tmp: Path, name: str, content: bytes) -> Path:
    import shutil

    copy_dir = tmp / f"broken-{name.replace('.', '-')}"
    shutil.copytree(run, copy_dir)
    (copy_dir / name).write_bytes(content)
    return copy_dir


#: (case id, arguments (RUN = the tiny run, BROKEN:<file> = a copy of it with that file corrupted), text)
CLI_CASES = [
    ("train-method", ["train", "--method", "sac"], "'sac'"),
    ("train-preset", ["train", "--preset", "turbo"], "'turbo'"),
    ("train-backend", ["train", "--backend", "gpt9"], "'gpt9'"),
    ("train-density", ["train", "--density", "jam"], "jam"),
    ("train-town", ["train", "--town", "atlantis"], "atlantis"),
    ("train-timesteps", ["train", "--timesteps", "0"], "0 is too small"),
    ("train-n-envs", ["train", "--n-envs", "-2"], "-2 is too small"),
    ("train-set-zero", ["train", "--set", "ppo.n_steps=0"], "ppo.n_steps must be >= 1, got 0"),
    ("train-set-negative", ["train", "--set", "ppo.n_steps=-1"], "got -1"),
    ("train-set-typo", ["train", "--set", "ppo.nsteps=5"], "nsteps"),
    ("train-set-type", ["train", "--set", "ppo.n_steps=many"], "many"),
    ("train-set-syntax", ["train", "--set", "ppo.n_steps"], "ppo.n_steps"),
    (
        "train-lambda-nan",
        ["train", "--lambda", "nan"],
        "consistency.coef (--lambda) must be a finite number >= 0, got nan",
    ),
    (
        "train-lambda-inf",
        ["train", "--lambda", "inf"],
        "consistency.coef (--lambda) must be a finite number >= 0, got inf",
    ),
    ("train-lambda-neg-inf", ["train", "--lambda", "-inf"], "must be a finite number >= 0, got -inf"),
    ("train-lambda-negative", ["train", "--lambda", "-0.5"], "must be a finite number >= 0, got -0.5"),
    (
        "train-set-lambda-nan",
        ["train", "--set", "consistency.coef=.nan"],
        "consistency.coef (--lambda) must be a finite number >= 0, got nan",
    ),
    (
        "train-set-clip-nan",
        ["train", "--set", "ppo.clip_range=.nan"],
        "ppo.clip_range must be a finite number, got nan",
    ),
    (
        "train-set-lr-inf",
        ["train", "--set", "ppo.learning_rate=.inf"],
        "ppo.learning_rate must be a finite number, got inf",
    ),
    (
        "train-set-grad-nan",
        ["train", "--set", "ppo.max_grad_norm=.nan"],
        "ppo.max_grad_norm must be a finite number, got nan",
    ),
    (
        "train-set-temperature",
        ["train", "--set", "consistency.temperature=0"],
        "consistency.temperature must be > 0, got 0",
    ),
    (
        "resume-lambda-nan",
        ["train", "--resume", "RUN", "--lambda", "nan"],
        "must be a finite number >= 0, got nan",
    ),
    ("train-resume-missing", ["train", "--resume", "nowhere"], "nowhere"),
    ("train-preset-yaml", ["train", "--preset", "BADYAML"], "not valid YAML"),
    ("eval-model", ["eval", "--model", "nowhere"], "nowhere"),
    ("eval-episodes", ["eval", "--model", "RUN", "--episodes", "0"], "--episodes must be >= 1, got 0"),
    ("eval-town", ["eval", "--model", "RUN", "--town", "atlantis"], "atlantis"),
    ("eval-density", ["eval", "--model", "RUN", "--density", "jam"], "jam"),
    ("eval-model-zip", ["eval", "--model", "BROKEN:model.zip"], "model.zip"),
    (
        "eval-vecnormalize",
        ["eval", "--model", "BROKEN:vecnormalize.pkl", "--episodes", "1"],
        "vecnormalize.pkl",
    ),
    ("eval-config", ["eval", "--model", "BROKEN:config.yaml"], "config.yaml"),
    ("resume-state", ["train", "--resume", "BROKEN:state.json"], "state.json"),
    ("resume-method", ["train", "--resume", "RUN", "--method", "rl"], "'mrl' -> 'rl'"),
    ("render-suffix", ["render-episode", "--out", "ep.txt"], "ep.txt"),
    ("render-dir", ["render-episode", "--out", "."], "."),
    ("render-unwritable", ["render-episode", "--out", "/proc/ep.mp4"], "/proc"),
    ("render-policy", ["render-episode", "--policy", "nowhere", "--out", "ep.mp4"], "nowhere"),
    ("render-fps", ["render-episode", "--fps", "0"], "0 is too small"),
    ("drive-town", ["drive", "--town", "atlantis"], "atlantis"),
    ("drive-episodes", ["drive", "--episodes", "0"], "0 is too small"),
    ("towns-show", ["towns", "show", "atlantis"], "atlantis"),
    ("vlm-ask-backend", ["vlm", "ask", "--backend", "gpt9"], "gpt9"),
    ("vlm-dataset-town", ["vlm", "dataset", "--out", "d", "--train-town", "atlantis"], "atlantis"),
    (
        "vlm-dataset-count",
        ["vlm", "dataset", "--out", "d", "--train-town-episodes", "0"],
        "0 is too small (the minimum is 1) (see covlm vlm dataset --help)",
    ),  # fmt: skip
    ("vlm-train-aux-head", ["vlm", "train", "--data", "d", "--out", "m", "--aux-head", "size"], "'size'"),
    (
        "vlm-train-vision-width",
        ["vlm", "train", "--data", "d", "--out", "m", "--vision-width", "100"],
        "--vision-width 100 does not divide into 3 heads: use a multiple of 32",
    ),
    (
        "vlm-train-no-data",
        ["vlm", "train", "--data", "nowhere", "--out", "m"],
        "nowhere: no such dataset folder; make one with covlm vlm dataset --out nowhere",
    ),
    (
        "vlm-train-not-a-dataset",
        ["vlm", "train", "--data", "EMPTYDIR", "--out", "m"],
        "(no manifest.json, which every dataset has); make one with covlm vlm dataset --out",
    ),
    (
        "vlm-train-data-file",
        ["vlm", "train", "--data", "BADYAML", "--out", "m"],
        "a file, not a dataset folder",
    ),
    (
        "vlm-evaluate-no-data",
        ["vlm", "evaluate", "--model", "seg", "--data", "nowhere"],
        "no such dataset folder",
    ),
    ("plot-curves", ["plot-curves", "nowhere", "--out", "c.png"], "nowhere"),
    ("sweep-method", ["sweep", "--methods", "sac", "--out", "sw"], "sac"),
    ("sweep-seeds", ["sweep", "--seeds", "x-y", "--out", "sw"], "x-y"),
    ("bench-section", ["bench", "--section", "gpu", "--out", "b.json"], "gpu"),
    ("unknown-option", ["train", "--colour", "red"], "--colour (see covlm train --help)"),
]


#: Cases that give their one line but exit 1, not 2 (ffmpeg fails to open the file after the path check).
NOT_YET_EXIT_2 = {"render-unwritable"}


@pytest.mark.parametrize(("case", "args", "expected"), CLI_CASES, ids=[c[0] for c in CLI_CASES])
def test_cli_bad_input_is_one_line(case, args, expected, tiny_run, tmp_path, capsys):
    args = [str(tiny_run) if a == "RUN" else a for a in args]
    if "BADYAML" in args:
        broken = tmp_path / "preset.yaml"
        broken.write_text("ppo: {n_steps: [1\n")
        args = [str(broken) if a == "BADYAML" else a for a in args]
    if "EMPTYDIR" in args:  # a folder, but no dataset in it
        (tmp_path / "empty").mkdir()
        args = [str(tmp_path / "empty") if a == "EMPTYDIR" else a for a in args]
    for k, a in enumerate(args):
        if a.startswith("BROKEN:"):
            name = a.split(":", 1)[1]
            args[k] = str(corrupt_copy(tiny_run, tmp_path, name, b"\x80garbage{"))
    work = tmp_path / "cwd"
    work.mkdir()
    run_state = sorted((p.name, p.stat().st_mtime_ns) for p in tiny_run.iterdir())
    code, out, err = run_cli(args, work, capsys)
    assert_one_line(code, err, expected)
    assert code == 2 or case in NOT_YET_EXIT_2, (case, code)
    assert not list(work.iterdir()), list(work.iterdir())  # nothing left behind
    assert sorted((p.name, p.stat().st_mtime_ns) for p in tiny_run.iterdir()) == run_state


# --- fuzzing ------------------------------------------------------------------------------------------------
LEAVES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**15), 10**15),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.lists(st.floats(-1e6, 1e6), max_size=4),
)


def _paths(data, prefix=()):
    if isinstance(data, dict):
        for k, v in data.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(data, list) and data and not all(isinstance(x, (int, float)) for x in data):
        for i, v in enumerate(data):
            yield from _paths(v, (*prefix, i))
    yield prefix


TOWN_PATHS = [p for p in _paths(BASE_TOWN) if p]


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.sampled_from(TOWN_PATHS), LEAVES), min_size=1, max_size=3))
def test_fuzzed_town_files_raise_only_town_errors(mutations):
    town = copy.deepcopy(BASE_TOWN)
    for path, value in mutations:
        node = town
        try:
            for p in path[:-1]:
                node = node[p]
            node[path[-1]] = value
        except (KeyError, IndexError, TypeError):
            continue
    try:
        parse_town_spec(json.loads(json.dumps(town, default=str)), "fuzz.yaml")
    except TownFileError as err:
        assert "\n" not in str(err) and str(err).startswith("fuzz.yaml")


SET_KEYS = sorted(flatten(resolve_config("covlm", "fast").to_dict()))


@settings(max_examples=150, deadline=None)
@given(
    st.one_of(st.sampled_from(SET_KEYS), st.text(max_size=20)),
    st.one_of(st.text(max_size=20), st.integers().map(str), st.floats().map(str)),
)
def test_fuzzed_set_values_raise_only_config_errors(key, value):
    try:
        resolve_config("covlm", "fast", sets=[f"{key}={value}"])
    except ConfigError as err:
        assert "\n" not in str(err)
    except ValueError as err:  # a dataclass's own range check, through build_config
        raise AssertionError(f"not a ConfigError: {type(err).__name__}: {err}") from None


def test_eval_says_when_it_uses_a_checkpoint(tiny_run, tmp_path, capsys):
    import shutil

    run = tmp_path / "interrupted"
    shutil.copytree(tiny_run, run)
    (run / "model.zip").unlink()
    args = ["eval", "--model", str(run), "--episodes", "1", "--density", "empty"]
    code, out, _ = run_cli(args, tmp_path, capsys)
    assert code == 0
    assert f"note: {run} has no model.zip (an interrupted run): evaluating {run / 'checkpoint.zip'}" in out
