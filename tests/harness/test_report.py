"""`harness report`: the page of a results directory, checked in a real browser.

The runs are real (`harness eval` and `harness run` on the tiny preset), the learned run's
GIF loads its real checkpoint and draws its heatmaps, and the committed Deng et al. run
stands for a run whose checkpoint is not on this machine. The page is opened in Debian's
headless Chromium through selenium and chromium-driver (`.ci/run` installs both): every
image must load and the console must stay clean; a screenshot is kept in
test-artifacts/ for the reader.
"""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

from harness.cli import main
from harness.report.report_gifs import GifJob, chosen_jobs, validate_gifs
from harness.report.table_html import render_html
from harness.report.table_render import Cell, Column, Row, RowGroup, Table, emphasise

REPO = Path(__file__).resolve().parents[2]
# a committed run whose checkpoint is not committed (results/README.md)
COMMITTED_LEARNED_RUN = REPO / "results" / "runs" / "deng-corner-small"
SCREENSHOT = REPO / "test-artifacts" / "report-chromium.png"
CHROMIUM = ("/usr/bin/chromium", "/usr/bin/chromedriver")


# ---- the parts, without the simulator -----------------------------------------------------

def test_html_table_spans_headers_escapes_and_marks_like_the_other_formats() -> None:
    table = emphasise(Table(
        caption="rates <%>", stub="Method",
        columns=(Column(("measured", "Corner")), Column(("measured", "Half"))),
        groups=(RowGroup("Seen", (
            Row("a<b", (Cell(value=50.0, interval=(40.0, 60.0)), Cell(value=10.0))),
            Row("c", (Cell(value=20.0, marker="a"), Cell(state="missing"))),
            Row("noop (floor)", (Cell(value=90.0), Cell(value=90.0)), ranked=False,
                rule_above=True))),),
        footnotes=("a: preset tiny & more",)))
    html = render_html(table)
    assert '<th scope="col" colspan="2">measured</th>' in html
    assert "<th scope=\"row\">a&lt;b</th>" in html and "rates &lt;%&gt;" in html
    assert '<strong>50.0</strong> <span class="ci">[40.0, 60.0]</span>' in html
    assert "<u>20.0</u><sup>a</sup>" in html  # the floor's 90.0 is not ranked
    assert "<td>90.0</td>" in html and 'class="rule unranked"' in html
    assert "<td>?</td>" in html and "<li>a: preset tiny &amp; more</li>" in html


def _job(method: str, task: str, split: str) -> GifJob:
    return GifJob(method=method, task=task, split=split, seed=0, sim_preset="tiny",
                  sim_config={}, size=64, checkpoint=None, label=method)


def test_gif_choices() -> None:
    jobs = [_job("noop", "corner", "ut"), _job("noop", "corner", "si"),
            _job("noop", "half", "usi"), _job("oracle", "corner", "si")]
    assert [(j.method, j.task, j.split) for j in chosen_jobs(jobs, "first")] == [
        ("noop", "corner", "si"), ("oracle", "corner", "si"), ("noop", "half", "usi")]
    assert len(chosen_jobs(jobs, "all")) == 4 and chosen_jobs(jobs, "none") == []
    with pytest.raises(ValueError, match="unknown --gifs 'some'; valid choices: none, first, all"):
        validate_gifs("some")


@pytest.mark.parametrize(("arguments", "message"), [
    (["no-such-dir", "--out", "x"], "no-such-dir: not a directory"),
    (["RUNS", "--out", "x", "--gifs", "some"], "unknown --gifs 'some'; valid choices"),
    (["RUNS", "--out", "x", "--ci", "exact"], "unknown interval 'exact'; valid intervals"),
    (["RUNS", "--out", "x", "--rate", "speed"], "unknown rate 'speed'; valid rates"),
    (["EMPTY", "--out", "x"], "no summary.json found under"),
])
def test_bad_input_is_refused_in_one_line(tmp_path: Path, capsys, monkeypatch, arguments,
                                          message) -> None:
    monkeypatch.chdir(tmp_path)
    shutil.copytree(COMMITTED_LEARNED_RUN, tmp_path / "RUNS" / COMMITTED_LEARNED_RUN.name)
    (tmp_path / "EMPTY").mkdir()
    assert main(["report", *arguments]) == 2
    error = capsys.readouterr().err.strip()
    assert message in error and len(error.splitlines()) == 1
    assert not (tmp_path / "x").exists()


def test_a_missing_checkpoint_is_said_in_its_cell(tmp_path: Path, monkeypatch) -> None:
    """The committed learned runs name checkpoints that were never committed: the page is
    made, and each of their GIF cells says why it has none, without running anything."""
    monkeypatch.chdir(REPO)  # the table's published numbers: results/published-results.json
    runs = tmp_path / "runs"
    shutil.copytree(COMMITTED_LEARNED_RUN, runs / COMMITTED_LEARNED_RUN.name)
    assert main(["report", str(runs), "--out", str(tmp_path / "page"), "--gifs", "all",
                 "--no-progress"]) == 0
    page = (tmp_path / "page" / "index.html").read_text()
    checkpoint = json.loads((COMMITTED_LEARNED_RUN / "summary.json").read_text())["checkpoint"]
    assert f"not drawn: the checkpoint {checkpoint} is not on this machine" in page
    assert "published (BiFold paper, SoftGym)" in page and "Deng et al." in page
    assert not list((tmp_path / "page" / "gifs").iterdir())


