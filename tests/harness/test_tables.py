"""`harness table`: Table I / IV from hand-made summary.json and records.jsonl files.

No simulator: every run here is written by `_run` from step flags, summarised with the
metric's own harness.protocol.metrics.summarise_split, as harness.evaluation.summarise does.
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
import shlex
import shutil
import subprocess
from pathlib import Path

import pytest

from harness.cli import main
from harness.protocol.metrics import summarise_split
from harness.protocol.records import append_record
from harness.report.intervals import Outcome, bootstrap_interval, paired_difference, wilson_interval
from harness.report.table_render import Cell, Column, Row, RowGroup, Table, emphasise, render_latex

REPO = Path(__file__).resolve().parents[2]
TASKS = ("corner", "triangle", "half", "tshirt", "trousers")
SPLITS = ("si", "usi", "ut")
#: a README table: the command that prints it in the begin marker, then exactly its output
README_BLOCK = re.compile(r"<!-- harness table: begin \((harness table [^)]*)\) -->\n(.*?)\n"
                          r"<!-- harness table: end -->", re.S)

# An episode: a list of (method_acts, success) steps.
Episode = list[tuple[bool, bool]]


def _run(root: Path, method: str, task: str, splits: dict[str, list[Episode]],
         demos: int | None = None, seed: int = 0, preset: str = "default",
         sim_config: dict | None = None, statuses: dict[str, list[str]] | None = None,
         extra: dict | None = None, name: str | None = None) -> Path:
    """A run directory with records.jsonl and the summary.json harness.evaluation writes.

    `statuses`: per split, each episode's record status ("ok" where not given:
    "method_error", "diverged"; harness.evaluation.score_episode), counted as its
    `_split_summary` counts them; `extra`: keys that replace the summary's."""
    out = root / (name or f"{method}-{task}-{preset}-{demos}-{seed}")
    out.mkdir(parents=True)
    records, summary_splits = [], {}
    for split, episodes in splits.items():
        split_records = []
        status = (statuses or {}).get(split, [])
        for e, steps in enumerate(episodes):
            split_records.append({
                "split": split, "episode": e, "seed": seed + e,
                "status": status[e] if e < len(status) else "ok", "run": "x",
                "steps": [{"index": i, "method_acts": acts, "success": ok, "error_m": 0.0,
                           "mask_iou": 1.0} for i, (acts, ok) in enumerate(steps)]})
        records += split_records
        summary_splits[split] = {
            **summarise_split(split_records),
            "method_error_episodes": sum(r["status"] == "method_error" for r in split_records),
            "refused_steps": 0}
    n = max(len(v) for v in splits.values())
    training = None if demos is None else {"demos_per_task": demos, "tasks": [task]}
    summary = {"method": method, "task": task, "seed": seed,
               "episode_seeds": list(range(seed, seed + n)), "sim_preset": preset,
               "checkpoint": None if demos is None else "ckpt", "training": training,
               "splits": summary_splits, **(extra or {})}
    if sim_config is not None:
        summary["sim_config"] = sim_config
    (out / "summary.json").write_text(json.dumps(summary))
    for record in records:  # chained, as harness.evaluation appends them
        append_record(out / "records.jsonl", record)
    return out


def _episodes(successes: int, total: int, steps: int = 1) -> list[Episode]:
    """`total` one-method-step episodes (plus oracle steps that succeed), `successes` pass."""
    return [[(True, e < successes)] + [(False, True)] * (steps - 1) for e in range(total)]


def _table(capsys, *argv: str) -> str:
    assert main(["table", *argv]) == 0
    return capsys.readouterr().out


def _rows(markdown: str) -> dict[str, list[list[str]]]:
    """Markdown rows per group title: label -> cells (stripped)."""
    groups: dict[str, list[list[str]]] = {}
    current = ""
    for line in markdown.splitlines():
        if not line.startswith("| ") or line.startswith("|---"):
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells[0].startswith("**") and all(not c for c in cells[1:]):
            current = cells[0].strip("*")
            groups[current] = []
        elif current:
            groups[current].append(cells)
    return groups


# ---- intervals ----------------------------------------------------------------------------

def test_wilson_interval_matches_hand_computation() -> None:
    # 8 of 10, z = 1.959964: centre = (0.8 + z^2/20) / (1 + z^2/10) = 0.99207 / 1.38415
    # = 0.71674; half-width = z sqrt(0.8*0.2/10 + z^2/400) / 1.38415 = 0.22657
    low, high = wilson_interval(8, 10)
    assert low == pytest.approx(0.71674 - 0.22657, abs=1e-4)  # 0.4902
    assert high == pytest.approx(0.71674 + 0.22657, abs=1e-4)  # 0.9433
    # 0 of 10: [0, z^2/10 / (1 + z^2/10)] = [0, 0.27753]; 10 of 10 mirrors it
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.27753), abs=1e-4)
    assert wilson_interval(10, 10) == pytest.approx((0.72247, 1.0), abs=1e-4)
    assert wilson_interval(0, 0) is None


