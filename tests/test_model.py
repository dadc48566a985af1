import json
import pickle
import subprocess
import sys

import numpy as np
import pytest
import torch
from safetensors.numpy import save_file

import workbench as wb
from workbench.core.model import ModelConfig, WindowCodec, weight_shapes
from workbench.core.model.network import AdversarialAutoencoder, autoencoder_losses, weights_of
from workbench.core.performance.perform import ALIGN_SHARES, TREMBLES, alignment_for
from workbench.core.training import split_by_time


@pytest.fixture(scope="module")
def dance_windows(dance_a):
    return torch.from_numpy(wb.windows(dance_a.rotations, 8)).float()


def test_prior_gradient_reaches_the_encoder_and_latent_can_be_negative(dance_a, dance_windows):
    torch.manual_seed(0)
    net = AdversarialAutoencoder(ModelConfig(w_rotation=0, w_position=0, w_norm=0, w_prior=1))
    offsets = torch.as_tensor(dance_a.skeleton.offsets, dtype=torch.float32)
    loss, parts, z = autoencoder_losses(net, dance_windows[:32], offsets, dance_a.skeleton.parents)
    loss.backward()
    encoder_grad = sum(p.grad.abs().sum() for n, p in net.named_parameters() if n.startswith("encoder"))
    decoder_grad = sum(p.grad.abs().sum() for n, p in net.named_parameters() if n.startswith("decoder"))
    assert encoder_grad > 0, "the adversarial (generator) term must shape the encoder"
    assert decoder_grad == 0
    assert (z < 0).any() and (z > 0).any(), "no ReLU on the latent"


def test_rotation_loss_treats_q_and_minus_q_alike(dance_a, dance_windows):
    torch.manual_seed(0)
    net = AdversarialAutoencoder(ModelConfig())
    offsets = torch.as_tensor(dance_a.skeleton.offsets, dtype=torch.float32)
    x = dance_windows[:16]
    flipped = x.clone()
    flipped[:, :, 3] *= -1  # one joint's quaternions negated: the same rotations
    with torch.no_grad():
        a = autoencoder_losses(net, x, offsets, dance_a.skeleton.parents)[1]
        b = autoencoder_losses(net, flipped, offsets, dance_a.skeleton.parents)[1]
    assert torch.allclose(a["rotation"], b["rotation"]) and torch.allclose(a["position"], b["position"])


@pytest.mark.parametrize("net", ["shipped", "two layers", "autoregressive, two layers"])
def test_the_window_codec_computes_what_the_network_does(net, dance_windows):
    if net == "shipped":
        net = wb.load_model().network()
    else:
        torch.manual_seed(1)
        decoder = "autoregressive" if net.startswith("autoregressive") else "repeat"
        config = ModelConfig(hidden=40, lstm_layers=2, dense=24, latent_dim=12, decoder=decoder)
        net = AdversarialAutoencoder(config).eval()
    x = dance_windows[::7].clone()
    x[::2, :, 4] *= -1  # signs the encoder must make canonical, as in a decoded window
    codec = WindowCodec(net.config, weights_of(net))
    with torch.no_grad():
        z, q = net.encode(x), net.decode(net.encode(x))
    ours_z = np.stack([codec.encode(w) for w in x.numpy()])
    ours_q = np.stack([codec.decode(v) for v in z.numpy()])
    assert np.abs(ours_z - z.numpy()).max() < 1e-5 and np.abs(ours_q - q.numpy()).max() < 1e-5
    assert ours_z.dtype == np.float32 and ours_q.dtype == np.float32
    assert np.abs(codec.encode_batch(x.numpy()) - z.numpy()).max() < 1e-5  # the batch path: the index, evaluation
    assert np.abs(codec.decode_batch(z.numpy()) - q.numpy()).max() < 1e-5
    with pytest.raises(ValueError, match=r"pose sequence must be \(8, 13, 4\), got \(9, 13, 4\)"):
        codec.encode(np.zeros((9, 13, 4)))
    with pytest.raises(ValueError, match=r"latent vector must be"):
        codec.decode(np.zeros(net.config.latent_dim + 1))


