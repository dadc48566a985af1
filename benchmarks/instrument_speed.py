"""Real-time factor of the full coupled modal bank with excitation, one thread, against a plain NumPy
per-sample reference in the same run.

    python benchmarks/instrument_speed.py [--seconds S]

Real-time factor = seconds of audio rendered per second of wall time (48 kHz stereo, 100 filters,
coupling on): the bank alone with every filter fed noise, against the NumPy reference; then the whole
instrument (exciter + bank) played by the dance_b recording, for each excitation kind. Goal: >= 10x.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import workbench as wb
from workbench.core.instrument import BankConfig, ModalBank, play, reference_render
from workbench.core.instrument.excitation import KINDS, ExciterConfig


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=5.0)
    args = parser.parse_args()
    bank = ModalBank(BankConfig())
    fs, block = bank.config.sample_rate, 512
    rng = np.random.default_rng(0)
    x = rng.normal(size=(int(args.seconds * fs), bank.n_filters)) * 0.05
    bank.render(x[:block])  # compile (or load numba's cache) outside the timing
    bank.reset()
    start = time.perf_counter()
    for k in range(0, len(x), block):
        bank.render(x[k : k + block])
    kernel_s = time.perf_counter() - start
    ref_samples = fs // 2
    start = time.perf_counter()
    reference_render(bank, x[:ref_samples])
    ref_s = time.perf_counter() - start
    rtf, ref_rtf = args.seconds / kernel_s, (ref_samples / fs) / ref_s
    print(f"{bank.n_filters} coupled filters at {fs} Hz, blocks of {block}, one thread")
    print(f"numba kernel:          real-time factor {rtf:6.1f}x ({args.seconds:g} s of audio in {kernel_s:.2f} s)")
    print(f"NumPy per-sample ref.: real-time factor {ref_rtf:6.1f}x ({ref_samples / fs:g} s of audio in {ref_s:.2f} s)")
    print(f"ratio: {rtf / ref_rtf:.1f}x (goal: kernel >= 10x real time)")
    motion = wb.load_motion("deepmimic:dance_b")
    positions = np.concatenate([motion.positions()] * 2)  # 5 s
    for kind in KINDS:
        _, stats = play(positions, motion.skeleton, excitation=ExciterConfig(kind=kind))
        print(
            f"instrument played by dance_b, {kind:7s}: real-time factor {stats['audio_rtf']:6.1f}x "
            f"({stats['excitations']} strikes on {stats['filters_excited']} filters, peak {stats['peak']:.2f})"
        )


if __name__ == "__main__":
    main()
