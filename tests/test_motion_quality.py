"""The dancer moves like the dancer (#16): the stream's smoothness against the recording it plays.

The measures (`workbench.core.performance.perform.smoothness`) must see a tremor at the hop rate, and the shipped
model's plain stream and its stream under each control must stay within bounds taken from
`benchmarks/motion_quality.py` with a margin.
"""

import importlib
import sys
from pathlib import Path

import numpy as np
import pytest

import workbench as wb
from workbench.core.performance.perform import ALIGN_SHARES, controlled_stream, smoothness

sys.path.insert(0, str(Path(__file__).parents[1] / "benchmarks"))

#: the goals of #16 for the shipped model's plain stream, 400 frames at enc = 1 through the engine's notch:
#: acceleration and hop-band energy as ratios to the looped recording's. Measured 1.04 and 1.22 (dance_a),
#: 0.69 and 0.38 (dance_b); the blend alone, without the notch, gives 1.21 and 4.19, 0.90 and 3.08
#: (benchmarks/motion_quality.py; docs/results.md)
BOUNDS = {"deepmimic:dance_a": (1.15, 2.0), "deepmimic:dance_b": (1.15, 2.0)}


@pytest.fixture(scope="module")
def dance_b():
    return wb.load_motion("deepmimic:dance_b")


def test_the_recording_against_itself_is_one_and_a_wobble_at_the_hop_rate_is_seen(dance_b):
    looped = np.resize(dance_b.positions(), (400,) + dance_b.positions().shape[1:])
    same = smoothness(looped, dance_b)
    assert same["acceleration_ratio"] == pytest.approx(1.0) and same["hop_band_ratio"] == pytest.approx(1.0)
    t = np.arange(400) / 50.0
    wobble = looped + 0.5 * np.sin(2 * np.pi * 12.5 * t)[:, None, None]  # half a centimetre at the hop rate
    trembling = smoothness(wobble, dance_b)
    assert trembling["hop_band_ratio"] > 5 and trembling["acceleration_ratio"] > 1.5


@pytest.mark.parametrize("clip", sorted(BOUNDS))
def test_the_shipped_models_stream_stays_as_smooth_as_measured(clip):
    motion = wb.load_motion(clip)
    engine = wb.Engine(wb.load_model(), motion)
    engine.set_iterations(enc=1, int=0)
    measured = smoothness(engine.render(400).positions, motion)
    acceleration, hop_band = BOUNDS[clip]
    assert measured["acceleration_ratio"] <= acceleration and measured["hop_band_ratio"] <= hop_band, measured


#: the worst held pose and the paper's reach (benchmarks/motion_quality.py), 400 frames through the notch:
#: acceleration ratios measured with the engine's glide and without it, 1.26 and 2.64 (dance_b, left
#: shoulder at enc = int = 10), 1.41 and 1.65 (dance_a, the right hand 30 cm up and 20 cm out, png 20);
#: with the alignment as well (`Engine(align=0.5)`), 0.88 for that held joint
CONTROLLED = [
    ("deepmimic:dance_b", "orientation", ("left_shoulder", (0, 0, -120))),
    ("deepmimic:dance_a", "position", ("right_hand", (0, 30, 20))),
]


def controlled_ratios(clip, control, pose, runs) -> dict:
    motion, model = wb.load_motion(clip), wb.load_model()
    return {
        name: smoothness(
            controlled_stream(model, motion, 400, control, pose, notch=wb.Engine.NOTCH, glide=glide, align=align), motion
        )["acceleration_ratio"]
        for name, glide, align in runs
    }


@pytest.mark.parametrize("clip, control, pose", CONTROLLED)
def test_under_a_control_the_glide_keeps_the_body_within_the_goal(clip, control, pose):
    """#16's goal with a control, 1.5x the recording's acceleration, is met by the engine's glide of what
    the controls add (the paper's controls alone tremble past it)."""
    ratio = controlled_ratios(clip, control, pose, (("glide", wb.Engine.GLIDE, None), ("paper", None, None)))
    assert ratio["glide"] <= 1.5 < ratio["paper"], ratio