@pytest.fixture(scope="module")
def tiny(tmp_path_factory, dance_a):
    out = tmp_path_factory.mktemp("tiny")
    model = wb.train(
        [dance_a],
        out,
        ModelConfig(hidden=32, dense=32, disc_hidden=32),
        wb.TrainConfig(epochs=6, checkpoint_every=3, mirror=False, seed=3, batch_size=8, window_stride=1, patience=0),
        progress=False,
    )
    return model, out


@pytest.mark.train
def test_training_lowers_the_loss_and_writes_a_full_card(tiny):
    model, out = tiny
    history = model.card["history"]
    assert history[-1]["rotation"] < 0.8 * history[0]["rotation"]
    assert history[-1]["position"] < history[0]["position"]
    card = json.loads((out / "card.json").read_text())
    for key in (
        "skeleton",
        "model_config",
        "train_config",
        "data",
        "seed",
        "epochs",
        "max_epochs",
        "best_epoch",
        "stopped_early",
        "estimated_time_s",
        "wall_time_s",
        "metrics",
        "date",
        "engine",
    ):
        assert key in card, key
    engine = card["engine"]  # six epochs: a body that trembles under its controls, aligned
    assert engine["measured_on"] == ["deepmimic:dance_a"] and set(engine["acceleration_ratio"]["deepmimic:dance_a"]) == {
        "orientation",
        "position",
    }
    worst = max(engine["acceleration_ratio"]["deepmimic:dance_a"].values())
    assert (engine["align"] is None) == (worst <= TREMBLES)
    if engine["align"] is not None:  # the least share that steadies it, or the last: each one tried, in order
        tried = {float(k): max(v["deepmimic:dance_a"].values()) for k, v in engine["aligned_acceleration_ratio"].items()}
        assert list(tried) == list(ALIGN_SHARES[: len(tried)]) and engine["align"] == list(tried)[-1]
        assert all(v > TREMBLES for v in list(tried.values())[:-1]) and (
            tried[engine["align"]] <= TREMBLES or len(tried) == len(ALIGN_SHARES)
        )
        assert min(tried.values()) < worst
    assert model.align == engine["align"] and wb.Engine(model, wb.load_motion("deepmimic:dance_a")).align == engine["align"]
    assert card["data"][0]["validation_frames"] == [69, 81] and card["data"][0]["train_frames"] == [0, 69]
    metrics = card["metrics"]["validation"]
    assert len(metrics["latent_mean"]) == 32 and len(metrics["latent_std"]) == 32
    assert metrics["position_error_cm"] > 0 and metrics["rotation_error_deg"] > 0


@pytest.mark.train
def test_save_and_load_give_identical_outputs(tiny, dance_windows):
    model, out = tiny
    again = wb.load_model(out)
    x = dance_windows[:20].numpy()
    assert np.array_equal(again.encode(x), model.encode(x))
    assert np.array_equal(again.decode(model.encode(x)), model.decode(model.encode(x)))


@pytest.mark.slow
@pytest.mark.train
def test_training_is_deterministic_and_resumes_exactly_after_a_crash(tiny, tmp_path, dance_a):
    model, _ = tiny

    def crash(row):
        if row["epoch"] == 4:
            raise KeyboardInterrupt  # the kernel dies after epoch 4; the checkpoint holds epoch 3

    args = (
        [dance_a],
        tmp_path,
        ModelConfig(hidden=32, dense=32, disc_hidden=32),
        wb.TrainConfig(
            epochs=6, checkpoint_every=3, mirror=False, seed=3, batch_size=8, window_stride=1, patience=0, measure_alignment=False
        ),
    )
    with pytest.raises(KeyboardInterrupt):
        wb.train(*args, progress=False, on_epoch=crash)
    resumed = wb.train(*args, resume=True, progress=False)
    assert [row["epoch"] for row in resumed.card["history"]] == [1, 2, 3, 4, 5, 6]
    for key, value in model.weights.items():
        assert np.array_equal(value, resumed.weights[key]), key


@pytest.mark.train
def test_the_weights_named_for_playing_are_the_networks(tiny):
    config = ModelConfig(hidden=40, lstm_layers=2, dense=24, latent_dim=12, disc_hidden=16)
    assert {k: tuple(v.shape) for k, v in AdversarialAutoencoder(config).state_dict().items()} == weight_shapes(config)
    model, _ = tiny
    assert list(model.weights) == list(weight_shapes(model.config))


