"""The `paper` computation's own parts: the kornia-style rotation of the transport, the
mean cross-entropy, the official augmentation's draw and the plain-argmax read-out."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from baselines.cliport.config import PRESETS  # noqa: E402
from baselines.cliport.data import perturb_transform  # noqa: E402
from baselines.cliport.loss import loss_function  # noqa: E402
from baselines.cliport.paper_model import rotate_about  # noqa: E402


def test_the_unrotated_bin_is_the_image_itself():
    image = torch.rand(6, 40, 40)
    assert torch.allclose(rotate_about(image, [0.0], (17.0, 11.0))[0], image, atol=1e-5)


def test_a_quarter_turn_is_counter_clockwise_about_the_pivot():
    image = torch.zeros(1, 41, 41)
    image[0, 20, 30] = 1.0  # 10 px right of the pivot (x 20, y 20)
    turned = rotate_about(image, [90.0], (20.0, 20.0))[0, 0]
    row, col = divmod(int(turned.argmax()), 41)
    assert abs(row - 10) <= 1 and abs(col - 20) <= 1  # 10 px above it, as displayed


def test_the_mean_reduction_divides_each_cross_entropy_by_its_classes():
    class Fixed(torch.nn.Module):
        def forward(self, rgb, height, instructions, picks):
            g = torch.Generator().manual_seed(0)
            return torch.randn(2, 8, 8, generator=g), torch.randn(2, 3, 8, 8, generator=g)

    batch = {"rgb": None, "height": None, "instruction": ["a", "b"],
             "pick_px": torch.tensor([[[0.0, 0.0], [1.5, 2.5]]] * 2),
             "place_px": torch.tensor([[[0.0, 0.0], [6.5, 3.5]]] * 2)}
    config = PRESETS["tiny"]
    pick, place = Fixed()(None, None, None, None)
    total = loss_function(config)(Fixed(), batch)
    mean = loss_function(replace(config, loss_reduction="mean"))(Fixed(), batch)
    pick_ce = torch.nn.functional.cross_entropy(pick.flatten(1), torch.tensor([2 * 8 + 1] * 2))
    place_ce = torch.nn.functional.cross_entropy(place.flatten(1), torch.tensor([3 * 8 + 6] * 2))
    assert torch.allclose(total, pick_ce + place_ce)
    assert torch.allclose(mean, pick_ce / 64 + place_ce / 192)


class FakeStep:
    image_shape = (64, 64)
    arm_active = np.array([False, True])
    arm_pick_px = np.array([[0.0, 0.0], [10.0, 50.0]])
    arm_place_px = np.array([[0.0, 0.0], [55.0, 8.0]])


class FakeBase:
    seed, epoch = 3, 2
    samples = ((0, 0, 0),)

    def episode(self, d, e):
        return type("Episode", (), {"steps": [FakeStep()]})()


def test_the_official_augmentation_keeps_the_labels_in_the_image_and_is_seeded():
    from baselines.common.augment import transform_points

    first = perturb_transform(FakeBase(), 0, 60.0)
    assert first == perturb_transform(FakeBase(), 0, 60.0)
    angle, shift = first
    labels = np.array([[10.0, 50.0], [55.0, 8.0]])
    moved = transform_points(labels, angle, shift, 64, 64)
    assert np.all((moved >= 0) & (moved < 64))
    other = FakeBase()
    other.epoch = 3
    assert perturb_transform(other, 0, 60.0) != first
    assert perturb_transform(FakeBase(), 0, 0.0)[0] == 0.0  # no rotation at sigma 0


def test_paper_reads_the_pick_without_the_mask_and_small_with_it():
    assert PRESETS["paper"].pick_readout == "argmax"
    assert PRESETS["small"].pick_readout == "mask" and PRESETS["tiny"].pick_readout == "mask"


def test_official_options_are_checked_in_one_line():
    with pytest.raises(ValueError, match="crop_size must be even"):
        replace(PRESETS["paper"], crop_size=65)
    with pytest.raises(ValueError, match="text_model"):
        replace(PRESETS["paper"], text_model="openai/clip-vit-base-patch16")
    with pytest.raises(ValueError, match="clip_batchnorm"):
        replace(PRESETS["paper"], clip_batchnorm="frozen")
    with pytest.raises(ValueError, match="unknown clip_config key 'width'"):
        replace(PRESETS["paper"], clip_config={"width": 8})
