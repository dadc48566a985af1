"""The console command, run as a user runs it: the installed `puppeteer` script in a subprocess."""

import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

import workbench as wb


def puppeteer(*args):
    exe = shutil.which("puppeteer", path=os.path.dirname(sys.executable)) or shutil.which(
        "puppeteer"
    )  # the venv's, active or not
    assert exe, "the console script `puppeteer` is not installed (pip install -e .)"
    return subprocess.run([exe, *args], capture_output=True, text=True, timeout=120)


def test_info_on_the_bundled_default():
    out = puppeteer("info", "deepmimic:dance_a")
    assert out.returncode == 0, out.stderr
    assert "frames:   81 at 50 fps (98 at 60 fps in the source)" in out.stdout
    assert "duration: 1.600 s" in out.stdout and "unit:     m in the source" in out.stdout
    assert "right_elbow" in out.stdout and "parent right_shoulder" in out.stdout
    assert "= right_hand" in out.stdout


def test_info_on_a_cmu_file(cmu_dir):
    out = puppeteer("info", str(cmu_dir / "01_01.bvh"), "--fps", "120")
    assert out.returncode == 0, out.stderr
    assert "frames:   2752 at 120 fps" in out.stdout and "31 joints" in out.stdout and "unit:     cmu" in out.stdout


def test_list_names_every_bundled_clip(pybullet_clips):
    out = puppeteer("info", "--list")
    assert out.returncode == 0
    names = [line.split("\t")[0] for line in out.stdout.splitlines()]
    assert "deepmimic:dance_a" in names and "deepmimic:walker/turn_left0" in names and len(names) == 20


@pytest.mark.parametrize(
    "args, message",
    [
        (("info", "nowhere.bvh"), "nowhere.bvh: no such file"),
        (("info", "deepmimic:tango"), "deepmimic:tango"),  # no such clip, or pybullet's clips are not installed
    ],
)
def test_errors_are_one_clear_line(args, message):
    out = puppeteer(*args)
    assert out.returncode == 2 and message in out.stderr and "Traceback" not in out.stderr


@pytest.mark.slow
@pytest.mark.train
def test_train_then_eval_from_the_command_line(tmp_path):
    out = tmp_path / "model"
    trained = puppeteer("train", "deepmimic:dance_a", "--out", str(out), "--epochs", "2", "--hidden", "16", "--seed", "5")
    assert trained.returncode == 0, trained.stderr
    assert "position error" in trained.stdout and (out / "card.json").is_file() and (out / "model.safetensors").is_file()
    import json

    card = json.loads((out / "card.json").read_text())
    assert card["command"].startswith("puppeteer train deepmimic:dance_a") and card["seed"] == 5
    share = card["engine"]["align"]
    said = f"the engine aligns its controlled windows (share {share:g})" if share else "the engine plays it as it is"
    assert "under a control:" in trained.stdout and said in trained.stdout, trained.stdout
    evaluated = puppeteer("eval", str(out), "deepmimic:dance_b", "--frames", "0:40")
    assert evaluated.returncode == 0, evaluated.stderr
    assert "deepmimic:dance_b frames 0:40: 33 windows" in evaluated.stdout
    assert "rotation error" in evaluated.stdout and "latent std" in evaluated.stdout


@pytest.mark.slow
@pytest.mark.train
def test_train_writes_its_progress_for_a_program_to_follow_and_resumes(tmp_path):
    import json

    out, progress = tmp_path / "model", tmp_path / "progress.jsonl"
    args = (
        "train",
        "deepmimic:dance_a",
        "--out",
        str(out),
        "--hidden",
        "16",
        "--progress",
        str(progress),
        "--patience",
        "0",
        "--no-measure-alignment",
    )
    assert puppeteer(*args, "--epochs", "2", "--checkpoint-every", "1").returncode == 0
    rows = [json.loads(line) for line in progress.read_text().splitlines()]
    assert rows[0]["plan"]["max_epochs"] == 2 and rows[0]["plan"]["epoch"] == 0 and rows[0]["plan"]["estimated_s"] >= 0
    assert [r["epoch"]["epoch"] for r in rows[1:]] == [1, 2]
    assert all(r["epoch"]["val_position_cm"] > 0 and r["epoch"]["wall_s"] > 0 for r in rows[1:])
    progress.unlink()
    assert puppeteer(*args, "--epochs", "3", "--resume").returncode == 0
    rows = [json.loads(line) for line in progress.read_text().splitlines()]
    assert rows[0]["plan"]["epoch"] == 2 and len(rows[0]["plan"]["history"]) == 2 and rows[1]["epoch"]["epoch"] == 3