def test_validation_windows_never_overlap_training_frames(dance_a):
    (a, b), (c, d) = split_by_time(dance_a, 8, 0.15)
    assert b == c and d == dance_a.n_frames and d - c >= 8


@pytest.mark.train
def test_motion_of_another_skeleton_is_refused(tiny, cmu_dir):
    model, _ = tiny
    with pytest.raises(wb.SkeletonError, match="does not match the model's.*lacks root, chest"):
        wb.check_motion_fits(model.skeleton, wb.load_motion(cmu_dir / "01_01.bvh"))


@pytest.fixture()
def model_copy(tiny, tmp_path):
    import shutil

    _, out = tiny
    target = tmp_path / "copy"
    shutil.copytree(out, target)
    return target


def edit_card(folder, change):
    card = json.loads((folder / "card.json").read_text())
    change(card)
    (folder / "card.json").write_text(json.dumps(card))


class Exploit:
    def __reduce__(self):
        return (open, ("/tmp/workbench-pickle-ran", "w"))


@pytest.mark.parametrize(
    "damage, message",
    [
        (lambda f: (f / "card.json").unlink(), "no model card here"),
        (lambda f: (f / "card.json").write_text("{not json"), "not readable JSON"),
        (lambda f: edit_card(f, lambda c: c.pop("model_config")), "lacks the field 'model_config'"),
        (lambda f: edit_card(f, lambda c: c["model_config"].update(colour=1)), "unknown keys: colour"),
        (
            lambda f: edit_card(f, lambda c: c["model_config"].update(hidden=-4)),
            r"ModelConfig.hidden = -4: must be a whole number of at least 1",
        ),
        (lambda f: edit_card(f, lambda c: c["skeleton"].pop("parents")), "'skeleton' lacks 'parents'"),
        (lambda f: edit_card(f, lambda c: c.update(format="something else")), "card field 'format'"),
        (lambda f: (f / "model.safetensors").write_bytes((f / "model.safetensors").read_bytes()[:500]), "sha256 differs"),
        (lambda f: (f / "model.safetensors").unlink(), "no weights file"),
        (lambda f: edit_card(f, lambda c: c["weights"].update(file="../elsewhere.bin")), "'weights.file' must be"),
        (lambda f: edit_card(f, lambda c: c.update(engine={"align": 1.5})), "'engine.align' must be a number in"),
    ],
)
def test_bad_model_files_are_refused_clearly(model_copy, damage, message):
    damage(model_copy)
    with pytest.raises(wb.ModelFileError, match=message) as err:
        wb.load_model(model_copy)
    assert str(model_copy) in str(err.value)


def test_foreign_and_malicious_weights_are_refused(model_copy):
    edit_card(model_copy, lambda c: c["weights"].pop("sha256"))  # no hash to catch it: the loader itself must
    weights = model_copy / "model.safetensors"
    weights.write_bytes(weights.read_bytes()[:700])
    with pytest.raises(wb.ModelFileError, match="not a readable safetensors file"):
        wb.load_model(model_copy)
    save_file(weights_of(AdversarialAutoencoder(ModelConfig(hidden=48, dense=32, disc_hidden=32))), str(weights))
    with pytest.raises(wb.ModelFileError, match=r"has shape \(192, 52\), the card.s model needs \(128, 52\)"):
        wb.load_model(model_copy)
    edit_card(model_copy, lambda c: c["weights"].update(file="model.pt"))  # the format before safetensors: a pickle
    with open(model_copy / "model.pt", "wb") as f:
        pickle.dump({"x": Exploit()}, f)
    with pytest.raises(wb.ModelFileError, match="not a readable weights file"):
        wb.load_model(model_copy)
    import os

    assert not os.path.exists("/tmp/workbench-pickle-ran"), "a pickled payload was executed"


def old_format(folder, model):
    """``folder`` as `save_model` wrote it before safetensors: ``model.pt``, a torch state_dict."""
    torch.save(model.network().state_dict(), folder / "model.pt")
    (folder / "model.safetensors").unlink()
    edit_card(folder, lambda c: c.update(weights={"file": "model.pt"}))