# ---- real runs, a real page, a real browser -----------------------------------------------

@pytest.fixture(scope="module")
def report(tmp_path_factory) -> SimpleNamespace:
    """Tiny runs of the oracle, the noop floor and a learned method (deng, whose policy
    gives heatmaps), the committed deng run without its checkpoint, and their report."""
    pytest.importorskip("torch", reason="the learned run needs the learning extra")
    tmp = tmp_path_factory.mktemp("report")
    runs, cache = tmp / "runs", tmp / "cache"
    common = ["--task", "corner", "--preset", "tiny", "--episodes", "1", "--split", "si",
              "--workers", "1", "--no-progress", "--cache", str(cache)]
    for method in ("oracle", "noop"):
        assert main(["eval", "--method", method, "--out", str(runs / method), *common]) == 0
    assert main(["run", "--method", "deng", "--method-preset", "tiny", "--demos", "2",
                 "--device", "cpu", "--out", str(runs / "deng-tiny"), *common]) == 0
    shutil.copytree(COMMITTED_LEARNED_RUN, runs / COMMITTED_LEARNED_RUN.name)
    out = tmp / "page"
    arguments = ["report", str(runs), "--out", str(out), "--gifs", "all", "--cache", str(cache)]
    started = time.monotonic()
    assert main(arguments) == 0
    first = time.monotonic() - started
    return SimpleNamespace(runs=runs, out=out, arguments=arguments, first_seconds=first)


@pytest.mark.slow
@pytest.mark.xdist_group("report")
def test_the_page_has_every_part(report) -> None:
    page = (report.out / "index.html").read_text()
    gifs = sorted(p.name for p in (report.out / "gifs").glob("*.gif"))
    assert [g.split("-seed")[0] for g in gifs] == ["deng-corner-si", "noop-corner-si",
                                                   "oracle-corner-si"]
    assert (report.out / "chart.png").stat().st_size > 0
    for part in ("<h2>Table I</h2>", "noop (floor)", "oracle (reference)", "Deng et al.",
                 "published (BiFold paper, SoftGym)", "cluster bootstrap",
                 "heatmaps under each method step", "no heatmaps (the method gives none)",
                 "is not on this machine", "<h2>Provenance</h2>", "tiny ("):
        assert part in page, part
    for forbidden in ("http://", "https://", "<script", "<link"):  # offline, self-contained
        assert forbidden not in page


@pytest.mark.slow
@pytest.mark.xdist_group("report")
def test_a_rerun_reuses_the_gifs(report) -> None:
    before = {p: p.stat().st_mtime_ns for p in (report.out / "gifs").iterdir()}
    started = time.monotonic()
    assert main(report.arguments) == 0
    assert time.monotonic() - started < report.first_seconds / 2
    assert {p: p.stat().st_mtime_ns for p in (report.out / "gifs").iterdir()} == before


def _browser():
    webdriver = pytest.importorskip("selenium.webdriver",
                                    reason="selenium is not installed (the test extra)")
    from selenium.webdriver.chrome.service import Service

    missing = [path for path in CHROMIUM if not Path(path).exists()]
    if missing:
        pytest.skip(f"{' and '.join(missing)} not installed (apt-get install chromium "
                    "chromium-driver; .ci/run does)")
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM[0]
    for argument in ("--headless=new", "--no-sandbox", "--disable-gpu",
                     "--window-size=1400,1000"):
        options.add_argument(argument)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service(CHROMIUM[1]), options=options)


@pytest.mark.slow
@pytest.mark.xdist_group("report")
def test_the_page_renders_in_chromium(report, capsys) -> None:
    browser = _browser()
    try:
        browser.get((report.out / "index.html").resolve().as_uri())
        images = browser.execute_script(
            "return Array.from(document.images).map(i => [i.getAttribute('src'), i.complete, "
            "i.naturalWidth])")
        rows = browser.execute_script(
            "return document.querySelectorAll('figure.results-table tbody tr').length")
        height = browser.execute_script("return document.documentElement.scrollHeight")
        browser.set_window_size(1400, min(height + 50, 12000))
        SCREENSHOT.parent.mkdir(exist_ok=True)
        assert browser.save_screenshot(str(SCREENSHOT))
        console = browser.get_log("browser")
    finally:
        browser.quit()
    with capsys.disabled():
        print(f"\nreport screenshot: {SCREENSHOT}")
    assert rows >= 3 * 4  # a group row and the oracle, noop and deng rows per split
    assert len(images) == 4  # the chart and three GIFs
    broken = [src for src, complete, width in images if not complete or width == 0]
    assert not broken, f"images that did not load: {broken}"
    assert not [entry for entry in console if entry["level"] in ("SEVERE", "WARNING")], console
