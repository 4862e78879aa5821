"""`covlm report`: the HTML report of a tiny real run (trained, evaluated, one episode recorded), its files
and links, its numbers against metrics.json, bad sources, and the page in headless Chromium."""

from __future__ import annotations

import json
import shutil
from html.parser import HTMLParser
from pathlib import Path

import pytest
from test_train import tiny_config
from typer.testing import CliRunner

from covlm_mj.cli.main import app
from covlm_mj.evaluation.paper import paper_row
from covlm_mj.evaluation.routes import ROUTES_SEED, generate_entries, route_file_data, write_routes
from covlm_mj.evaluation.stats import format_interval
from covlm_mj.provenance import git_commit
from covlm_mj.report.collect import Clip
from covlm_mj.report.html import pick_clips
from covlm_mj.towns.registry import load_town
from covlm_mj.training.train import train

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


class Links(HTMLParser):
    """Every local src/href of a page, and the rows of each table by id."""

    def __init__(self) -> None:
        super().__init__()
        self.links: list[str] = []
        self.rows: dict[str, int] = {}
        self._table: str | None = None
        self._in_body = False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for key in ("src", "href"):
            if a.get(key) and not a[key].startswith(("#", "http")):
                self.links.append(a[key])
        if tag == "table":
            self._table = a.get("id")
            self.rows[self._table] = 0
        elif tag == "tbody":
            self._in_body = True
        elif tag == "tr" and self._in_body:
            self.rows[self._table] += 1

    def handle_endtag(self, tag):
        if tag == "tbody":
            self._in_body = False


@pytest.fixture(scope="module")
def short_routes(tmp_path_factory) -> Path:
    """Three short town03 routes in regular traffic (the paper's condition, so Table III has a row)."""
    town = load_town("town03")
    entries = generate_entries(town, 3, route_length_m=(20.0, 40.0), density="regular", selection={})
    return write_routes(
        tmp_path_factory.mktemp("routes") / "short03.yaml", route_file_data(town, entries, ROUTES_SEED, {})
    )


@pytest.fixture(scope="module")
def results(tmp_path_factory, short_routes) -> Path:
    """A folder with a tiny covlm run, its evaluation of 2 episodes (the second recorded) and of 1 episode
    with a critical-object scenario."""
    root = tmp_path_factory.mktemp("results")
    run = train(tiny_config("covlm", root / "runs", timesteps=256), progress=False)
    args = ["eval", "--model", str(run), "--town", "town03", "--routes", str(short_routes), "--episodes", "2"]
    result = CliRunner().invoke(app, [*args, "--video-episodes", "1", "--out", str(root / "eval")])
    assert result.exit_code == 0, result.output
    scenario = [*args[:-1], "1", "--scenario", "stopped_vehicle", "--out", str(root / "eval-stopped")]
    result = CliRunner().invoke(app, scenario)
    assert result.exit_code == 0, result.output
    return root