def test_the_alignment_takes_out_much_of_what_the_glide_leaves_under_a_held_joint():
    ratio = controlled_ratios(*CONTROLLED[0], (("aligned", wb.Engine.GLIDE, ALIGN_SHARES[0]), ("glide", wb.Engine.GLIDE, None)))
    assert ratio["aligned"] <= 0.8 * ratio["glide"], ratio


def test_the_priors_yardstick_cuts_stretches_of_the_training_part_as_long_as_the_validation_part():
    """`benchmarks/motion_quality.py` judges the validation's latent means against stretches of the
    training part cut as the validation part is: as many windows, every one of them a training window."""
    from motion_quality import split_windows

    model = wb.load_model()
    validation, training = split_windows(model, 1), split_windows(model, 0)
    trained = {w.tobytes() for w in training}
    for seed in range(3):
        stretch = split_windows(model, 0, np.random.default_rng(seed))
        assert stretch.shape == validation.shape
        assert all(w.tobytes() in trained for w in stretch)
    assert not any(w.tobytes() in trained for w in validation)


def test_the_alignments_measure_leaves_out_the_poses_of_joints_the_skeleton_lacks(monkeypatch, dance_b):
    """A skeleton without a shoulder or a hand that `HELD_POSES` and `REACHES` name is measured on the rest
    (`perform.controls_tremor`), and a card of none says nothing of its controls."""
    perform = importlib.import_module(
        "workbench.core.performance.perform"
    )  # the module: workbench.core.performance.perform is also its function
    model = wb.load_model()
    for control in ("orientation", "position"):
        with pytest.raises(wb.ControlError, match="tail"):
            controlled_stream(model, dance_b, 40, control, ("tail", (0, 0, 0)))
    monkeypatch.setattr(perform, "HELD_POSES", (("tail", (0, 0, 0)), perform.HELD_POSES[1]))
    monkeypatch.setattr(perform, "REACHES", (("tail", (0, 30, 20)),))
    figures = perform.controls_tremor(model, [dance_b], None)
    one = smoothness(
        controlled_stream(
            model, dance_b, 400, "orientation", perform.HELD_POSES[1], notch=wb.Engine.NOTCH, glide=wb.Engine.GLIDE
        ),
        dance_b,
    )
    assert figures == {"deepmimic:dance_b": {"orientation": round(one["acceleration_ratio"], 3)}}
    monkeypatch.setattr(perform, "HELD_POSES", ())
    assert perform.alignment_for(model, [dance_b])["align"] is None


@pytest.mark.slow
def test_a_body_that_trembles_gets_the_least_share_that_steadies_it(monkeypatch):
    """`perform.alignment_for` on the shipped body, judged by a stricter goal: where no share brings it
    within, every share is tried and the last given; where the first does, only the first."""
    perform = importlib.import_module("workbench.core.performance.perform")
    model, dance_a = wb.load_model(), wb.load_motion("deepmimic:dance_a")

    def worst(figures):
        return max(figures["deepmimic:dance_a"].values())

    monkeypatch.setattr(perform, "TREMBLES", 0.1)
    strict = perform.alignment_for(model, [dance_a])
    tried = {float(share): worst(figures) for share, figures in strict["aligned_acceleration_ratio"].items()}
    assert list(tried) == list(perform.ALIGN_SHARES) and strict["align"] == perform.ALIGN_SHARES[-1]
    unaligned, first = worst(strict["acceleration_ratio"]), tried[perform.ALIGN_SHARES[0]]
    assert first < unaligned  # the alignment steadies it
    monkeypatch.setattr(perform, "TREMBLES", (first + unaligned) / 2)
    steadied = perform.alignment_for(model, [dance_a])
    assert steadied["align"] == perform.ALIGN_SHARES[0] and list(steadied["aligned_acceleration_ratio"]) == [
        str(perform.ALIGN_SHARES[0])
    ]
    assert steadied["acceleration_ratio"] == strict["acceleration_ratio"]
