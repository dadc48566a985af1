"""Model speed on one CPU thread: single-window encode+decode latency, batch encoding, training epoch.

    python benchmarks/model_speed.py [--model DIR] [--configs]

Prints p50/p99 latency of one encode+decode (the unit of work of the engine: joint orientation control
at enc = 10 does ten of them per step) through the torch network and through the `WindowCodec` (NumPy and numba)
the engine uses, with their ratio, batch encoding throughput in windows/s (the position-control
index) through both, and the wall time of one training epoch on the default data. With --configs, the same latency
for candidate layer sizes, including the public reference's (2 LSTM layers of 512, dense 512).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

import workbench as wb
from workbench.core.model import ModelConfig, WindowCodec
from workbench.core.model.network import AdversarialAutoencoder, weights_of
from workbench.core.motion import deepmimic


def latency_ms(one_pass, repeats=500):
    """p50 and p99 in ms of ``one_pass()``."""
    for _ in range(20):
        one_pass()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        one_pass()
        times.append(time.perf_counter() - start)
    return np.percentile(times, 50) * 1e3, np.percentile(times, 99) * 1e3


@torch.inference_mode()
def torch_latency_ms(net, x, repeats=500):
    return latency_ms(lambda: net.decode(net.encode(x)), repeats)


def codec_latency_ms(net, x, repeats=500):
    codec, window = WindowCodec(net.config, weights_of(net)), x[0].numpy()
    return latency_ms(lambda: codec.decode(codec.encode(window)), repeats)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--model", default=None, help="model directory (default: the shipped one)")
    parser.add_argument("--configs", action="store_true", help="also time candidate layer sizes")
    args = parser.parse_args()
    torch.set_num_threads(1)
    motion = wb.load_motion("deepmimic:dance_a")
    try:
        model = wb.load_model(args.model)
        net, label = model.network(), f"model {model.path}"
    except wb.ModelFileError as exc:
        print(f"({exc}; timing an untrained default-size model)")
        net, label = AdversarialAutoencoder(ModelConfig()).eval(), "untrained default config"
    x = torch.from_numpy(motion.rotations[None, :8]).float()
    p50, p99 = torch_latency_ms(net, x)
    print(
        f"{label}: one window encode+decode, 1 thread: torch p50 {p50:.3f} ms  p99 {p99:.3f} ms"
        f"  (x10 iterations = {10 * p50:.1f} ms p50)"
    )
    c50, c99 = codec_latency_ms(net, x)
    print(f"  the engine's WindowCodec (NumPy and numba): p50 {c50:.3f} ms  p99 {c99:.3f} ms  ({p50 / c50:.1f}x faster at p50)")
    batch = torch.from_numpy(wb.windows(motion.rotations, 8)).float().repeat(8, 1, 1, 1)
    with torch.inference_mode():
        net.encode(batch)
        start = time.perf_counter()
        net.encode(batch)
        rate = len(batch) / (time.perf_counter() - start)
    codec = WindowCodec(net.config, weights_of(net))
    codec.encode_batch(batch[:1024].numpy())
    start = time.perf_counter()
    for k in range(0, len(batch), 1024):  # in the batches `Model.encode` uses
        codec.encode_batch(batch[k : k + 1024].numpy())
    codec_rate = len(batch) / (time.perf_counter() - start)
    print(f"batch encoding ({len(batch)} windows): torch {rate:,.0f} windows/s, WindowCodec {codec_rate:,.0f} windows/s")

    if args.configs:
        for hidden, layers in [(64, 1), (128, 1), (192, 1), (256, 1), (128, 2), (256, 2), (512, 2)]:
            cfg = ModelConfig(hidden=hidden, lstm_layers=layers, dense=hidden)
            candidate = AdversarialAutoencoder(cfg).eval()
            p50, p99 = torch_latency_ms(candidate, x, repeats=200)
            c50, _ = codec_latency_ms(candidate, x, repeats=200)
            print(
                f"  LSTM {layers} x {hidden:3d}, dense {hidden:3d}: torch p50 {p50:6.3f} ms  p99 {p99:6.3f} ms, codec p50 {c50:6.3f} ms"
            )

    clips = [deepmimic.PREFIX + c for c in deepmimic.bundled_clips()]
    import tempfile

    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        trained = wb.train(clips, out, ModelConfig(), wb.TrainConfig(epochs=1), progress=False)
        print(
            f"training: one epoch on all {len(clips)} bundled clips (with mirroring, {trained.card['windows_per_epoch']} "
            f"of {trained.card['training_windows']} windows): {trained.card['wall_time_s']:.1f} s"
            f" ({time.perf_counter() - start:.1f} s with loading), {torch.get_num_threads()} thread"
        )


if __name__ == "__main__":
    main()