@pytest.fixture(scope="module")
def report(results, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("report")
    result = CliRunner().invoke(app, ["report", f"tiny={results}", "--out", str(out), "--title", "Tiny"])
    assert result.exit_code == 0, result.output
    return out


def test_the_report_holds_tables_figures_episodes_and_a_video_and_every_link_resolves(results, report):
    page = Links()
    page.feed((report / "index.html").read_text())
    assert page.links and all((report / link).is_file() for link in page.links), page.links
    assert {"figures/training_curves.svg", "figures/eval_bars.svg"} <= set(page.links)
    (video,) = [link for link in page.links if link.endswith(".mp4")]
    assert (report / video).with_name(Path(video).stem + ".timeline.json").is_file()
    assert page.rows["table-episodes"] == 3  # two plain episodes and one with a stopped vehicle
    assert page.rows["table-methods"] == 2 and page.rows["table-runs"] == 2  # a scenario is its own row
    assert "town03 · stopped_vehicle" in (report / "index.html").read_text()
    assert page.rows["table-success"] == 1  # one variant, its two conditions side by side
    (run,) = (results / "runs").iterdir()
    assert f"tiny COVLM-RL, {run.name}, town03, episode 1" in (report / "index.html").read_text()


def test_the_reported_numbers_are_the_evaluations(results, report):
    metrics = json.loads((results / "eval" / "metrics.json").read_text())
    html = (report / "index.html").read_text()
    assert "tiny COVLM-RL" in html and "<title>Tiny</title>" in html
    for column in ("SR", "RC", "SM"):
        assert format_interval((metrics[column], *metrics["ci"][column])) in html, column
    board = metrics["leaderboard"]  # CARLA's scores beside the paper's, as metrics.json has them
    table = html[html.index('id="table-leaderboard"') :].split("</table>")[0]
    for key in ("DS", "RC", "IS"):
        assert format_interval((board[key], *board["ci"][key])) in table, key
    episodes = html[html.index('id="table-episodes"') :].split("</thead>")[0]
    assert "<th>IS</th><th>DS</th>" in episodes


def test_the_tables_are_also_written_as_markdown(results, report):
    metrics = json.loads((results / "eval" / "metrics.json").read_text())
    text = (report / "tables.md").read_text()
    methods = text.split("## By method")[1].split("\n## ")[0]
    rows = [line for line in methods.splitlines() if line.startswith("| tiny COVLM-RL")]
    assert len(rows) == 2  # plain and stopped_vehicle, as in the HTML table
    assert format_interval((metrics["SR"], *metrics["ci"]["SR"])) in text
    assert text.startswith("# Tiny\n") and "## Where the numbers come from" in text


def test_the_provenance_table_names_the_commits_that_trained_and_evaluated(report):
    commit = (git_commit()["commit"] or "unknown")[:7]
    html = (report / "index.html").read_text()
    row = html[html.index('id="table-provenance"') :].split("<tbody>")[1].split("</tr>")[0]
    cells = [c.split("</td>")[0] for c in row.split("<td>")[1:]]
    assert cells[0] == "tiny COVLM-RL" and cells[2:] == [commit, commit]


def test_the_paper_table_puts_the_published_numbers_beside_ours(report):
    page = Links()
    page.feed((report / "index.html").read_text())
    assert page.rows["table-paper"] == 1  # the tiny covlm run on town03, which stands for Town03
    html = (report / "index.html").read_text()
    row = html[html.index('id="table-paper"') :].split("<tbody>")[1].split("</tr>")[0]
    cells = [c.split("</td>")[0] for c in row.split("<td>")[1:]]
    assert cells[:3] == ["Town03", "town03", "tiny COVLM-RL"] and cells[4] == "0.70" and cells[6] == "0.88"
    assert paper_row("carla_town02", "rl")["TD"] == 1447.04 and paper_row("town05", "rl") is None


def test_a_model_evaluated_twice_is_one_seed_with_its_larger_evaluation(
    results, short_routes, tmp_path, monkeypatch
):
    (run,) = (results / "runs").iterdir()
    monkeypatch.chdir(results)  # the model named by a relative path this time
    again = ["eval", "--model", f"runs/{run.name}", "--town", "town03", "--routes", str(short_routes)]
    assert CliRunner().invoke(app, [*again, "--episodes", "1", "--out", str(tmp_path / "one")]).exit_code == 0
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "twice"
    args = ["report", f"tiny={tmp_path / 'one'}", f"tiny={results}", "--out", str(out)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    page = Links()
    page.feed((out / "index.html").read_text())
    assert page.rows["table-methods"] == 2 and page.rows["table-episodes"] == 3
    html = (out / "index.html").read_text()
    assert "<code>tiny=one</code>" in html  # a source inside the working directory: named relative to it
    assert f"<code>tiny={results.resolve()}</code>" in html  # one outside it: its absolute path
    row = html.split('id="table-methods"')[1].split("<tbody>")[1]
    assert row.split("</tr>")[0].split("<td>")[2].startswith("1<")  # seeds


def test_an_exported_copy_is_the_same_model_as_its_source(results, short_routes, tmp_path):
    (run,) = (results / "runs").iterdir()
    copy = tmp_path / "exported"
    assert CliRunner().invoke(app, ["export", str(run), "--out", str(copy)]).exit_code == 0
    again = [
        "eval",
        "--model",
        str(copy),
        "--town",
        "town03",
        "--routes",
        str(short_routes),
        "--episodes",
        "2",
    ]
    assert CliRunner().invoke(app, [*again, "--out", str(tmp_path / "copy-eval")]).exit_code == 0
    out = tmp_path / "report"
    result = CliRunner().invoke(
        app, ["report", f"tiny={results}", f"tiny={tmp_path / 'copy-eval'}", "--out", str(out)]
    )
    assert result.exit_code == 0, result.output
    row = (out / "index.html").read_text().split('id="table-methods"')[1].split("<tbody>")[1]
    assert row.split("</tr>")[0].split("<td>")[2].startswith("1<")  # one seed, not two
    other = tmp_path / "other"  # a copy that names another source is another model
    shutil.copytree(copy, other)
    (other / "export.json").write_text(json.dumps({"source": str(tmp_path / "elsewhere")}))
    assert (
        CliRunner().invoke(app, [*again[:2], str(other), *again[3:], "--out", str(tmp_path / "o")]).exit_code
        == 0
    )
    result = CliRunner().invoke(
        app, ["report", f"tiny={results}", f"tiny={tmp_path / 'o'}", "--out", str(out)]
    )
    row = (out / "index.html").read_text().split('id="table-methods"')[1].split("<tbody>")[1]
    assert row.split("</tr>")[0].split("<td>")[2].startswith("2<")


def test_a_stopped_sweeps_own_metrics_do_not_hide_its_later_jobs(results, tmp_path):
    """A sweep writes its own metrics.json as jobs finish; after a stop it lacks the jobs run since."""
    sweep = tmp_path / "sweep"
    shutil.copytree(results / "eval-stopped", sweep)  # the sweep's file: the one job that had finished
    shutil.copytree(results / "eval", sweep / "runs" / "later" / "eval")
    out = tmp_path / "report"
    result = CliRunner().invoke(app, ["report", str(sweep), "--out", str(out)])
    assert result.exit_code == 0, result.output
    page = Links()
    page.feed((out / "index.html").read_text())
    assert page.rows["table-methods"] == 2 and page.rows["table-episodes"] == 3
    assert len([link for link in page.links if link.endswith(".mp4")]) == 1


def test_bad_sources_give_one_error_line(tmp_path):
    (tmp_path / "empty").mkdir()
    for source, message in (
        (str(tmp_path / "missing"), "no such result folder"),
        (str(tmp_path / "empty"), "no evaluation (metrics.json) and no training run"),
    ):
        result = CliRunner().invoke(app, ["report", source, "--out", str(tmp_path / "r")])
        lines = result.output.strip().splitlines()
        assert result.exit_code == 2 and len(lines) == 1 and message in lines[0], result.output


@pytest.mark.skipif(CHROMIUM is None, reason="no chromium (.ci/setup installs it with apt as root)")
def test_the_report_loads_in_headless_chromium_without_errors(report, tmp_path):
    from playwright.sync_api import sync_playwright

    errors: list[str] = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": 1400, "height": 900})
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto((report / "index.html").as_uri())
        page.wait_for_function("document.querySelector('video').readyState >= 1", timeout=20000)
        assert page.locator("#table-episodes tbody tr").count() == 3
        assert page.evaluate("Array.from(document.images).every(i => i.complete && i.naturalWidth > 0)")
        page.screenshot(path=str(tmp_path / "first-screen.png"))
        decisions = page.locator(".dialogues li")
        assert decisions.count() >= 1  # the recorded covlm episode's VLM decisions, on the scrubber
        last = decisions.nth(decisions.count() - 1)
        last.click()
        t = float(last.inner_text().split(" s")[0])
        assert page.evaluate("document.querySelector('video').currentTime") == pytest.approx(t, abs=0.05)
        assert "current" in (last.get_attribute("class") or "")
        page.locator("#table-episodes th", has_text="steps").click()  # sorting keeps every row
        assert page.locator("#table-episodes tbody tr").count() == 3
        browser.close()
    assert (tmp_path / "first-screen.png").stat().st_size > 10_000
    assert not errors, errors


def test_the_chosen_videos_show_each_method_and_outcome_before_any_repeats():
    def clip(label, outcome, k):
        return Clip(Path(f"{label}-{k}.mp4"), {}, label, {"termination_reason": outcome})

    found = [clip("RL", "success", 0), clip("RL", "success", 1), clip("RL", "stuck", 2)]
    found += [clip("COVLM-RL", "collision", 3), clip("COVLM-RL", "success", 4)]
    names = [c.video.stem for c in pick_clips(found, 4)]
    assert names == ["RL-0", "RL-2", "COVLM-RL-3", "COVLM-RL-4"]
    assert [c.video.stem for c in pick_clips(found, 10)][-1] == "RL-1" and pick_clips(found, 0) == []


def test_several_seeds_bring_rliable_tables_and_figures(tmp_path):
    """Over the lights experiment's 3 seeds per method: rliable's aggregates per town and pooled, the
    probability of improvement of COVLM-RL over each method, and their figures, every link resolving."""
    out = tmp_path / "report"
    result = CliRunner().invoke(
        app, ["report", "results/lights/main", "--out", str(out), "--videos", "0", "--reps", "200"]
    )
    assert result.exit_code == 0, result.output
    page = Links()
    page.feed((out / "index.html").read_text())
    assert all((out / link).is_file() for link in page.links), page.links
    assert page.rows["table-rliable"] == 9  # 3 methods x (2 towns + pooled)
    assert page.rows["table-improvement"] == 6  # COVLM-RL > RL and > M-RL, per town and pooled
    assert {
        "figures/rliable_pooled.svg",
        "figures/rliable_profiles.svg",
        "figures/rliable_improvement.svg",
    } <= set(page.links)
    text = (out / "index.html").read_text()
    assert "COVLM-RL &gt; RL" in text
    assert page.rows["table-headline"] == 3  # the first screen: a row per method
    assert text.index('id="headline"') < text.index('id="figures"') < text.index('id="tables"')
    assert "has the highest SR" in text and "P(COVLM-RL &gt; RL) = " in text
    stats = json.loads((out / "rliable.json").read_text())
    assert stats["library"] == "rliable" and set(stats["tasks"]) == {"carla_town02", "carla_town03", "pooled"}
    assert page.rows["table-compute"] == 1  # the sweep's jobs, from its sweep.json


def test_the_compute_table_sums_each_sweeps_finished_jobs(tmp_path):
    from covlm_mj.report.compute import compute_rows

    def sweep(folder, cpus, jobs):
        folder.mkdir(parents=True)
        record = {"engine": "ray", "started": "2026-12-20T10:00:00", "finished": "2026-12-21T09:00:00"}
        record |= {"config": {"cpus_per_job": cpus}, "jobs": jobs}
        (folder / "sweep.json").write_text(json.dumps(record))

    done = {"status": "done", "train_s": 3600.0, "eval_s": 1800.0}
    sweep(tmp_path / "a", 2, [done, {**done, "status": "skipped"}, {"status": "failed", "train_s": 99.0}])
    sweep(tmp_path / "b" / "nested", 1, [done])
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "sweep.json").write_text("{not json")
    header, rows = compute_rows([tmp_path])
    assert header[:6] == ["sweep", "jobs finished", "train (h)", "eval (h)", "CPUs per job", "CPU-hours"]
    assert [r[1:6] for r in rows] == [
        ["2 of 3", "2.00", "1.00", "2", "6.00"],  # 3 wall hours x 2 CPUs; the failed job not counted
        ["1 of 1", "1.00", "0.50", "1", "1.50"],
        ["3", "3.00", "1.50", "", "7.50"],
    ]
    assert rows[0][7] == "2026-12-20 - 2026-12-21" and rows[-1][0] == "total"