@pytest.mark.slow
@pytest.mark.train
def test_an_old_model_pt_plays_where_torch_is_and_converts_once(tiny, model_copy, dance_windows):
    model, _ = tiny
    old_format(model_copy, model)
    x = dance_windows[:20].numpy()
    assert np.array_equal(wb.load_model(model_copy).encode(x), model.encode(x))
    ran = subprocess.run(
        [sys.executable, "-m", "workbench.cli", "convert-model", str(model_copy)], capture_output=True, text=True
    )
    assert ran.returncode == 0, ran.stderr
    assert not (model_copy / "model.pt").exists() and (model_copy / "model.safetensors").is_file()
    assert np.array_equal(wb.load_model(model_copy).encode(x), model.encode(x))


@pytest.mark.train
def test_without_torch_an_old_model_says_how_to_convert_it(tiny, model_copy):
    old_format(model_copy, tiny[0])
    code = f"import sys; sys.modules['torch'] = None\nimport workbench as wb\nwb.load_model({str(model_copy)!r})"
    ran = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    last = ran.stderr.strip().splitlines()[-1]
    assert "ModelFileError" in last and "needs PyTorch" in last and f"puppeteer convert-model {model_copy}" in last


@pytest.mark.slow
def test_the_shipped_model_meets_its_cards_numbers():
    model = wb.load_model()
    card = model.card
    assert card["command"].startswith("puppeteer train") and card["model_config"]["latent_dim"] == 32
    assert (wb.core.model.trained.DEFAULT_MODEL / "model.safetensors").stat().st_size <= 20 * 2**20
    parts = []
    for entry in card["data"]:
        motion = wb.load_motion(entry["source"])
        a, b = entry["validation_frames"]
        for variant in [motion, motion.mirrored()] if card["train_config"]["mirror"] else [motion]:
            parts.append(wb.windows(variant.rotations[a:b], model.config.seq_len))
    metrics = wb.evaluate(model, np.concatenate(parts))
    expected = card["metrics"]["validation"]
    assert metrics["windows"] == expected["windows"]
    assert metrics["position_error_cm"] == pytest.approx(expected["position_error_cm"], rel=0.02)
    assert metrics["rotation_error_deg"] == pytest.approx(expected["rotation_error_deg"], rel=0.02)
    assert np.allclose(metrics["latent_mean"], expected["latent_mean"], atol=0.02)
    assert np.allclose(metrics["latent_std"], expected["latent_std"], atol=0.02)  # the prior's figures are these windows'
    engine = alignment_for(model, [wb.load_motion(s) for s in card["train_config"]["sources"]])
    assert engine["measured_on"] == ["deepmimic:dance_a", "deepmimic:dance_b"] and engine["align"] is None
    assert "engine" not in card and model.align is None  # trained before the measure, and needs no alignment: none


def test_joint_swap_gives_one_joint_another_windows_rotations(dance_windows):
    from workbench.core.training.fitting import _swap_joint

    x = dance_windows[:64]
    out = _swap_joint(x, 1.0, torch.Generator().manual_seed(1))
    changed = (out != x).any(-1).any(1)  # (B, J): which joints differ
    assert (changed.sum(1) <= 1).all() and changed.sum() > 40 and not changed[:, 0].any()
    rows, joints = changed.nonzero(as_tuple=True)
    for b, j in zip(rows.tolist(), joints.tolist()):
        assert any(torch.equal(out[b, :, j], x[d, :, j]) for d in range(64)), "taken from another window"
    assert torch.equal(_swap_joint(x, 0.0, torch.Generator()), x)


@pytest.mark.parametrize("seq_len", [8, 9])
def test_the_blend_loss_sees_overlapping_windows_that_disagree(dance_a, seq_len):
    """Three windows a hop apart, blended as the stream blends them: no loss when each decodes to the
    recording, a loss when the middle one is late by a frame (the wobble at the hop rate). An odd window
    (9 frames, hop 4) overlaps the next by more than a hop; its frames must still meet the next's in time."""
    from workbench.core.model.network import blend_loss

    config = ModelConfig(w_blend=1.0, seq_len=seq_len)
    frames, hop = config.training_frames, config.hop
    sequences = torch.from_numpy(wb.windows(dance_a.rotations, frames + 1)[::9].copy())
    offsets = torch.as_tensor(dance_a.skeleton.offsets)
    parents = dance_a.skeleton.parents
    agree = torch.stack([sequences[:, s : s + seq_len] for s in (0, hop, 2 * hop)], dim=1)
    assert blend_loss(config, agree, sequences[:, :frames], offsets, parents) < 1e-20
    late = agree.clone()
    late[:, 1] = sequences[:, hop + 1 : hop + 1 + seq_len]
    assert blend_loss(config, late, sequences[:, :frames], offsets, parents) > 0.05


