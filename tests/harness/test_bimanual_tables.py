"""`harness table --layout table3` and `--layout table2`: the BiFold paper's bimanual tables
(harness/report/table_bimanual.py).

Table III reads real runs: the oracle and the noop floor on `bimanual_towel` (tiny preset,
one si episode each), evaluated here (slow on a cold cache; a session that ran
tests/harness/test_bimanual_oracle.py has the towel's references already). Table II reads
image_metrics.json files in the format benchmarks/image_metrics.py writes (its metrics are
tested on hand-made maps in
tests/baselines/common/test_image_metrics.py, and on a real tiny checkpoint in
tests/baselines/common/test_bimanual_runs.py)."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest

from harness.cli import main
from harness.evaluation import EvalConfig, evaluate
from harness.report.table_bimanual import step_means

REPO = Path(__file__).resolve().parents[2]
PUBLISHED = json.loads((REPO / "results" / "published-results.json").read_text())


@pytest.fixture(scope="module")
def towel_runs(tmp_path_factory, shared_cache) -> Path:
    """The oracle's and the noop's si runs on bimanual_towel, under one directory."""
    root = tmp_path_factory.mktemp("bimanual-runs")
    for method in ("oracle", "noop"):
        evaluate(EvalConfig(method=method, task="bimanual_towel", out=root / method,
                            splits=("si",), episodes=1, seed=0, sim_preset="tiny",
                            cache_dir=shared_cache, progress=False))
    return root


def _table(capsys, *args: str) -> str:
    capsys.readouterr()
    assert main(["table", *args]) == 0
    return capsys.readouterr().out


def _rows(markdown: str) -> dict[str, list[str]]:
    """Row label -> its cells, for the rows of the first group that holds each label."""
    rows: dict[str, list[str]] = {}
    lines = markdown.splitlines()
    if any(line.startswith("|---|") for line in lines):  # the header rows are not rows
        lines = lines[next(i for i, line in enumerate(lines) if line.startswith("|---|")):]
    for line in lines:
        if line.startswith("| ") and not line.startswith("| **"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            rows.setdefault(cells[0], cells[1:])
    return rows


@pytest.mark.slow  # the runs: about a minute on a cold cache
def test_table3_of_real_oracle_and_noop_runs(towel_runs, capsys):
    """The paper's layout: garments (skirt, top, trousers, tshirt, then our towel) x
    (error mm, mIoU %, success %); the oracle scores 0 mm, 100 % and 100 %; the noop's
    cells are its records' means; no run is `?`, never zero."""
    text = _table(capsys, "--layout", "table3", str(towel_runs))
    header = text.splitlines()[0]
    garments = ["Skirt", "Top", "Trousers", "T-shirt", "Towel"]
    metrics = ["Error (mm)", "mIoU (%)", "Success IoU>=80 (%)"]
    assert header == "| Method / Garment | " + " | ".join(
        f"{g} {m}" for g in garments for m in metrics) + " |"
    rows = _rows(text)
    assert rows["oracle (reference)"][12:] == ["0.0", "100.0", "100.0"]
    assert rows["oracle (reference)"][:12] == ["?"] * 12
    summary = json.loads((towel_runs / "noop" / "summary.json").read_text())["splits"]["si"]
    assert rows["noop (floor)"][12:] == [f"{1000 * summary['mean_error_m']:.1f}",
                                         f"{100 * summary['mask_iou']:.1f}",
                                         f"{100 * summary['success_rate']:.1f}"]
    assert summary["mean_error_m"] > 0.01 and summary["success_rate"] < 1.0
    assert "random (floor)" not in rows  # floors without runs only with --floors
    assert "| **Seen instructions** |" in text and "published" not in text


@pytest.mark.slow
def test_table3_with_the_published_rows_intervals_and_other_formats(towel_runs, capsys):
    text = _table(capsys, "--layout", "table3", str(towel_runs), "--published", "--floors",
                  "--ci")
    lines = text.splitlines()
    group = lines.index("| **published (BiFold paper, SoftGym)** |" + " |" * 15)
    published = _rows("\n".join(lines[group + 1:]))
    error, miou, success = (PUBLISHED["table3_bimanual_softgym"][k]
                            for k in ("error_mm", "miou", "success_iou80"))
    # the paper's rows, garment by garment; no towel in the paper (blank, not zero)
    assert published["BiFold"][9:12] == [f"**{error['bifold']['tshirt']}**",
                                        f"**{miou['bifold']['tshirt']}**",
                                        f"**{success['bifold']['tshirt']}**"]
    assert published["Deng et al."][:3] == [str(error["deng"]["skirt"]),
                                            str(miou["deng"]["skirt"]),
                                            str(success["deng"]["skirt"])]
    assert published["BiFold w/o context"][12:] == ["", "", ""]
    measured = _rows("\n".join(lines[:group]))
    assert measured["BiFold"] == ["?"] * 15  # a paper method with no run here
    assert measured["random (floor)"] == ["?"] * 15
    assert measured["oracle (reference)"][12:] == ["0.0 [0.0, 0.0]", "100.0 [100.0, 100.0]",
                                                   "100.0 [100.0, 100.0]"]
    assert "cluster bootstrap over episodes" in text
    cells = list(csv.DictReader(io.StringIO(_table(
        capsys, "--layout", "table3", str(towel_runs), "--format", "csv"))))
    towel = {c["column"]: c for c in cells if c["row"] == "oracle (reference)"
             and c["group"] == "Seen instructions" and c["column"].startswith("Towel")}
    assert float(towel["Towel Success IoU>=80 (%)"]["value"]) == 100.0
    assert str(towel_runs / "oracle") in towel["Towel Error (mm)"]["provenance"]
    latex = _table(capsys, "--layout", "table3", str(towel_runs), "--format", "latex")
    assert r"\multicolumn{3}{c}{Towel}" in latex and r"Success IoU>=80 (\%)" in latex


