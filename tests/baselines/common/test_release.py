"""Releases (harness/methods/release.py, baselines/common/release.py): `harness export`
keeps a trained policy's tensors less those its config rebuilds, and `harness eval` takes
the release where it takes the training directory, to the same records.

Each learned method's `tiny` preset trains one epoch on one tiny corner demonstration
(the dataset of tests/baselines/common/test_data.py, so a run of both makes it once) in
a module fixture, through `harness train` in this process; every test of that method
shares it. Only BiFold trains outside the `slow` tests: its MiniLM text tower is the
frozen pretrained tower a release leaves out.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from types import SimpleNamespace

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")

from safetensors.torch import load_file, save_file  # noqa: E402

from baselines.common.release import rebuilt_names  # noqa: E402
from harness.cli import main  # noqa: E402
from harness.data.manifest import file_digest  # noqa: E402
from harness.methods.registry import get_method  # noqa: E402
from harness.methods.release import RELEASE_FILE, WEIGHTS_FILE, ReleaseError  # noqa: E402

pytestmark = pytest.mark.xdist_group("release")  # one worker trains each method once

METHODS = ["bifold", "deng", "cliport", "foldsformer"]
TASK = "corner"


def _needs(name: str) -> None:
    if name == "deng":
        pytest.importorskip("torch_geometric")


@pytest.fixture(scope="module")
def dataset(shared_cache) -> Path:
    from harness.demos import DemoConfig, generate_demos

    return generate_demos(DemoConfig(task=TASK, episodes=1, sim_preset="tiny",
                                     cache_dir=shared_cache, progress=False))


_trained: dict[str, SimpleNamespace] = {}


@pytest.fixture(scope="module")
def trained(dataset, shared_cache, tmp_path_factory):
    """name -> (training directory, its release), each made once per module."""
    def get(name: str) -> SimpleNamespace:
        _needs(name)
        if name not in _trained:
            base = tmp_path_factory.mktemp(f"release-{name}")
            train, release = base / "train", base / "release"
            assert main(["train", "--method", name, "--method-preset", "tiny",
                         "--method-config", json.dumps({"epochs": 1}),
                         "--dataset", str(dataset), "--out", str(train), "--device", "cpu",
                         "--cache", str(shared_cache), "--no-progress"]) == 0
            assert main(["export", "--checkpoint", str(train), "--out", str(release)]) == 0
            _trained[name] = SimpleNamespace(train=train, release=release, base=base)
        return _trained[name]
    yield get
    _trained.clear()


def _evaluate(checkpoint: Path, out: Path, name: str, cache: Path) -> int:
    return main(["eval", "--method", name, "--task", TASK, "--preset", "tiny",
                 "--split", "si", "--episodes", "2", "--workers", "1",
                 "--checkpoint", str(checkpoint), "--out", str(out),
                 "--cache", str(cache), "--no-progress"])


def _records(out: Path) -> list[dict]:
    """The records without their run digest (which hashes the checkpoint's path) and so
    without their own digest, which covers it."""
    lines = (out / "records.jsonl").read_text().splitlines()
    return [{k: v for k, v in json.loads(line).items() if k not in ("run", "digest")}
            for line in lines]


@pytest.mark.slow
@pytest.mark.parametrize("name", METHODS)
def test_a_release_evaluates_to_the_training_directorys_records(name, trained, tmp_path,
                                                                shared_cache):
    run = trained(name)
    assert _evaluate(run.train, tmp_path / "train", name, shared_cache) == 0
    assert _evaluate(run.release, tmp_path / "release", name, shared_cache) == 0
    records = _records(tmp_path / "train")
    assert len(records) == 2 and all(r["steps"] for r in records)
    assert _records(tmp_path / "release") == records
    summaries = [json.loads((tmp_path / d / "summary.json").read_text())
                 for d in ("train", "release")]
    assert summaries[0]["splits"] == summaries[1]["splits"]
    assert summaries[1]["training"] == summaries[0]["training"]  # training.json, copied
    # the run's identity names the release's weights by digest: other weights exported to
    # the same path are another run, never resumed into this one
    identity = json.loads((tmp_path / "release" / "run.json").read_text())
    assert identity["checkpoint_sha256"] == file_digest(run.release / WEIGHTS_FILE)
    assert "checkpoint_sha256" not in json.loads((tmp_path / "train" / "run.json").read_text())
    assert _evaluate(run.release, tmp_path / "release", name, shared_cache) == 0  # resumes
    assert _records(tmp_path / "release") == records


@pytest.mark.parametrize("name", ["bifold", pytest.param("deng", marks=pytest.mark.slow),
                                  pytest.param("cliport", marks=pytest.mark.slow),
                                  pytest.param("foldsformer", marks=pytest.mark.slow)])
def test_export_is_byte_deterministic_and_keeps_no_optimiser(name, trained):
    run = trained(name)
    files = sorted(p.name for p in run.release.iterdir())
    assert files == ["config.json", "model.safetensors", "release.json", "training.json",
                     "training_timing.json"]
    first = {file: (run.release / file).read_bytes() for file in files}
    # exported again over the first release, which it replaces
    assert main(["export", "--checkpoint", str(run.train), "--out", str(run.release)]) == 0
    assert sorted(p.name for p in run.release.iterdir()) == files
    for file in files:
        assert (run.release / file).read_bytes() == first[file], file
    assert sorted(p.name for p in run.base.iterdir()) == ["release", "train"]  # no leftovers
    meta = json.loads((run.release / RELEASE_FILE).read_text())
    assert set(meta["sha256"]) == set(files) - {RELEASE_FILE}
    assert (run.release / "training.json").read_bytes() == (
        run.train / "training.json").read_bytes()
    # the same policy, tensor for tensor, as the training directory's
    full = get_method(name).load(run.train).model.state_dict()
    released = get_method(name).load(run.release).model.state_dict()
    assert full.keys() == released.keys()
    for key, tensor in full.items():
        assert torch.equal(tensor, released[key]), key


def test_the_frozen_pretrained_tower_is_left_out(trained):
    run = trained("bifold")  # tiny: MiniLM (text_train "frozen") beside towers from scratch
    meta = json.loads((run.release / RELEASE_FILE).read_text())
    left = meta["tensors"]["left_out_names"]
    model = get_method("bifold").load(run.train).model
    tower = {f"text.tower.{k}" for k in model.text.tower.state_dict()}
    assert set(left) == tower  # the whole tower, nothing trained beside it
    stored = load_file(run.release / WEIGHTS_FILE)
    assert len(stored) == meta["tensors"]["stored"] and not set(stored) & set(left)
    full = (run.train / "policy" / WEIGHTS_FILE).stat().st_size
    assert (run.release / WEIGHTS_FILE).stat().st_size * 50 < full  # MiniLM is ~90 MB


def test_a_changed_or_random_frozen_tensor_is_stored(trained):
    """Left out means rebuilt: a tower tensor that training changed is kept, and a frozen
    tensor drawn at random (cliport tiny's text tower, from scratch) is never rebuilt."""
    run = trained("bifold")
    method = get_method("bifold")
    config = json.loads((run.release / "config.json").read_text())
    tensors = load_file(run.train / "policy" / WEIGHTS_FILE)
    name = "text.tower.embeddings.word_embeddings.weight"
    assert name in rebuilt_names(method, config, tensors)
    tensors[name] = tensors[name].clone()
    tensors[name][0, 0] += 1.0  # as if the tower had been fine-tuned
    assert name not in rebuilt_names(method, config, tensors)
    from dataclasses import asdict

    cliport = get_method("cliport")
    model = cliport.new_model(cliport.typed(asdict(cliport.presets["tiny"])), 0, seed=5)
    frozen = {k: v for k, v in model.state_dict().items()
              if k.endswith(".weight") and v.dim() == 2 and "text" in k}
    assert frozen  # a random text tower's matrices
    kept = rebuilt_names(cliport, cliport.checkpoint_config(
        cliport.typed(asdict(cliport.presets["tiny"])), 0), frozen)
    assert kept == []


def _copy(release: Path, tmp_path: Path) -> Path:
    copy = tmp_path / "copy"
    shutil.copytree(release, copy)
    return copy


def _rewrite(release: Path, tensors: dict, **tensors_meta) -> None:
    """New weights, and a manifest that lists their digest (a release edited on purpose,
    past the checksum): what loading must still refuse."""
    save_file(tensors, str(release / WEIGHTS_FILE))
    meta = json.loads((release / RELEASE_FILE).read_text())
    meta["tensors"].update(tensors_meta)
    meta["sha256"][WEIGHTS_FILE] = file_digest(release / WEIGHTS_FILE)
    (release / RELEASE_FILE).write_text(json.dumps(meta))


def test_a_torn_release_is_refused_in_one_line(trained, tmp_path, shared_cache, capsys):
    copy = _copy(trained("bifold").release, tmp_path)
    data = bytearray((copy / WEIGHTS_FILE).read_bytes())
    data[-1] ^= 1
    (copy / WEIGHTS_FILE).write_bytes(bytes(data))
    assert _evaluate(copy, tmp_path / "out", "bifold", shared_cache) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert f"torn release {copy}: {WEIGHTS_FILE} does not match its checksum" in err


@pytest.mark.parametrize("edit", ["missing", "unexpected", "both", "changed tower"])
def test_a_missing_or_unexpected_tensor_is_refused(trained, tmp_path, edit):
    copy = _copy(trained("bifold").release, tmp_path)
    tensors = load_file(copy / WEIGHTS_FILE)
    meta = json.loads((copy / RELEASE_FILE).read_text())["tensors"]
    first = sorted(tensors)[0]
    left = meta["left_out_names"]
    if edit == "missing":
        del tensors[first]
        _rewrite(copy, tensors)
        message = f"1 tensors are neither stored nor left out \\({first}\\)"
    elif edit == "unexpected":
        tensors["extra.weight"] = torch.zeros(2)
        _rewrite(copy, tensors)
        message = "stores 1 tensors the model does not have \\(extra.weight\\)"
    elif edit == "both":
        _rewrite(copy, tensors, left_out_names=[*left, first])
        message = f"1 tensors recorded as left out are stored or not in the model \\({first}\\)"
    else:
        _rewrite(copy, tensors, left_out_sha256="0" * 64)
        message = f"the {len(left)} tensors its config rebuilds .* are not the ones"
    with pytest.raises(ReleaseError, match=message) as refused:
        get_method("bifold").load(copy)
    assert "\n" not in str(refused.value)


def test_export_refuses_what_is_not_a_training_directory(trained, tmp_path, capsys):
    run = trained("bifold")
    cases = [
        (["--checkpoint", str(run.release), "--out", str(tmp_path / "a")], "already a release"),
        (["--checkpoint", str(run.train), "--out", str(tmp_path / "b"), "--method", "deng"],
         "--method 'deng', but"),
        (["--checkpoint", str(run.train), "--out", str(run.train / "release")],
         "is inside --checkpoint"),
        (["--checkpoint", str(run.train), "--out", str(run.train)], "is inside --checkpoint"),
        (["--checkpoint", str(tmp_path), "--out", str(tmp_path / "c")], "no readable"),
        (["--checkpoint", str(run.train), "--out", str(run.train / "policy")],
         "is inside --checkpoint"),
    ]
    (tmp_path / "kept").mkdir()
    (tmp_path / "kept" / "notes.txt").write_text("mine")
    cases.append((["--checkpoint", str(run.train), "--out", str(tmp_path / "kept")],
                  "exists and is not a release"))
    for args, message in cases:
        assert main(["export", *args]) == 2, args
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and message in err, (args, err)
    assert (tmp_path / "kept" / "notes.txt").read_text() == "mine"
    with pytest.raises(ValueError, match="method 'oracle' has no trained weights"):
        get_method("oracle").export(run.train, tmp_path / "d")


def test_provenance_counts_a_release_as_no_second_training(trained):
    from harness.report.provenance import find_trainings

    run = trained("bifold")
    assert [t.path for t in find_trainings(run.base)] == [run.train]