@pytest.mark.train
@pytest.mark.parametrize("loss, frames", [("blend", 16), ("steady", 12)])
def test_training_with_a_loss_over_windows_a_hop_apart_trains_on_sequences_that_hold_them(dance_a, tmp_path, loss, frames):
    """The blend loss's three windows (16 frames), the steady loss's two (12)."""
    model = wb.train(
        [dance_a],
        tmp_path,
        ModelConfig(hidden=32, dense=32, disc_hidden=32, **{f"w_{loss}": 1.0}),
        wb.TrainConfig(epochs=2, mirror=False, batch_size=8, window_stride=1, patience=0, measure_alignment=False),
        progress=False,
    )
    assert model.card["training_windows"] == 69 - frames + 1  # the training frames [0, 69) in sequences of that length
    assert all(row[loss] > 0 for row in model.card["history"])
    assert "engine" not in model.card and model.align is None, "measure_alignment=False: the card names no alignment"


def test_holding_a_joint_holds_one_joint_of_each_pair_at_one_orientation_of_the_batch(dance_windows):
    """What joint orientation control does to the engine's windows, done to pairs of training windows: one
    joint (not the root) at one orientation in every frame of both, taken from a frame of the batch."""
    from workbench.core.model.network import hold_a_joint

    pairs = torch.stack([dance_windows[:40], dance_windows[4:44]], dim=1)  # (40, 2, 8, J, 4)
    held = hold_a_joint(pairs, dance_windows, torch.Generator().manual_seed(3))
    changed = (held != pairs).any(-1).any(2).any(1)  # (40, J): which joints differ in either window
    assert (changed.sum(1) <= 1).all() and changed.sum() > 30 and not changed[:, 0].any()
    frames = dance_windows.flatten(0, 1)  # every frame of the batch
    rows, joints = changed.nonzero(as_tuple=True)
    for b, joint in zip(rows.tolist(), joints.tolist()):
        orientation = held[b, 0, 0, joint]
        assert torch.equal(held[b, :, :, joint], orientation.expand(2, 8, 4)), "one orientation in every frame of both"
        assert (frames[:, joint] == orientation).all(-1).any(), "an orientation the batch has"


def test_the_steady_loss_takes_a_pair_of_every_sequence_of_the_batch(dance_a):
    """A change to the last sequence's second window alone changes the loss: no sequence of the batch is left out."""
    from workbench.core.model.network import steady_loss

    torch.manual_seed(0)
    config = ModelConfig(hidden=24, dense=16, latent_dim=8, w_steady=1.0)
    net = AdversarialAutoencoder(config)
    sequences = torch.from_numpy(wb.windows(dance_a.rotations, config.training_frames)[::7][:16].copy()).float()
    offsets, parents = torch.as_tensor(dance_a.skeleton.offsets, dtype=torch.float32), dance_a.skeleton.parents

    def loss(batch):
        with torch.no_grad():
            z = net.encode(batch[:, : config.seq_len])
            return float(steady_loss(net, batch, z, offsets, parents, torch.Generator().manual_seed(1)))

    changed = sequences.clone()
    changed[-1, config.seq_len :] = sequences[0, config.seq_len :]  # in its second window only
    assert abs(loss(changed) - loss(sequences)) > 1e-6


