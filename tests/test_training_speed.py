"""Training that fits a lunch break (#15): early stopping keeps the best epoch, the estimate is printed and
holds, a recording too short to train on is refused before anything is written."""

import re
import time
from dataclasses import replace

import numpy as np
import pytest

import workbench as wb
from workbench.core.model import ModelConfig
from workbench.core.training import fitting
from workbench.core.training.config import LEAST_BATCHES
from workbench.core.training.validation import evaluate, split_by_time

SMALL = ModelConfig(hidden=32, dense=32, disc_hidden=32)


@pytest.mark.slow
@pytest.mark.train
def test_training_stops_when_validation_stops_improving_and_keeps_the_best_epoch(dance_a, tmp_path):
    config = wb.TrainConfig(
        epochs=250, patience=0.02, window_stride=1, batch_size=16, mirror=False, seed=1, measure_alignment=False
    )
    model = wb.train([dance_a], tmp_path, SMALL, config, progress=False)
    assert config == wb.TrainConfig(
        epochs=250, patience=0.02, window_stride=1, batch_size=16, mirror=False, seed=1, measure_alignment=False
    )
    assert SMALL == ModelConfig(hidden=32, dense=32, disc_hidden=32)  # the caller's configs are left as they were
    card, history = model.card, model.card["history"]
    assert card["stopped_early"] and len(history) < 250 and card["max_epochs"] == 250
    errors = [row["val_position_cm"] for row in history]
    assert card["best_epoch"] == int(np.argmin(errors)) + 1 == len(history) - 5
    (a, b), (c, d) = wb.core.training.split_by_time(dance_a, 8, config.val_fraction)
    again = wb.evaluate(wb.load_model(tmp_path), wb.windows(dance_a.rotations[c:d], 8))
    assert again["position_error_cm"] == pytest.approx(min(errors), abs=1e-4) and min(errors) < errors[-1]
    assert card["metrics"]["validation"]["position_error_cm"] == pytest.approx(min(errors), abs=1e-4)
    resumed = wb.train([dance_a], tmp_path, SMALL, config, resume=True, progress=False)
    assert len(resumed.card["history"]) == len(history), "a run that stopped stays stopped"
    assert resumed.card["weights"]["sha256"] == card["weights"]["sha256"]


@pytest.mark.slow
@pytest.mark.train
def test_the_estimate_is_printed_before_training_and_holds(cmu_dir, tmp_path, capsys):
    clip = wb.load_motion(cmu_dir / "01_01.bvh")
    model = wb.train([clip], tmp_path, train_config=wb.TrainConfig(epochs=15, patience=0, measure_alignment=False), progress=True)
    printed = capsys.readouterr()
    line = next(line for line in printed.out.splitlines() if "about" in line)
    assert re.search(r"at most 15 epochs, about \d+ seconds$", line), line
    estimate, real = model.card["estimated_time_s"], model.card["wall_time_s"]
    assert 0.4 < estimate / real < 2.5, (estimate, real)
    assert "validation" in printed.err and " cm (best " in printed.err, "the progress bar shows the validation error"


@pytest.mark.train
def test_a_first_validations_one_time_cost_is_not_counted_in_every_epoch(dance_a, tmp_path, monkeypatch):
    """A first call's one-time cost (the played model's LSTM compiled, when epochs were validated with it):
    the plan of a first training on the CMU files said 163 minutes for a run of 20."""
    calls, validation_errors = [], fitting._Trainer.validation_errors

    def first_slow(trainer, windows):
        if not calls:
            time.sleep(1.0)  # what a compile costs the first call
        calls.append(len(windows))
        return validation_errors(trainer, windows)

    monkeypatch.setattr(fitting._Trainer, "validation_errors", first_slow)
    plans = []
    config = wb.TrainConfig(epochs=20, patience=0, measure_alignment=False)
    wb.train([dance_a], tmp_path, SMALL, config, progress=False, on_plan=plans.append)
    assert len(calls) > 20 and plans[0]["estimated_s"] < 10, plans[0]  # 20 epochs of the first call's second: 20 s


@pytest.mark.train
def test_each_epoch_validates_the_network_as_the_played_model_would(dance_a, tmp_path):
    """The epochs are validated in torch, the card in NumPy as the model plays: the same figure."""
    torch = pytest.importorskip("torch")
    config = wb.TrainConfig(epochs=3, mirror=False, window_stride=1, patience=0, measure_alignment=False)
    model = wb.train([dance_a], tmp_path, SMALL, config, progress=False)
    c, d = split_by_time(dance_a, 8, config.val_fraction)[1]
    windows = wb.windows(dance_a.rotations[c:d], 8)
    trainer = fitting._Trainer(model.network(), config, 3, dance_a.skeleton, torch.device("cpu"))
    played = evaluate(model, windows)
    assert trainer.validation_errors(torch.from_numpy(windows)) == pytest.approx(
        (played["position_error_cm"], played["rotation_error_deg"]), rel=1e-4
    )
    best = model.card["history"][model.card["best_epoch"] - 1]  # the model is the best epoch's
    assert best["val_position_cm"] == pytest.approx(played["position_error_cm"], rel=1e-4)