def test_bootstrap_is_seeded_and_brackets_the_rate() -> None:
    outcomes = [Outcome(s, 3) for s in (3, 1, 2, 3, 0, 3, 2, 3, 3, 1)]
    first = bootstrap_interval(outcomes)
    assert first == bootstrap_interval(outcomes)  # seeded: the same table twice
    rate = sum(o.successes for o in outcomes) / sum(o.trials for o in outcomes)
    assert first[0] < rate < first[1]
    assert bootstrap_interval([Outcome(2, 2)] * 5) == (1.0, 1.0)
    assert bootstrap_interval([]) is None


def test_paired_difference_uses_only_shared_episodes() -> None:
    a = {("si", k): Outcome(1, 1) for k in range(10)}
    b = {("si", k): Outcome(int(k < 5), 1) for k in range(12)}  # episodes 10, 11: unpaired
    difference = paired_difference(a, b)
    assert difference.pairs == 10
    assert difference.value == pytest.approx(0.5)
    low, high = difference.interval
    assert 0.0 < low <= 0.5 <= high <= 1.0


# ---- ranking ------------------------------------------------------------------------------

def _ranked(values: list[float | None], ranked: list[bool] | None = None) -> list[str | None]:
    ranked = ranked or [True] * len(values)
    rows = tuple(Row(f"m{i}", (Cell(state="missing") if v is None else Cell(value=v),), r)
                 for i, (v, r) in enumerate(zip(values, ranked, strict=True)))
    table = emphasise(Table("c", "m", (Column(("x",)),), (RowGroup("g", rows),)))
    return [row.cells[0].emphasis for row in table.groups[0].rows]


def test_best_bold_second_underlined_with_known_numbers() -> None:
    assert _ranked([80.0, 92.0, 91.0, None]) == [None, "best", "second", None]
    # the paper's USI Triangle 1000: 92.0 bold, both 91.0 underlined
    assert _ranked([74.0, 92.0, 91.0, 91.0]) == [None, "best", "second", "second"]
    # three at 100.0 (the paper's SI Corner): all bold, nothing second
    assert _ranked([80.0, 78.0, 100.0, 100.0, 100.0]) == [None, None, "best", "best", "best"]
    # ranked on the printed number: 90.04 and 90.01 tie at 90.0
    assert _ranked([90.04, 90.01, 50.0]) == ["best", "best", None]
    # the oracle and the floors are shown but never ranked
    assert _ranked([100.0, 60.0, 40.0], [False, True, True]) == [None, "best", "second"]


def test_bold_and_underline_in_rendered_table(tmp_path: Path, capsys) -> None:
    _run(tmp_path, "bifold", "corner", {"si": _episodes(9, 10)}, demos=100)
    _run(tmp_path, "deng", "corner", {"si": _episodes(7, 10)}, demos=100)
    _run(tmp_path, "cliport", "corner", {"si": _episodes(5, 10)}, demos=100)
    _run(tmp_path, "oracle", "corner", {"si": _episodes(10, 10)})
    text = _table(capsys, str(tmp_path))
    si = {row[0]: row[1] for row in _rows(text)["Seen instructions"]}
    assert si["BiFold"].startswith("**90.0**")
    assert si["Deng et al."].startswith("<ins>70.0</ins>")
    assert si["CLIPort"].startswith("50.0")
    assert si["oracle (reference)"].startswith("100.0")  # not bold: not ranked
    latex = _table(capsys, str(tmp_path), "--format", "latex")
    assert r"\textbf{90.0}" in latex and r"\underline{70.0}" in latex
    assert r"\textbf{100.0}" not in latex


# ---- cells --------------------------------------------------------------------------------

def test_wilson_interval_in_a_cell(tmp_path: Path, capsys) -> None:
    # success_rate counts every step: 2 steps per episode, 10 episodes, 15 of 20 succeed
    episodes = [[(True, e < 5), (False, True)] for e in range(10)]
    _run(tmp_path, "deng", "half", {"si": episodes}, demos=100)
    text = _table(capsys, str(tmp_path), "--ci", "wilson")
    low, high = wilson_interval(15, 20)
    half = {row[0]: row for row in _rows(text)["Seen instructions"]}["Deng et al."]
    assert half[TASKS.index("half") + 1] == f"**75.0** [{100 * low:.1f}, {100 * high:.1f}]"
    assert "Wilson" in text.split("\n\n")[-1]  # named in the caption
    boot = _table(capsys, str(tmp_path), "--ci")
    assert "cluster bootstrap over episodes" in boot