def test_the_steady_loss_sees_two_windows_that_disagree_where_they_overlap(dance_a):
    """Two windows a hop apart: no loss when each decodes to the recording, a loss when the second is late by
    a frame (as when a shifted latent moves each window its own way)."""
    from workbench.core.model.network import overlap_disagreement

    config = ModelConfig(w_steady=1.0)
    sequences = torch.from_numpy(wb.windows(dance_a.rotations, config.training_frames + 1)[::9].copy())
    offsets, parents = torch.as_tensor(dance_a.skeleton.offsets), dance_a.skeleton.parents
    hop = config.hop
    agree = torch.stack([sequences[:, hop:8], sequences[:, hop:8]], dim=1)  # the frames the two windows share
    assert config.training_frames == 12 and overlap_disagreement(config, agree, offsets, parents) < 1e-20
    assert ModelConfig(w_steady=1.0, w_blend=1.0).training_frames == 16  # the blend's three windows hold the pair
    late = agree.clone()
    late[:, 1] = sequences[:, hop + 1 : 9]
    assert overlap_disagreement(config, late, offsets, parents) > 1e-3


@pytest.mark.parametrize("decoder", ["repeat", "autoregressive"])
def test_a_windows_first_frames_decode_alone_as_in_the_whole_window(decoder):
    """The steady loss decodes only the frames of a second window that the first shares: they must be the
    whole window's first frames, for either decoder."""
    torch.manual_seed(3)
    net = AdversarialAutoencoder(ModelConfig(n_joints=5, hidden=16, dense=12, latent_dim=6, decoder=decoder))
    z = torch.randn(4, 6)
    with torch.no_grad():
        assert torch.equal(net.decode(z, frames=3), net.decode(z)[:, :3])


def test_the_autoregressive_decoder_feeds_each_frame_the_previous_pose_the_recordings_when_forced(dance_windows):
    """Forced always, each frame is decoded from the recording's previous frame: a change to the recording's
    frame 3 changes the output from frame 4 on, never before; fed its own poses, the recording does not matter."""
    torch.manual_seed(2)
    net = AdversarialAutoencoder(ModelConfig(hidden=24, dense=16, latent_dim=8, decoder="autoregressive")).eval()
    z = torch.randn(2, 8)
    teacher = dance_windows[:2].clone()
    changed = teacher.clone()
    changed[:, 3] = torch.nn.functional.normalize(changed[:, 3] + 0.5, dim=-1)
    with torch.no_grad():
        forced, forced_changed = (net.decode_raw(z, t, forcing=1.0) for t in (teacher, changed))
        own, own_changed = (net.decode_raw(z, t, forcing=0.0) for t in (teacher, changed))
    assert torch.equal(forced[:, :4], forced_changed[:, :4]) and (forced[:, 4:] - forced_changed[:, 4:]).abs().max() > 1e-3
    assert torch.equal(own, own_changed) and torch.equal(own, net.decode_raw(z))
    assert (forced - own).abs().max() > 1e-3


@pytest.mark.train
def test_an_autoregressive_model_trains_from_teacher_forcing_to_its_own_poses_and_plays(dance_a, tmp_path):
    model = wb.train(
        [dance_a],
        tmp_path,
        ModelConfig(hidden=32, dense=32, disc_hidden=32, decoder="autoregressive"),
        wb.TrainConfig(epochs=4, mirror=False, batch_size=8, window_stride=1, patience=0, measure_alignment=False),
        progress=False,
    )
    history = model.card["history"]
    assert model.card["model_config"]["decoder"] == "autoregressive" and history[-1]["rotation"] < history[0]["rotation"]
    played = wb.load_model(tmp_path)  # the card says how to play it: the codec decodes frame by frame
    assert played.config.decoder == "autoregressive"
    frames = wb.Engine(played, dance_a).render(40)
    assert np.isfinite(frames.positions).all() and np.allclose(np.linalg.norm(frames.rotations, axis=-1), 1, atol=1e-5)


def test_teacher_forcing_falls_from_always_to_never_over_its_share_of_the_epochs(dance_a):
    from workbench.core.training.fitting import _Trainer

    net = AdversarialAutoencoder(ModelConfig(hidden=8, dense=8, disc_hidden=8, latent_dim=4, decoder="autoregressive"))
    trainer = _Trainer(net, wb.TrainConfig(teacher_forcing=0.5), 100, dance_a.skeleton, torch.device("cpu"))
    seen = []
    for epoch in range(60):
        trainer.schedule.last_epoch = epoch  # where the learning rate's schedule stands: the epochs done
        seen.append(trainer.forcing)
    assert seen[0] == 1.0 and seen[25] == pytest.approx(0.5) and seen[50] == 0.0 == seen[59]
    assert _Trainer(net, wb.TrainConfig(teacher_forcing=0.0), 100, dance_a.skeleton, torch.device("cpu")).forcing == 0.0