def test_the_rates_basis_sets_the_steps_of_the_error_and_iou():
    """Error and IoU are pooled over the steps the rate counts: every scored step for
    success_rate, the method's steps otherwise; a reference-diverged episode is not
    scored and a step without values is left out."""
    def step(acts, error, iou):
        return {"method_acts": acts, "success": iou >= 0.8, "error_m": error,
                "mask_iou": iou}
    records = [{"split": "ut", "episode": 0, "seed": 0, "status": "ok",
                "steps": [step(False, 0.0, 1.0), step(True, 0.04, 0.5)]},
               {"split": "ut", "episode": 1, "seed": 1, "status": "reference_diverged",
                "steps": []},
               {"split": "ut", "episode": 2, "seed": 2, "status": "diverged",
                "steps": [step(True, 0.02, 0.7),
                          {"method_acts": True, "success": False, "error_m": None,
                           "mask_iou": None}]}]
    every = step_means(records, "ut", "success_rate")
    assert set(every.error) == {("ut", 0), ("ut", 2)}
    assert sum(o.successes for o in every.error.values()) == pytest.approx(0.06)
    assert sum(o.trials for o in every.iou.values()) == 3
    method = step_means(records, "ut", "method_step_success_rate")
    assert method.iou[("ut", 0)].successes == 0.5 and method.iou[("ut", 0)].trials == 1


def _image_metrics(path: Path, method: str, values: list[float], **extra) -> Path:
    path.mkdir(parents=True, exist_ok=True)
    keys = ("ap_5", "ap_10", "ap_20", "ap_50", "kp_mse_px", "quantile")
    data = {"kind": "image_metrics", "method": method, "split": "val", "dataset": "d",
            "steps": 10, "image_size": [224, 224], "demos_per_task": 2,
            "metrics": {**dict(zip(keys, values, strict=True)), "keypoints": 40},
            "floor": method == "random", **extra}
    (path / "image_metrics.json").write_text(json.dumps(data))
    return path / "image_metrics.json"


def test_table2_rows_and_the_published_group(tmp_path, capsys):
    _image_metrics(tmp_path / "deng", "deng", [10.0, 20.0, 30.0, 40.0, 9.0, 80.0])
    _image_metrics(tmp_path / "bifold", "bifold", [50.0, 60.0, 70.0, 80.0, 4.0, 95.0])
    _image_metrics(tmp_path / "floor", "random", [0.0, 1.0, 2.0, 20.0, 60.0, 50.0])
    text = _table(capsys, "--layout", "table2", str(tmp_path), "--published")
    lines = text.splitlines()
    assert lines[0] == ("| Method | AP5 | AP10 | AP20 | AP50 | KP-MSE (px) | "
                        "Quantile (%) |")
    group = next(i for i, line in enumerate(lines) if "**published" in line)
    measured, published = _rows("\n".join(lines[:group])), _rows("\n".join(lines[group:]))
    labels = list(measured)
    assert labels == ["Deng et al.", "BiFold w/o context", "BiFold", "random (floor)"]
    assert [c.split("<sup>")[0] for c in measured["BiFold"]] == [
        "**50.0**", "**60.0**", "**70.0**", "**80.0**", "**4.0**", "**95.0**"]  # lowest MSE
    assert measured["BiFold w/o context"] == ["?"] * 6
    assert measured["random (floor)"][0].split("<sup>")[0] == "0.0"  # shown, not ranked
    paper = PUBLISHED["table2_bimanual_image_metrics"]
    assert published["Deng et al."] == [f"{v:.1f}" for v in paper["deng"]]
    assert published["BiFold w/o context"][4] == "**1.1**"  # the paper's best KP-MSE


@pytest.mark.parametrize(("args", "message"), [
    (["--layout", "table7"], "valid layouts: table1, table4, table2, table3"),
    (["--layout", "table3", "--compare", "oracle", "noop"], "--compare is for the layouts"),
    (["--layout", "table2"], "no image_metrics.json found in"),
    (["--layout", "table3"], "no summary.json of a bimanual task"),
])
def test_bad_input_is_one_line(tmp_path, capsys, args, message):
    assert main(["table", *args, str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err


def test_a_broken_image_metrics_file_is_one_line(tmp_path, capsys):
    (tmp_path / "image_metrics.json").write_text(json.dumps({"kind": "summary"}))
    assert main(["table", "--layout", "table2", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "is not written by benchmarks/image_metrics.py" in err and "\n" not in err
    _image_metrics(tmp_path, "bifold", [1.0] * 6)
    data = json.loads((tmp_path / "image_metrics.json").read_text())
    del data["metrics"]["quantile"]
    (tmp_path / "image_metrics.json").write_text(json.dumps(data))
    assert main(["table", "--layout", "table2", str(tmp_path)]) == 2
    assert "lacks quantile" in capsys.readouterr().err