def test_missing_is_not_zero_and_foldsformer_does_not_apply(tmp_path: Path, capsys) -> None:
    _run(tmp_path, "foldsformer", "corner", {"si": _episodes(3, 4)}, demos=100)
    _run(tmp_path, "deng", "corner", {"si": _episodes(0, 4), "usi": _episodes(0, 4)},
         demos=100)
    groups = _rows(_table(capsys, str(tmp_path)))
    si = {row[0]: row[1:] for row in groups["Seen instructions"]}
    usi = {row[0]: row[1:] for row in groups["Unseen instructions"]}
    ut = {row[0]: row[1:] for row in groups["Unseen tasks"]}
    assert si["Foldsformer"][0].startswith("**75.0**")
    assert usi["Foldsformer"] == ["--"] * len(TASKS)
    assert si["Deng et al."][0] == "<ins>0.0</ins>"  # a measured zero is a number (second)
    assert si["Deng et al."][1:] == ["?"] * (len(TASKS) - 1)  # not run: missing
    assert usi["Deng et al."][0].startswith("**0.0**")
    assert ut["Deng et al."] == ["?"] * len(TASKS)


def test_scripted_methods_under_every_demo_count(tmp_path: Path, capsys) -> None:
    _run(tmp_path, "deng", "corner", {"si": _episodes(5, 10)}, demos=100)
    _run(tmp_path, "deng", "corner", {"si": _episodes(8, 10)}, demos=1000)
    _run(tmp_path, "noop", "corner", {"si": _episodes(2, 10)})
    text = _table(capsys, str(tmp_path), "--floors")
    header = text.splitlines()[0]
    assert "Corner 100 | Corner 1000" in header
    si = {row[0]: row[1:] for row in _rows(text)["Seen instructions"]}
    assert si["Deng et al."][:2] == ["**50.0**", "**80.0**"]
    assert si["noop (floor)"][:2] == ["20.0", "20.0"]
    assert "repeated under every number of demonstrations" in text
    # scripted runs alone: one `any` column per task
    only = tmp_path / "only"
    _run(only, "oracle", "corner", {"si": _episodes(10, 10)})
    assert "Corner any" in _table(capsys, str(only)).splitlines()[0]


def test_floors_show_whenever_their_runs_are_there(tmp_path: Path, capsys) -> None:
    _run(tmp_path, "oracle", "corner", {"si": _episodes(10, 10)})
    _run(tmp_path, "random", "corner", {"si": _episodes(1, 10)})
    si = {row[0]: row[1:] for row in _rows(_table(capsys, str(tmp_path)))["Seen instructions"]}
    assert si["random (floor)"][0] == "10.0"
    assert "noop (floor)" not in si  # no run of it: no row
    # --floors shows a floor without a run too, as a missing row
    si = {row[0]: row[1:]
          for row in _rows(_table(capsys, str(tmp_path), "--floors"))["Seen instructions"]}
    assert si["noop (floor)"] == ["?"] * len(TASKS)
    assert si["random (floor)"][0] == "10.0"


def _aged(run: Path, seconds: int) -> Path:
    """Date a run's summary.json `seconds` after the epoch (what --pick newest compares)."""
    os.utime(run / "summary.json", (seconds, seconds))
    return run


def test_two_runs_for_one_cell_the_newest_wins_and_the_other_is_footnoted(
        tmp_path: Path, capsys) -> None:
    # the quickstart's one-task run, then `--task all` into another directory
    old = _aged(_run(tmp_path, "oracle", "half", {"si": _episodes(2, 2), "ut": _episodes(2, 2)},
                     name="oracle-half-tiny"), 1_000)
    new = _aged(_run(tmp_path / "all", "oracle", "half", {"si": _episodes(1, 2),
                                                          "ut": _episodes(1, 2)},
                     name="half"), 2_000)
    text = _table(capsys, str(tmp_path))
    si = {row[0]: row[1:] for row in _rows(text)["Seen instructions"]}
    assert si["oracle (reference)"][TASKS.index("half")] == "50.0"  # the newer run's
    note = [line for line in text.splitlines() if line.startswith("- Not shown")]
    assert note == [f"- Not shown: {old} (oracle on half si, ut), an older run of cells that "
                    f"the newer {new} also covers (--pick error refuses two runs for one "
                    "cell)."]
    _aged(old, 3_000)  # rerun: now it is the newest
    si = {row[0]: row[1:] for row in _rows(_table(capsys, str(tmp_path)))["Seen instructions"]}
    assert si["oracle (reference)"][TASKS.index("half")] == "100.0"