def test_a_decoder_the_workbench_does_not_know_is_refused_by_name():
    with pytest.raises(ValueError, match=r"decoder.*'recurrent'.*repeat, autoregressive"):
        ModelConfig(decoder="recurrent")


def test_the_second_pass_loss_is_the_first_pass_loss_of_the_decoded_windows(dance_a):
    """With w_iterate the decoded windows are autoencoded again, as the engine's enc > 1 does, and that
    output's error against the recording is added: here computed again by hand from the network."""
    import torch

    from workbench.core.fk import forward_kinematics
    from workbench.core.model.network import AdversarialAutoencoder, autoencoder_losses

    torch.manual_seed(0)
    config = ModelConfig(hidden=16, dense=16, disc_hidden=16, w_iterate=1.0)
    net = AdversarialAutoencoder(config)
    x = torch.as_tensor(dance_a.rotations[None, :8], dtype=torch.float32).repeat(2, 1, 1, 1)
    offsets = torch.as_tensor(dance_a.skeleton.offsets, dtype=torch.float32)
    with_second, parts, _ = autoencoder_losses(net, x, offsets, dance_a.skeleton.parents)
    net.config = ModelConfig(hidden=16, dense=16, disc_hidden=16)  # the same network, one pass only
    without, _, _ = autoencoder_losses(net, x, offsets, dance_a.skeleton.parents)
    again = net(net(x))  # two passes, normalised outputs
    rotation = (1 - (again * x).sum(-1) ** 2).mean()
    parents = dance_a.skeleton.parents
    position = (
        (((forward_kinematics(again, offsets, parents) - forward_kinematics(x, offsets, parents)) / 10.0) ** 2).sum(-1).mean()
    )
    expected = config.w_rotation * rotation + config.w_position * position
    assert float(parts["iterate"]) == pytest.approx(expected.item(), rel=1e-5)
    assert (with_second - without).item() == pytest.approx(expected.item(), rel=1e-5)


def test_the_gradient_penalty_is_the_discriminators_slope_at_the_prior_samples_and_trains_it():
    """With w_penalty the discriminator's loss grows by w/2 times the mean squared gradient of its logit at
    the prior samples (R1): here the slope is estimated by central differences, not by autograd; and the
    term reaches the discriminator's weights."""
    from workbench.core.model.network import discriminator_loss

    torch.manual_seed(0)
    net = AdversarialAutoencoder(ModelConfig(hidden=16, dense=16, disc_hidden=16)).double()
    z = torch.randn(32, 32, dtype=torch.float64)
    plain = discriminator_loss(net, z, torch.Generator().manual_seed(5)).detach()
    real = torch.randn(z.shape, generator=torch.Generator().manual_seed(5), dtype=z.dtype)  # the samples it draws
    h, slope = 1e-6, torch.zeros_like(real)
    with torch.no_grad():
        for d in range(real.shape[1]):
            step = torch.zeros_like(real)
            step[:, d] = h
            slope[:, d] = (net.discriminator(real + step) - net.discriminator(real - step))[:, 0] / (2 * h)
    net.config = ModelConfig(hidden=16, dense=16, disc_hidden=16, w_penalty=4.0)
    penalised = discriminator_loss(net, z, torch.Generator().manual_seed(5)).detach()
    assert float(penalised - plain) == pytest.approx(0.5 * 4.0 * float((slope**2).sum(-1).mean()), rel=1e-6)
    assert float(penalised - plain) > 1e-3

    grads = []
    for config in (ModelConfig(hidden=16, dense=16, disc_hidden=16), net.config):
        net.config = config
        net.zero_grad()
        discriminator_loss(net, z, torch.Generator().manual_seed(5)).backward()
        grads.append(torch.cat([p.grad.flatten() for p in net.discriminator.parameters()]))
    assert not torch.allclose(grads[0], grads[1]), "the penalty must train the discriminator"
