"""The paper's experiments as benchmarks/paper_experiments.py runs them, and the measures they are made of."""

import re
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.io import wavfile

from workbench.core.performance.perform import Orient, ReachTarget, nearest_pose_cm, perform, range_violations
from workbench.core.training import TrainConfig, split_by_time

sys.path.insert(0, str(Path(__file__).parents[1] / "benchmarks"))
import paper_experiments  # noqa: E402

pytestmark = [pytest.mark.slow]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("docs")
    (out / "results.md").write_text("# old experiments\n\n# Stage-proof: soak and fuzzing, measured\n\nkept as it was\n")
    with pytest.MonkeyPatch.context() as patch:  # the index cache in a scratch folder, not the user's
        patch.setenv("PUPPETEER_CACHE", str(tmp_path_factory.mktemp("cache")))
        results = paper_experiments.main(["--tiny", "--out", str(out)])
    return results, out


def test_a_table_entry_is_the_runs_it_says(tiny, model, dance_a, dance_b):
    """Figure 2's cell enc 2 int 1, computed here directly from the performances on both clips' trained parts."""
    results, out = tiny
    direct = []
    for motion in (dance_a, dance_b):
        trained = split_by_time(motion, model.config.seq_len, TrainConfig().val_fraction)[0]
        assert trained[1] < motion.n_frames  # the held-out end is not played
        direct.append(perform(model, motion, 1.0, trained, Orient("right_shoulder", (0.0, 0.0, -120.0), 2, 1))[1])
    error = np.mean([m["orientation_error_deg"] for m in direct])
    body = np.mean([m["body_deviation_cm"] for m in direct])
    cell = results["fig2"]["cells"][(2, 1)]
    assert cell["orientation_error_deg"] == pytest.approx(error, abs=1e-9)
    assert cell["body_deviation_cm"] == pytest.approx(body, abs=1e-9)
    text = (out / "results.md").read_text()
    section = text[text.index("Orientation error of the right shoulder") :]
    row = re.search(r"^\| 2 \| ([^|]+) \| ([^|]+) \|", section, re.M)
    assert float(row.group(2)) == pytest.approx(error, abs=0.051)


def test_int_0_is_the_stream_without_control_in_every_row(tiny):
    cells = tiny[0]["fig2"]["cells"]
    for (enc, k), cell in cells.items():
        if k == 0:
            assert cell["deviation_cm"] == 0.0 and cell["orientation_error_deg"] == cell["baseline_orientation_error_deg"], enc
        if k == enc:
            assert cell["orientation_error_deg"] < 1e-6, enc


def test_the_page_has_every_figure_each_finding_a_verdict_and_the_kept_part(tiny):
    results, out = tiny
    text = (out / "results.md").read_text()
    assert text.endswith("# Stage-proof: soak and fuzzing, measured\n\nkept as it was\n") and "# old experiments" not in text
    for figure in (
        "enc_int.png",
        "euler_sweep.png",
        "png_sca.png",
        "targets_forward.png",
        "targets_sideways.png",
        "instrument_study.png",
    ):
        assert (out / "figures" / figure).stat().st_size > 5_000, figure
        assert f"figures/{figure}" in text
    rate, audio = wavfile.read(out / "figures" / "instrument_study.wav")
    assert rate == 24_000 and audio.shape[1] == 2 and np.abs(audio).max() > 100  # it sounds
    findings = text[text.index("## The paper's findings") : text.index("## The instrument study")]
    verdicts = re.findall(r"^\d+\. \*.+?\* \*\*(confirmed|partly|not confirmed)\*\*: ", findings, re.M)
    assert len(verdicts) == 7, findings
    for reading in ("x forward", "x sideways"):
        assert f"### Figure 4, {reading}" in text and f"### Figure 5, {reading}" in text


def test_the_instrument_study_counts_strikes_by_joint(tiny):
    study = tiny[0]["study"]
    for label in ("short", "long", "no control"):
        s = study[label]
        assert s["strikes"] == len(s["events"]) > 0 and 0 < s["distinct"] <= 100
        assert {e.joint for e in s["events"]} <= {"right_hand", "left_hand", "right_foot", "left_foot"}
        assert 0.0 <= s["hand_at_target"] <= 1.0 and -1.0 <= s["periodicity"] <= 1.0
    assert study["short"]["range"][1] - study["short"]["range"][0] < study["long"]["range"][1] - study["long"]["range"][0]


def test_the_simulated_sensor_sweeps_the_front_of_the_cylinder():
    from workbench.core.instrument.sensor_mapping import SensorMapping

    mapping = SensorMapping()
    aims = [mapping.aim(q) for q in paper_experiments.sensor_path(400)]
    azimuths = np.array([(a.azimuth + 180) % 360 - 180 for a in aims])
    elevations = np.array([a.elevation for a in aims])
    assert azimuths.max() == pytest.approx(90, abs=1) and azimuths.min() == pytest.approx(-90, abs=1)
    assert elevations.max() == pytest.approx(35, abs=1) and elevations.min() == pytest.approx(-35, abs=1)
    assert len({a.filter for a in aims}) > 10


def test_the_recording_is_its_own_nearest_pose_and_within_its_range(dance_b):
    assert nearest_pose_cm(dance_b.positions(), dance_b) == pytest.approx(0.0, abs=1e-9)
    assert range_violations(dance_b.rotations, dance_b) == 0.0
    lifted = dance_b.positions() + np.array([0.0, 30.0, 0.0])  # every point 30 cm higher: 30 cm from its own frame
    assert 20.0 < nearest_pose_cm(lifted, dance_b) <= 30.0
    assert nearest_pose_cm(lifted + np.array([0.0, 1000.0, 0.0]), dance_b) == pytest.approx(1030.0, rel=0.01)


def test_the_measures_split_the_controlled_limb_from_the_body(model, dance_b):
    _, m = perform(model, dance_b, 2.0, orient=Orient("right_shoulder", (0, 0, -120), 5, 5))
    assert m["limb_deviation_cm"] > 2 * m["body_deviation_cm"] > 0
    assert m["plain_mocap_deviation_cm"] > 0 and m["mocap_limb_deviation_cm"] > m["plain_mocap_limb_deviation_cm"]
    _, plain = perform(model, dance_b, 2.0)
    assert plain["deviation_cm"] == 0.0 and plain["plain_mocap_deviation_cm"] == plain["mocap_deviation_cm"] < 15


def test_two_reaching_joints_are_measured_each(model, dance_b):
    reaches = (ReachTarget("right_hand", (30, 40, 40)), ReachTarget("left_hand", (30, 40, -40)))
    _, m = perform(model, dance_b, 1.0, reach=reaches)
    assert set(m["target_distance_cm_by_joint"]) == {"right_hand", "left_hand"}
    assert m["target_distance_cm"] == pytest.approx(np.mean(list(m["target_distance_cm_by_joint"].values())))


def test_a_limb_is_the_same_whichever_of_its_joints_is_held(dance_a):
    skeleton = dance_a.skeleton
    names = lambda joint: [skeleton.names[i] for i in skeleton.limb(skeleton.index(joint))]  # noqa: E731
    assert names("right_hand") == names("right_shoulder") == ["right_shoulder", "right_elbow", "right_wrist"]
    assert names("left_foot")[0] == "left_hip" and len(names("root")) == len(skeleton.names)