@pytest.mark.slow
@pytest.mark.train
@pytest.mark.parametrize(
    "frames, message",
    [
        (20, r"10 training windows of 8 frames, fewer than a batch of 32; give at least 0.5 s of motion .*--batch-size"),
        (12, r"12 frames are too few for windows of 8 on both sides of the split; give at least 16 frames"),
    ],
)
def test_a_recording_too_short_to_train_on_is_refused_and_nothing_is_lost(cmu_dir, tmp_path, frames, message):
    short = tmp_path / "short.bvh"
    clip = wb.load_motion(cmu_dir / "01_01.bvh")
    wb.save_bvh(replace(clip, rotations=clip.rotations[:frames], root_positions=clip.root_positions[:frames]), short)
    out = tmp_path / "model"
    wb.train([clip], out, SMALL, wb.TrainConfig(epochs=1, mirror=False, measure_alignment=False), progress=False)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    with pytest.raises(wb.MotionFileError, match=r"short\.bvh: too short to train on: " + message):
        wb.train([short], out, SMALL, progress=False)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


@pytest.mark.train
def test_a_recording_shorter_than_a_batch_trains_in_batches_of_all_its_windows(dance_a, tmp_path):
    config = wb.TrainConfig(epochs=2, batch_size=256, measure_alignment=False)
    model = wb.train([dance_a], tmp_path, SMALL, config, progress=False)
    card = model.card
    assert card["windows_per_epoch"] == card["training_windows"] < config.batch_size, card["training_windows"]
    assert len(card["history"]) == 2


def test_a_training_sized_by_the_data_takes_batches_of_128_only_where_they_make_enough_of_them():
    config = wb.TrainConfig()
    # the benchmark's five minutes of mocap, mirrored (benchmarks/train_speed.py): a million windows in batches of 128
    assert config.batch(25_946) == 128 and config.seen(25_946) == 1_000_000
    assert config.max_epochs(25_946) * config.windows_per_epoch(25_946) == pytest.approx(1_000_000, rel=0.01)
    # half a minute: batches between, still at least LEAST_BATCHES of them
    assert 32 < config.batch(2_500) < 128 and config.seen(2_500) // config.batch(2_500) >= LEAST_BATCHES
    # the dance clips: batches of 32, as before #40, and all the windows where there are fewer
    assert config.batch(330) == 32 and config.batch(20) == 20
    # epochs given: the batch given
    assert wb.TrainConfig(epochs=3).batch(330) == 128


@pytest.mark.train
def test_the_card_and_the_plan_say_the_batch_a_short_recording_trained_in(dance_a, tmp_path, capsys):
    config = wb.TrainConfig(passes=1, mirror=False, patience=0, measure_alignment=False)
    model = wb.train([dance_a], tmp_path, SMALL, config, progress=True)
    assert model.card["batch"] == 32 and model.card["windows_per_epoch"] % 32 == 0, model.card["windows_per_epoch"]
    assert " an epoch in batches of 32, " in capsys.readouterr().out


@pytest.mark.train
def test_subnormal_floats_count_as_zero_while_training_and_only_then(dance_a, tmp_path):
    torch = pytest.importorskip("torch")
    tiny = 1e-39  # below float32's smallest normal number, 1.2e-38: the CPU's slow path
    seen = []
    wb.train(
        [dance_a],
        tmp_path,
        SMALL,
        wb.TrainConfig(epochs=2, mirror=False, measure_alignment=False),
        progress=False,
        on_epoch=lambda row: seen.append((torch.tensor([tiny]) * 1.0).item()),
    )
    assert seen == [0.0, 0.0], "training flushes subnormals (fitting.fit)"
    assert (torch.tensor([tiny]) * 1.0).item() == pytest.approx(tiny, rel=1e-3), "and gives the setting back"


@pytest.mark.parametrize(
    ("cuda", "mps", "chosen"), [(True, True, "cuda"), (False, True, "mps"), (False, False, "cpu"), (True, False, "cuda")]
)
def test_the_automatic_device_is_a_cuda_card_else_apples_gpu_else_the_cpu(monkeypatch, cuda, mps, chosen):
    import torch

    from workbench.core.training.fitting import _device

    monkeypatch.setattr(torch.cuda, "is_available", lambda: cuda)
    monkeypatch.setattr(torch.backends.mps, "is_available", lambda: mps)
    assert _device("auto").type == chosen
    assert _device("cpu").type == "cpu"  # a device named is the one used
