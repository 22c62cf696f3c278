"""The learned methods on a bimanual task, end to end (docs/bimanual.md, "The learned
methods on the bimanual tasks"): `harness run` of a tiny preset on two bimanual_tshirt
demonstrations trains the two-arm heads (the dataset's steps move the left arm), then
evaluates one episode scored by Table III's IoU success; the trained policy acts with
arms named per arm. A one-arm dataset's training keeps the one-arm config (its
`for_data` is the identity). The tiny simulator preset; about 1-2 min per method on 2
cores."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")

from baselines.common.data import DemoTorchDataset  # noqa: E402
from harness.cli import main  # noqa: E402
from harness.data import DemoDataset  # noqa: E402
from harness.methods.registry import get_method  # noqa: E402

TWO_ARMS = {"bifold": ("arms", "both"), "deng": ("arms", 2)}


@pytest.mark.slow
@pytest.mark.parametrize("method", ["bifold", "deng"])
def test_a_tiny_run_on_a_bimanual_task_trains_and_acts_with_two_arms(
        tmp_path, capsys, method):
    if method == "deng":
        pytest.importorskip("torch_geometric")
    out = tmp_path / "run"
    code = main(["run", "--method", method, "--task", "bimanual_tshirt", "--preset", "tiny",
                 "--method-preset", "tiny", "--demos", "2", "--episodes", "1", "--split",
                 "si", "--device", "cpu", "--workers", "1", "--no-progress", "--out",
                 str(out), "--cache", str(tmp_path / "cache")])
    printed = capsys.readouterr().out
    assert code == 0
    si = json.loads((out / "summary.json").read_text())["splits"]["si"]
    assert si["episodes"] == 1 and si["method_steps"] > 0
    assert si["method_error_episodes"] == 0 and si["refused_steps"] == 0
    assert 0.0 <= si["mask_iou"] <= 1.0 and 0.0 <= si["success_rate"] <= 1.0
    (record,) = [json.loads(line) for line in (out / "records.jsonl").read_text().splitlines()]
    assert {step["success_rule"] for step in record["steps"]} == {"iou"}

    key, value = TWO_ARMS[method]
    policy = get_method(method).load(out / "checkpoint")
    assert policy.config[key] == value
    dataset = DemoDataset(Path(next(line.split(": ", 1)[1] for line in printed.splitlines()
                                    if line.startswith("dataset: "))))
    assert dataset.training_arms() == ("left", "right")
    samples = DemoTorchDataset(dataset, context_frames=get_method(method).context_frames)
    active = [samples.arrays(index)["arm_active"] for index in range(len(samples))]
    assert any(a[0] for a in active)  # the left arm's labels reach the samples
    for index in range(len(samples)):
        arrays = samples.arrays(index)
        assert (arrays["pick_px"][~arrays["arm_active"]] == 0).all()
        obs = samples.observation(index)
        action = policy.act(obs)
        assert action.arms()  # at least one arm acts
        for pp in action.arms().values():
            u, v = pp.pick
            assert obs.mask[int(v), int(u)]

    # the paper's Table II image metrics of the checkpoint, every arm's two maps
    image = tmp_path / "image_metrics.json"
    assert _image_metrics(out / "checkpoint", "--split", "train", "--out", str(image)) == 0
    result = json.loads(image.read_text())
    taught = sum(step.training for episode in dataset.episodes() for step in episode.steps)
    assert result["method"] == method and result["steps"] == taught  # the trained-on steps
    assert set(result["keys"]) == {"left_pick", "left_place", "right_pick", "right_place"}
    assert result["metrics"]["keypoints"] == 4 * taught
    assert all(0.0 <= result["metrics"][k] <= 100.0
               for k in ("ap_5", "ap_10", "ap_20", "ap_50", "quantile"))
    assert result["metrics"]["ap_5"] <= result["metrics"]["ap_50"]


def _image_metrics(checkpoint: Path, *args: str) -> int:
    """benchmarks/image_metrics.py's `main`, which its `__main__` block exits with."""
    import importlib.util

    path = Path(__file__).resolve().parents[3] / "benchmarks" / "image_metrics.py"
    spec = importlib.util.spec_from_file_location("image_metrics", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.main([str(checkpoint), *args])


def test_a_one_arm_dataset_keeps_the_one_arm_config(tmp_path):
    """`for_data` reads only the datasets' arm flags: a right-arm dataset leaves the config
    as it is, and a method without two-arm heads refuses a two-arm dataset in one line."""
    from baselines.bifold.config import PRESETS
    from baselines.bifold.method import BiFoldMethod

    class Data:
        def __init__(self, arms):
            self.arms = arms

        def training_arms(self):
            return self.arms

    method = BiFoldMethod()
    tiny = PRESETS["tiny"]
    assert method.for_data(tiny, Data(("right",))) is tiny
    assert method.for_data(tiny, [Data(("right",)), Data(("left", "right"))]).arms == "both"
    cliport = get_method("cliport")
    with pytest.raises(ValueError, match="right arm only") as error:
        cliport.for_data(cliport.typed({}), Data(("left", "right")))
    assert "\n" not in str(error.value)