@pytest.mark.slow
@pytest.mark.train
def test_eval_refuses_a_motion_of_another_skeleton(tmp_path, cmu_dir):
    out = tmp_path / "model"
    assert (
        puppeteer(
            "train", "deepmimic:dance_a", "--out", str(out), "--epochs", "1", "--hidden", "8", "--no-measure-alignment"
        ).returncode
        == 0
    )
    refused = puppeteer("eval", str(out), str(cmu_dir / "01_01.bvh"))
    assert refused.returncode == 2 and "does not match the model's" in refused.stderr
    missing = puppeteer("eval", str(tmp_path / "nothing"), "deepmimic:dance_a")
    assert missing.returncode == 2 and "no such model directory" in missing.stderr


def test_perform_writes_a_bvh_and_the_metrics(tmp_path):
    import json

    import workbench as wb

    out = tmp_path / "show"
    run = puppeteer(
        "perform",
        "--motion",
        "deepmimic:dance_b",
        "--seconds",
        "2",
        "--orient",
        "right_shoulder",
        "--euler",
        "0",
        "0",
        "-120",
        "--enc",
        "5",
        "--int",
        "5",
        "--reach",
        "left_hand",
        "--target",
        "20",
        "30",
        "-40",
        "--png",
        "10",
        "--sca",
        "0.8",
        "--out",
        str(out),
    )
    assert run.returncode == 0, run.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    for key in (
        "frames",
        "step_ms_p50",
        "step_ms_p99",
        "orientation_error_deg",
        "target_distance_cm",
        "baseline_distance_cm",
        "deviation_cm",
    ):
        assert isinstance(metrics[key], (int, float)), key
    assert metrics["frames"] == 100 and metrics["target_distance_cm"] < metrics["baseline_distance_cm"]
    motion = wb.load_motion(out / "motion.bvh", fps=None)
    assert (
        motion.n_frames == 100
        and motion.fps == 50
        and motion.skeleton.joint_names == wb.load_motion("deepmimic:dance_b").skeleton.joint_names
    )


def test_perform_reads_and_writes_paths_with_spaces_and_letters_beyond_ascii(tmp_path):
    import workbench as wb

    source = tmp_path / "Tänze – Probe 1" / "mein Tanz ü.bvh"
    source.parent.mkdir()
    wb.save_bvh(wb.load_motion("deepmimic:dance_b"), source)
    out = tmp_path / "Aufnahme – Åsa 1"
    run = puppeteer("perform", "--motion", str(source), "--seconds", "1", "--instrument", "--out", str(out))
    assert run.returncode == 0, run.stderr
    assert {"motion.bvh", "metrics.json", "audio.wav"} <= {p.name for p in out.iterdir()}
    assert wb.load_motion(out / "motion.bvh").n_frames == 50


def test_perform_refuses_bad_controls_in_one_line(tmp_path):
    run = puppeteer("perform", "--orient", "right_shoulder", "--enc", "2", "--int", "4", "--out", str(tmp_path / "x"))
    assert run.returncode == 2 and "int (4) must not exceed enc (2)" in run.stderr and "Traceback" not in run.stderr