def test_pick_error_refuses_two_runs_for_one_cell(tmp_path: Path, capsys) -> None:
    _run(tmp_path, "oracle", "half", {"si": _episodes(2, 2)}, name="a")
    _run(tmp_path, "oracle", "half", {"si": _episodes(1, 2)}, name="b")
    assert main(["table", str(tmp_path), "--pick", "error"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "two runs for oracle on half si" in err and "--pick newest" in err
    assert main(["table", str(tmp_path), "--pick", "oldest"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "'oldest'" in err and "newest, error" in err


def test_chart_draws_the_newest_of_two_runs_for_one_cell(tmp_path: Path, capsys) -> None:
    pytest.importorskip("matplotlib")
    from harness.report.charts import chart_cells

    _aged(_run(tmp_path, "oracle", "half", {"si": _episodes(2, 2)}, name="a"), 1_000)
    _aged(_run(tmp_path, "oracle", "half", {"si": _episodes(1, 2)}, name="b"), 2_000)
    (cell,) = chart_cells([tmp_path], "success_rate", "wilson")
    assert cell.source == (tmp_path / "b").resolve() and cell.value == 0.5
    assert str((tmp_path / "a").resolve()) in capsys.readouterr().err


def test_provenance_says_which_runs(tmp_path: Path, capsys) -> None:
    _run(tmp_path, "oracle", "corner", {"si": _episodes(10, 10)})
    text = _table(capsys, str(tmp_path))
    assert ("All measured cells: cloth preset default, episode seeds 0-9, 10 episodes per "
            "split") in text
    _run(tmp_path, "oracle", "half", {"si": _episodes(4, 4)}, seed=100, preset="tiny")
    text = _table(capsys, str(tmp_path))
    assert "<sup>a</sup>" in text and "<sup>b</sup>" in text
    assert "b: cloth preset tiny, episode seeds 100-103, 4 episodes per split." in text
    rows = list(csv.DictReader(io.StringIO(_table(capsys, str(tmp_path), "--format", "csv"))))
    cell = next(r for r in rows if r["row"] == "oracle (reference)" and r["column"] == "Half any"
                and r["group"] == "Seen instructions")
    assert cell["state"] == "value" and float(cell["value"]) == 100.0
    assert "oracle-half-tiny" in cell["provenance"] and "4 of 4 steps" in cell["provenance"]


def test_runs_of_two_physics_are_told_apart(tmp_path: Path, capsys) -> None:
    """The same preset name before and after a physics change (docs/simulator.md): the
    footnotes name each physics digest, and a paired difference across them is refused."""
    from harness.util.jsonvalues import parameters_digest

    new, old = {"glitch_spread": True, "timestep": 0.002}, {"timestep": 0.002}
    _run(tmp_path, "bifold", "corner", {"si": _episodes(9, 10)}, demos=100, sim_config=old)
    _run(tmp_path, "deng", "corner", {"si": _episodes(4, 10)}, demos=100, sim_config=new)
    text = _table(capsys, str(tmp_path))
    for key in (old, new):
        assert f"preset default (physics {parameters_digest(key)[:8]}), episode seeds" in text
    si = {row[0]: row[1:] for row in _rows(_table(
        capsys, str(tmp_path), "--compare", "bifold", "deng"))["Seen instructions"]}
    assert si["bifold - deng (paired)"][0] == "?"


def test_compare_is_paired_over_shared_episodes(tmp_path: Path, capsys) -> None:
    _run(tmp_path, "bifold", "corner", {"si": _episodes(9, 10)}, demos=100)
    _run(tmp_path, "deng", "corner", {"si": _episodes(4, 10)}, demos=100)
    text = _table(capsys, str(tmp_path), "--compare", "bifold", "deng")
    si = {row[0]: row[1:] for row in _rows(text)["Seen instructions"]}
    difference = paired_difference(
        {("si", k): Outcome(int(k < 9), 1) for k in range(10)},
        {("si", k): Outcome(int(k < 4), 1) for k in range(10)})
    low, high = (100 * x for x in difference.interval)
    assert si["bifold - deng (paired)"][0] == f"+50.0 [{low:.1f}, {high:.1f}]"
    assert si["bifold - deng (paired)"][1] == "?"
    assert main(["table", str(tmp_path), "--compare", "bifold", "clip"]) == 2
    assert "no run of method 'clip'" in capsys.readouterr().err


def test_compare_all_gives_every_learned_method_against_one(tmp_path: Path, capsys) -> None:
    _run(tmp_path, "bifold", "corner", {"si": _episodes(9, 10)}, demos=100)
    _run(tmp_path, "deng", "corner", {"si": _episodes(4, 10)}, demos=100)
    _run(tmp_path, "cliport", "corner", {"si": _episodes(6, 10)}, demos=100)
    _run(tmp_path, "noop", "corner", {"si": _episodes(1, 10)})
    si = {row[0]: row[1:] for row in _rows(_table(
        capsys, str(tmp_path), "--compare", "all", "bifold"))["Seen instructions"]}
    differences = [title for title in si if title.endswith("(paired)")]
    assert differences == ["cliport - bifold (paired)", "deng - bifold (paired)"]
    assert si["deng - bifold (paired)"][0].startswith("-50.0 [")
    both = {row[0] for row in _rows(_table(
        capsys, str(tmp_path), "--compare", "deng", "bifold", "--compare", "noop",
        "bifold"))["Seen instructions"]}
    assert {"deng - bifold (paired)", "noop - bifold (paired)"} <= both
    assert main(["table", str(tmp_path), "--compare", "all", "clip"]) == 2
    assert "no run of method 'clip'" in capsys.readouterr().err


def test_published_columns_are_labelled(tmp_path: Path, capsys, monkeypatch) -> None:
    _run(tmp_path, "deng", "corner", {"si": _episodes(9, 10)}, demos=100)
    monkeypatch.chdir(REPO)
    text = _table(capsys, str(tmp_path), "--published")
    header = text.splitlines()[0]
    assert "measured here (PyBullet) Corner 100" in header
    assert "published (BiFold paper, SoftGym) Corner 1000" in header
    groups = _rows(text)
    columns = [c.strip() for c in header.strip("|").split("|")]
    published = columns.index("published (BiFold paper, SoftGym) Triangle 1000")
    si = {row[0]: row for row in groups["Seen instructions"]}
    # the baseline rows fit the method-step rate (tables.PUBLISHED_RATE_FITS): marked and
    # not ranked beside BiFold's evaluator's rate, ranked in the method-step table
    assert re.fullmatch(r"92\.0<sup>[a-z]</sup>", si["Deng et al."][published])
    assert "fits method_step_success_rate better" in text
    assert si["BiFold"][published] == "<ins>91.0</ins>"  # among the rows that fit
    assert si["BiFold"][1] == "?"  # a paper method we did not run: missing here
    usi = {row[0]: row for row in groups["Unseen instructions"]}
    assert usi["Foldsformer"][published] == "--"
    steps = _table(capsys, str(tmp_path), "--published", "--rate", "method_step_success_rate")
    si = {row[0]: row for row in _rows(steps)["Seen instructions"]}
    assert si["Deng et al."][published] == "**92.0**"  # best of the rows that fit
    assert re.fullmatch(r"91\.0<sup>[a-z]</sup>", si["BiFold"][published])
    assert "fits success_rate better" in steps


def test_table4_layout(tmp_path: Path, capsys, monkeypatch) -> None:
    _run(tmp_path, "bifold", "corner", {"si": _episodes(9, 10)}, demos=1000)
    _run(tmp_path, "bifold", "half", {"si": _episodes(9, 10)}, demos=100)  # not Table IV
    monkeypatch.chdir(REPO)
    text = _table(capsys, str(tmp_path), "--layout", "table4", "--published")
    header = [c.strip() for c in text.splitlines()[0].strip("|").split("|")]
    assert header[1:6] == [f"measured here (PyBullet) {t}" for t in
                           ("Corner", "Triangle", "Half", "T-shirt", "Trousers")]
    si = {row[0]: row for row in _rows(text)["Seen instructions"]}
    assert si["BiFold"][1].startswith("**90.0**") and si["BiFold"][3] == "?"
    assert "Cross-attention" in si and "<ins>" not in text  # the paper's Table IV: bold only


# ---- marks: no number without a model -----------------------------------------------------

UNTRAINED = ("untrained: a learned method evaluated without a checkpoint (a smoke test of a "
             "randomly initialised model); not ranked.")


def _latex_row(latex: str, label: str, group: str) -> list[str]:
    """The cells of the LaTeX row `label` under the group title `group`."""
    body = latex.split(rf"\textbf{{{group}}}", 1)[1]
    line = next(x for x in body.splitlines() if x.startswith(label + " & "))
    return [c.strip() for c in line.removesuffix(r" \\").split(" & ")[1:]]


@pytest.mark.parametrize("flag", [None, True], ids=["summary-without-the-key", "untrained-key"])
def test_untrained_run_is_marked_and_never_ranked(tmp_path: Path, capsys, flag) -> None:
    """`harness eval --method bifold` without a checkpoint: a random model's 75.0 is the
    column's highest number, yet it is marked and the best trained number is bold. Before
    the marks it printed bold, in a column labelled `any`, as if BiFold were scripted."""
    _run(tmp_path, "bifold", "corner", {"si": _episodes(3, 4)},
         extra={} if flag is None else {"untrained": True})
    _run(tmp_path, "deng", "corner", {"si": _episodes(2, 4)}, demos=100)
    _run(tmp_path, "not_installed_scripted", "corner", {"si": _episodes(1, 4)})
    text = _table(capsys, str(tmp_path))
    header = [c.strip() for c in text.splitlines()[0].strip("|").split("|")]
    assert header[1:3] == ["Corner 0", "Corner 100"] and "Corner any" not in header
    si = {row[0]: row[1:] for row in _rows(text)["Seen instructions"]}
    assert si["BiFold"][:2] == ["75.0<sup>a</sup>", "?"]  # never under 100 demonstrations
    assert si["Deng et al."][:2] == ["?", "**50.0**"]
    # a method not installed here, with no checkpoint, is taken as the summary says: scripted
    assert si["not_installed_scripted"][:2] == ["**25.0**", "<ins>25.0</ins>"]
    assert f"- a: {UNTRAINED}" in text
    latex = _table(capsys, str(tmp_path), "--format", "latex")
    check_latex(latex)
    bifold = _latex_row(latex, "BiFold", "Seen instructions")
    assert bifold[0] == r"75.0\textsuperscript{a}" and r"\textbf{75.0}" not in latex
    assert _latex_row(latex, "not\\_installed\\_scripted", "Seen instructions")[0] == (
        r"\textbf{25.0}")


def test_summary_that_says_trained_is_trusted(tmp_path: Path, capsys) -> None:
    _run(tmp_path, "bifold", "corner", {"si": _episodes(3, 4)}, extra={"untrained": False})
    text = _table(capsys, str(tmp_path))
    assert "Corner any" in text.splitlines()[0] and "untrained" not in text
    assert {row[0]: row[1] for row in _rows(text)["Seen instructions"]}["BiFold"] == "**75.0**"


def test_missing_checkpoint_run_is_marked_not_ranked(tmp_path: Path, capsys) -> None:
    """`harness eval --method bifold --checkpoint /nonexistent`: every episode a method
    error, 0.0 in the `unknown` column, not bold though it is the only learned run."""
    _run(tmp_path, "bifold", "corner", {"si": [[(True, False)]] * 20},
         statuses={"si": ["method_error"] * 20},
         extra={"checkpoint": "/nonexistent", "training": {
             "demos_per_task": None, "tasks": None,
             "note": "no readable /nonexistent/training.json"}})
    text = _table(capsys, str(tmp_path))
    assert "Corner unknown" in text.splitlines()[0]
    si = {row[0]: row[1:] for row in _rows(text)["Seen instructions"]}
    assert si["BiFold"][0] == "0.0<sup>a</sup>" and "**0.0**" not in text
    assert ("- a: 20 of 20 episodes ended in a method error (scored as failed steps); "
            "not ranked.") in text


def test_errors_and_divergences_mark_and_unrank_the_best_number(tmp_path: Path,
                                                                capsys) -> None:
    """BiFold's 50.0 would be the best number of both columns, but half its `si` episodes
    ended in a method error and its `usi` episodes diverged: Deng is bold, CLIPort second."""
    half_lost = [[(True, e >= 5)] for e in range(10)]
    _run(tmp_path, "bifold", "corner", {"si": half_lost, "usi": half_lost}, demos=100,
         statuses={"si": ["method_error"] * 5, "usi": ["method_error"] * 4 + ["diverged"]})
    _run(tmp_path, "deng", "corner", dict.fromkeys(("si", "usi"), _episodes(3, 10)), demos=100)
    _run(tmp_path, "cliport", "corner", dict.fromkeys(("si", "usi"), _episodes(2, 10)),
         demos=100, seed=0, preset="tiny")  # a second provenance (CLIPort's row first: a)
    text = _table(capsys, str(tmp_path))
    groups = _rows(text)
    for group, key in (("Seen instructions", "c"), ("Unseen instructions", "d")):
        rows = {row[0]: row[1] for row in groups[group]}
        assert rows["BiFold"] == f"50.0<sup>b,{key}</sup>"
        assert rows["Deng et al."] == "**30.0**<sup>b</sup>"
        assert rows["CLIPort"] == "<ins>20.0</ins><sup>a</sup>"
    assert ("- c: 5 of 10 episodes ended in a method error (scored as failed steps); "
            "not ranked.") in text
    assert ("- d: 4 of 10 episodes ended in a method error, 1 diverged (scored as failed "
            "steps); not ranked.") in text
    latex = _table(capsys, str(tmp_path), "--format", "latex")
    check_latex(latex)
    assert _latex_row(latex, "BiFold", "Seen instructions")[0] == r"50.0\textsuperscript{b,c}"
    assert _latex_row(latex, "Deng et al.", "Seen instructions")[0] == (
        r"\textbf{30.0}\textsuperscript{b}")
    assert r"\textbf{50.0}" not in latex and r"\underline{50.0}" not in latex
    assert "d: 4 of 10 episodes ended in a method error, 1 diverged" in latex
    rows = list(csv.DictReader(io.StringIO(_table(capsys, str(tmp_path), "--format", "csv"))))
    bifold = next(r for r in rows if r["row"] == "BiFold" and r["column"] == "Corner 100"
                  and r["group"] == "Seen instructions")
    assert bifold["emphasis"] == "" and float(bifold["value"]) == 50.0
    assert bifold["flags"] == ("c: 5 of 10 episodes ended in a method error (scored as "
                               "failed steps)")
    deng = next(r for r in rows if r["row"] == "Deng et al." and r["column"] == "Corner 100"
                and r["group"] == "Seen instructions")
    assert deng["emphasis"] == "best" and deng["flags"] == ""


def test_compare_over_a_run_with_errors_carries_its_mark(tmp_path: Path, capsys) -> None:
    _run(tmp_path, "bifold", "corner", {"si": [[(True, e >= 5)] for e in range(10)]},
         demos=100, statuses={"si": ["method_error"] * 5})
    _run(tmp_path, "deng", "corner", {"si": _episodes(3, 10)}, demos=100)
    text = _table(capsys, str(tmp_path), "--compare", "bifold", "deng")
    si = {row[0]: row[1] for row in _rows(text)["Seen instructions"]}
    assert re.fullmatch(r"\+20\.0 \[-?\d+\.\d, \d+\.\d\]<sup>a</sup>",
                        si["bifold - deng (paired)"])
    assert si["BiFold"] == "50.0<sup>a</sup>" and si["Deng et al."] == "**30.0**"


def test_reference_divergences_are_said_and_ranked(tmp_path: Path, capsys) -> None:
    """An episode whose oracle reference diverged is scored for no method run on the same
    seeds: the cell says so in its provenance and stays ranked."""
    _run(tmp_path, "deng", "corner", {"si": _episodes(3, 4)}, demos=100,
         statuses={"si": ["ok", "ok", "ok", "reference_diverged"]})
    text = _table(capsys, str(tmp_path))
    assert "4 episodes per split (3 scored: the oracle reference of 1 diverged)" in text
    assert {row[0]: row[1] for row in _rows(text)["Seen instructions"]}["Deng et al."] == (
        "**100.0**")


@pytest.mark.parametrize(("argv", "message"), [
    (["--rate", "speed"], "valid rates: success_rate, method_step_success_rate, "
                          "episode_success_rate"),
    (["--format", "html"], "valid formats: markdown, latex, csv"),
    (["--layout", "table9"], "valid layouts: table1, table4"),
    (["--ci", "normal"], "valid intervals: wilson, bootstrap"),
])
def test_bad_choices_are_one_line(tmp_path: Path, capsys, argv, message) -> None:
    _run(tmp_path, "oracle", "corner", {"si": _episodes(1, 1)})
    assert main(["table", str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("harness: error: ") and message in err and err.count("\n") == 1


def test_out_file(tmp_path: Path, capsys) -> None:
    _run(tmp_path / "runs", "oracle", "corner", {"si": _episodes(1, 1)})
    out = tmp_path / "table.tex"
    assert main(["table", str(tmp_path / "runs"), "--format", "latex", "--out", str(out)]) == 0
    assert out.read_text().startswith(r"\documentclass{article}")


# ---- LaTeX structure ----------------------------------------------------------------------

def check_latex(text: str) -> None:
    """What pdflatex would trip over, without LaTeX: braces and environments balanced,
    booktabs rules only, the same number of columns in every row, specials escaped."""
    depth = 0
    for match in re.finditer(r"\\[{}]|[{}]", text):
        token = match.group()
        depth += {"{": 1, "}": -1}.get(token, 0)
        assert depth >= 0, f"unbalanced }} at {match.start()}"
    assert depth == 0
    stack = []
    for kind, name in re.findall(r"\\(begin|end)\{([^}]*)\}", text):
        if kind == "begin":
            stack.append(name)
        else:
            assert stack and stack.pop() == name, f"\\end{{{name}}} does not close"
    assert not stack
    assert "\\hline" not in text
    for rule in ("\\toprule", "\\midrule", "\\bottomrule"):
        assert rule in text
    assert "\\usepackage{booktabs}" in text
    body = text.split("\\toprule", 1)[1].split("\\bottomrule", 1)[0]
    spec = re.search(r"\\begin\{tabular\}\{([lcr]+)\}", text).group(1)
    for line in body.splitlines():
        if not line.endswith("\\\\"):
            continue
        cells = re.split(r"(?<!\\)&", line[:-2])
        width = sum(int(m.group(1)) if (m := re.match(r"\s*\\multicolumn\{(\d+)\}", c))
                    else 1 for c in cells)
        assert width == len(spec), f"{width} columns, not {len(spec)}: {line}"
    flat = text.replace("\\\\", "").replace(" & ", " ")
    for special in "_#&$":
        assert not re.search(rf"(?<!\\){re.escape(special)}", flat), special
    assert not re.search(r"(?<!\\)%(?!$)", flat, re.MULTILINE), "%"  # a line-end % is a comment


def test_latex_structure_of_floors_table(tmp_path: Path, capsys) -> None:
    for task in TASKS:
        for method, ok in (("oracle", 10), ("noop", 3), ("random", 1)):
            _run(tmp_path, method, task, dict.fromkeys(SPLITS, _episodes(ok, 10, steps=2)))
    _run(tmp_path, "my_method", "corner", {"si": _episodes(7, 10)}, demos=100)
    for extra in ([], ["--ci"], ["--ci", "wilson"], ["--floors"],
                  ["--compare", "oracle", "noop"], ["--published"], ["--layout", "table4"]):
        check_latex(_table(capsys, str(tmp_path), "--format", "latex", "--floors", *extra))
    text = _table(capsys, str(tmp_path), "--format", "latex")
    assert r"my\_method" in text


def test_latex_compiles_with_pdflatex(tmp_path: Path, capsys) -> None:
    """The real check where pdflatex is installed (texlive-latex-base and -recommended)."""
    pdflatex = shutil.which("pdflatex")
    if pdflatex is None:
        pytest.skip("pdflatex is not installed (FOLD_HARNESS_CI_TEX=1 .ci/run installs it); "
                    "the structural check stands in for it")
    for method, ok in (("oracle", 10), ("noop", 3), ("random", 1)):
        _run(tmp_path / "runs", method, "tshirt", dict.fromkeys(SPLITS, _episodes(ok, 10)))
    _run(tmp_path / "runs", "foldsformer", "corner", {"si": _episodes(7, 10)}, demos=100)
    tex = tmp_path / "table.tex"
    tex.write_text(_table(capsys, str(tmp_path / "runs"), "--format", "latex", "--floors",
                          "--ci", "wilson", "--compare", "oracle", "noop"))
    done = subprocess.run([pdflatex, "-interaction=nonstopmode", "-halt-on-error", tex.name],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout[-2000:]
    assert (tmp_path / "table.pdf").stat().st_size > 0


def test_latex_structure_of_committed_results(capsys, monkeypatch) -> None:
    summaries = sorted((REPO / "results").rglob("summary.json"))
    if not summaries:
        pytest.skip("no committed summaries under results/ yet (results/make_runs.sh)")
    monkeypatch.chdir(REPO)
    check_latex(_table(capsys, "--format", "latex", "--floors", "--ci", "wilson"))


def test_latex_checker_catches_errors() -> None:
    table = Table("c_1", "m", (Column(("a",)),), (RowGroup("g", (Row("r", (Cell(value=1.0),)),)),))
    good = render_latex(table)
    check_latex(good)
    for bad in (good.replace("\\bottomrule", "\\hline"), good.replace("r &", "r & 1 &"),
                good.replace("c\\_1", "c_1"), good.replace("\\end{tabular}", "")):
        with pytest.raises(AssertionError):
            check_latex(bad)


# ---- the README's table -------------------------------------------------------------------

def test_readme_tables_are_what_their_commands_print(capsys, monkeypatch) -> None:
    expected = [REPO / "results" / "runs" / f"{m}-{t}-default" / "summary.json"
                for m in ("oracle", "noop", "random") for t in TASKS]
    missing = [p for p in expected if not p.is_file()]
    if missing:
        pytest.skip(f"{len(missing)} committed summaries are not there yet, e.g. "
                    f"{missing[0].relative_to(REPO)} (results/make_runs.sh)")
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    blocks = README_BLOCK.findall(readme)
    rates = {"method_step_success_rate" in command for command, _ in blocks}
    assert rates == {False, True}, "the README shows both rates, each between markers"
    monkeypatch.chdir(REPO)
    for command, block in blocks:
        printed = _table(capsys, *shlex.split(command)[2:]).rstrip("\n")
        assert block.strip("\n") == printed, f"README table of `{command}` is stale"


def test_a_row_names_its_method_preset_and_what_it_lacks(tmp_path: Path, capsys) -> None:
    """A CPU preset is not read as the paper's model: the row says which preset its runs
    trained, and what that preset lacks (`Method.preset_notes`)."""
    for task in ("corner", "half"):
        _run(tmp_path, "bifold", task, {"si": _episodes(1, 2)}, demos=100,
             extra={"training": {"demos_per_task": 100, "tasks": [task],
                                 "method_preset": "small"}})
    _run(tmp_path, "deng", "corner", {"si": _episodes(1, 2)}, demos=100)  # says no preset
    text = _table(capsys, str(tmp_path))
    assert "| BiFold (small: CPU, vision from scratch) |" in text
    assert "| Deng et al. |" in text
    _run(tmp_path, "bifold", "triangle", {"si": _episodes(1, 2)}, demos=100,
         extra={"training": {"demos_per_task": 100, "tasks": ["triangle"],
                             "method_preset": "paper"}})
    assert "| BiFold |" in _table(capsys, str(tmp_path))  # two presets: named by neither