def test_perform_with_the_instrument_writes_audio(tmp_path):
    import json

    from scipy.io import wavfile

    out = tmp_path / "show"
    run = puppeteer("perform", "--motion", "deepmimic:dance_b", "--seconds", "2", "--instrument", "--out", str(out))
    assert run.returncode == 0, run.stderr
    rate, audio = wavfile.read(out / "audio.wav")
    metrics = json.loads((out / "metrics.json").read_text())
    assert rate == 48_000 and audio.shape == (2 * 48_000, 2)
    assert metrics["excitations"] > 0 and metrics["filters_excited"] > 0 and metrics["audio_rtf"] > 0
    assert audio.dtype == np.int16  # 16-bit PCM: what every reader opens
    assert 0 < metrics["peak"] <= 1.0 and abs(float(abs(audio).max()) / 32767 - metrics["peak"]) < 1e-4


def test_every_config_field_is_an_option_of_train():
    """The command sets whatever TrainConfig and ModelConfig hold; what it is not given stays the default."""
    import dataclasses

    from workbench.cli import _config_from, build_parser

    args = build_parser().parse_args(
        [
            "train",
            "deepmimic:dance_a",
            "--out",
            "m",
            "--lr-final",
            "1e-4",
            "--no-mirror",
            "--lstm-layers",
            "2",
            "--epochs",
            "3",
            "--yaw-augment",
            "--w-prior",
            "0.5",
        ]
    )
    train, model = _config_from(args, wb.TrainConfig, "train_"), _config_from(args, wb.ModelConfig, "model_")
    assert (train.lr_final, train.mirror, train.yaw_augment, train.epochs) == (1e-4, False, True, 3)
    assert (model.lstm_layers, model.w_prior) == (2, 0.5)
    assert (
        dataclasses.replace(train, lr_final=wb.TrainConfig.lr_final, mirror=True, yaw_augment=False, epochs=None)
        == wb.TrainConfig()
    )
    help_text = build_parser()._subparsers._group_actions[0].choices["train"].format_help()
    for config, skipped in ((wb.TrainConfig, {"sources"}), (wb.ModelConfig, {"n_joints", "joint_weights"})):
        for f in dataclasses.fields(config):
            assert f.name in skipped or "--" + f.name.replace("_", "-") in help_text, f.name
    words = " ".join(help_text.split())  # each option's help is its field's, from the field's metadata
    for config, skipped in ((wb.TrainConfig, {"sources"}), (wb.ModelConfig, {"n_joints", "joint_weights"})):
        for f in dataclasses.fields(config):
            if f.name not in skipped:
                assert f"{' '.join(f.metadata['help'].split())} (default {f.default})" in words, f.name
    assert "an epoch trains on one window in this many, drawn anew each epoch" in words


@pytest.mark.parametrize(
    "option, value, need",
    [
        ("--seq-len", "0", "must be a whole number of at least 2"),
        ("--batch-size", "0", "must be a whole number of at least 1"),
        ("--lr", "0", "must be a number more than 0"),
        ("--epochs", "-1", "must be None (sized by the data) or a whole number of at least 1"),
        ("--hidden", "0", "must be a whole number of at least 1"),
        ("--val-fraction", "1", "must be a number at least 0 and at most 0.9"),
        ("--device", "gpu", "must be auto, cpu, cuda (or cuda:N) or mps"),
    ],
)
def test_train_refuses_an_unusable_setting_in_one_line_naming_the_option(tmp_path, capsys, option, value, need):
    from workbench.cli import main

    assert main(["train", "deepmimic:dance_a", "--out", str(tmp_path / "model"), option, value]) == 2
    err = capsys.readouterr().err
    assert err == f"puppeteer train: {option} {value}: {need}\n"
    assert not (tmp_path / "model").exists()  # refused before anything was written


def test_configs_are_checked_when_made():
    """As the Python API makes them (a card that breaks them: test_model's bad model files)."""
    with pytest.raises(wb.ConfigError, match=r"ModelConfig.latent_dim = 0: must be a whole number"):
        wb.ModelConfig(latent_dim=0)
    with pytest.raises(wb.ConfigError, match=r"TrainConfig.joint_swap = 1.5: must be a number at least 0 and at most 1"):
        wb.TrainConfig(joint_swap=1.5)
    with pytest.raises(wb.ConfigError, match=r"ModelConfig.joint_weights = \(1.0, 2.0\): must be None or 13 numbers"):
        wb.ModelConfig(joint_weights=(1.0, 2.0))
