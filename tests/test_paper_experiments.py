"""The paper's experiments as benchmarks/paper_experiments.py runs them, and the measures they are made of."""

import json
import re
import sys
from pathlib import Path

import nbformat
import numpy as np
import pytest
from scipy.io import wavfile

from workbench.core.performance.perform import PAPER_ALONE, Orient, ReachTarget, nearest_pose_cm, perform, range_violations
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
    """Figure 2's cell enc 2 int 1, computed here directly from the performances on both clips' trained parts
    with the paper's method alone: the first figure of its cell on the page."""
    results, out = tiny
    direct = []
    for motion in (dance_a, dance_b):
        trained = split_by_time(motion, model.config.seq_len, TrainConfig().val_fraction)[0]
        assert trained[1] < motion.n_frames  # the held-out end is not played
        orient = Orient("right_shoulder", (0.0, 0.0, -120.0), 2, 1)
        direct.append(perform(model, motion, 1.0, trained, orient, additions=PAPER_ALONE)[1])
    error = np.mean([m["orientation_error_deg"] for m in direct])
    body = np.mean([m["body_deviation_cm"] for m in direct])
    cell = results["paper"]["fig2"]["cells"][(2, 1)]
    assert cell["orientation_error_deg"] == pytest.approx(error, abs=1e-9)
    assert cell["body_deviation_cm"] == pytest.approx(body, abs=1e-9)
    text = (out / "results.md").read_text()
    section = text[text.index("Orientation error of the right shoulder") :]
    row = re.search(r"^\| 2 \| ([^|]+) \| ([\d.]+) \(([\d.]+)\) \|", section, re.M)
    assert float(row.group(2)) == pytest.approx(error, abs=0.051)
    defaults = results["defaults"]["fig2"]["cells"][(2, 1)]["orientation_error_deg"]
    assert float(row.group(3)) == pytest.approx(defaults, abs=0.051)


def test_the_paper_mode_has_all_three_additions_off_and_plays_another_stream(tiny, model, dance_a):
    import workbench as wb

    paper = wb.Engine(model, dance_a, **paper_experiments.MODES["paper"])
    assert paper.notch is None and paper.glide is None and paper.align is None
    defaults = wb.Engine(model, dance_a, **paper_experiments.MODES["defaults"])
    assert defaults.notch == wb.Engine.NOTCH and defaults.glide == wb.Engine.GLIDE
    results = tiny[0]
    assert results["paper"]["runs"].additions == PAPER_ALONE
    for key in ((2, 2), (5, 5)):
        p, d = results["paper"]["fig2"]["cells"][key], results["defaults"]["fig2"]["cells"][key]
        assert abs(p["body_deviation_cm"] - d["body_deviation_cm"]) > 0.1, key


def test_int_0_is_the_stream_without_control_in_every_row(tiny):
    for mode in ("paper", "defaults"):
        for (enc, k), cell in tiny[0][mode]["fig2"]["cells"].items():
            if k == 0:
                assert cell["deviation_cm"] == 0.0 and cell["orientation_error_deg"] == cell["baseline_orientation_error_deg"], (
                    enc
                )
            if k == enc:
                assert cell["orientation_error_deg"] < 1e-6, enc


def test_each_figure_has_the_panels_of_the_papers_caption(tiny):
    """The captions as the paper prints them, against the panels drawn (the original mocap first)."""
    papers = {
        "enc_int.png": "original mocap, enc 1 int 1, enc 5 int 0, enc 5 int 3, enc 5 int 5, enc 10 int 6, enc 10 int 10",
        "euler_sweep.png": "original mocap, 180.0°, 120.0°, 60.0°, 0.0°, -60.0°, -120.0°",
        "png_sca.png": "original mocap, png 20 sca 0.5, png 2 sca 0.5, png 20 sca 1.0, png 2 sca 1.0, png 20 sca -1.0, png 2 sca -1.0",
        "targets_forward.png": "original mocap, x60.0 y120.0, x60.0 y0.0, x60.0 y-120.0, x-60.0 y120.0, x-60.0 y0.0, x-60.0 y-120.0",
    }
    papers["targets_sideways.png"] = papers["targets_forward.png"]
    drawn = tiny[0]["paper"]["panels"]
    assert set(drawn) == set(papers)
    for name, caption in papers.items():
        assert drawn[name] == caption.split(", "), name


def test_finding_5_is_judged_at_sca_1_by_the_rule_from_the_table(tiny):
    """Realistic within 1.5x the stream without control, at sca = +1 and -1 exactly, png 2 and 20: the
    verdict on the page follows from the realism table's own figures."""
    results, out = tiny
    text = (out / "results.md").read_text()
    section = text[text.index("### Figure 4, x forward") :]
    section = section[section.index("Realism:") :]
    section = section[: section.index("###")]
    rows = [line for line in section.splitlines() if line.startswith("|")]
    scas = [float(c) for c in rows[0].strip("|").split("|")[1:]]
    table = {}
    for line in rows[2:]:
        cells = [c.strip() for c in line.strip("|").split("|")]
        table.update({(int(cells[0]), s): float(c.split(" / ")[0]) for s, c in zip(scas, cells[1:])})
    for mode in ("paper", "defaults"):
        fig4 = results[mode]["fig4"]["x forward"]
        limit = 1.5 * fig4[(20, 0.0)]["plain_nearest_pose_cm"]
        if mode == "paper":
            for key, v in table.items():
                assert v == pytest.approx(fig4[key]["nearest_pose_cm"], abs=0.051), key
        holds = [fig4[(p, s)]["nearest_pose_cm"] <= limit for p in (2, 20) for s in (-1.0, 1.0)]
        expected = "confirmed" if all(holds) else "partly" if any(holds) else "not confirmed"
        five = next(f for f in paper_experiments.findings(results[mode]) if f[0] == "5")
        assert five[2] == expected, (mode, holds)
    line = next(line for line in text.splitlines() if line.startswith("- **5.**"))
    assert f"The paper's method alone: **{paper_experiments.findings(results['paper'])[5][2]}**" in line


def test_the_page_has_every_figure_each_finding_both_verdicts_and_the_kept_part(tiny):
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
    assert "figures/instrument_stills.png" in text  # figure 6, from the view (benchmarks/view_figures.py)
    rate, audio = wavfile.read(out / "figures" / "instrument_study.wav")
    assert rate == 24_000 and audio.shape[1] == 2 and np.abs(audio).max() > 100  # it sounds
    words = r"(confirmed|partly|not confirmed)"
    found = re.findall(
        rf"^- \*\*(\w+)\.\*\* \*.+?\* The paper's method alone: \*\*{words}\*\*; the workbench's defaults: \*\*{words}\*\*\.$",
        text,
        re.M,
    )
    assert [n for n, _, _ in found] == ["1", "2", "3", "4", "4b", "5", "6", "7", "i", "ii"], found
    kept = json.loads((out / "results.json").read_text())["findings"]
    assert [(f["verdict"], g["verdict"]) for f, g in zip(kept["paper"], kept["defaults"])] == [(p, d) for _, p, d in found]
    for reading in ("x forward", "x sideways"):
        assert f"### Figure 4, {reading}" in text and f"### Figure 5, {reading}" in text


def test_notebook_07_says_the_verdicts_the_script_wrote(tiny, capsys):
    """Its summary cell reads results.json: run on the tiny run's, it prints that run's verdicts; and the
    repository's results.json holds the verdicts its results.md states."""
    results, out = tiny
    nb = nbformat.read(Path(__file__).parents[1] / "notebooks" / "07_paper_experiments.ipynb", as_version=4)
    summary = next(c.source for c in nb.cells if c.cell_type == "code" and "results.json" in c.source)
    exec(summary, {"docs": out})
    printed = capsys.readouterr().out
    kept = json.loads((out / "results.json").read_text())["findings"]
    for paper, defaults in zip(kept["paper"], kept["defaults"]):
        assert f"the paper's method alone: {paper['verdict']}; the workbench's defaults: {defaults['verdict']}" in printed
    assert len(kept["paper"]) == 10 and printed.count("the paper's method alone:") == 10
    docs = Path(__file__).parents[1] / "docs"
    shipped = json.loads((docs / "results.json").read_text())["findings"]
    page = (docs / "results.md").read_text()
    for paper, defaults in zip(shipped["paper"], shipped["defaults"]):
        assert (
            f"- **{paper['finding']}.** *{paper['sentence']}* The paper's method alone: **{paper['verdict']}**; "
            f"the workbench's defaults: **{defaults['verdict']}**." in page
        )


def test_the_instrument_study_counts_strikes_by_joint(tiny):
    study = tiny[0]["paper"]["study"]
    for label in ("short", "long", "no control"):
        s = study[label]
        assert s["strikes"] == len(s["events"]) > 0 and 0 < s["distinct"] <= 100
        assert {e.joint for e in s["events"]} <= {"right_hand", "left_hand", "right_foot", "left_foot"}
        assert 0.0 <= s["hand_at_target"] <= 1.0 and -1.0 <= s["periodicity"] <= 1.0
    assert study["short"]["range"][1] - study["short"]["range"][0] < study["long"]["range"][1] - study["long"]["range"][0]


def test_recurring_patterns_count_the_struck_filters_sequences_that_come_again():
    assert paper_experiments.recurring_ngrams([1, 2, 3, 1, 2, 3]) == pytest.approx(2 / 4)  # 123 twice of 123 231 312 123
    assert paper_experiments.recurring_ngrams([1, 1, 2, 2, 3, 3, 1, 2, 3]) == pytest.approx(
        2 / 4
    )  # a filter struck again at once is one note
    assert paper_experiments.recurring_ngrams([1, 2, 3, 4, 5]) == 0.0 and paper_experiments.recurring_ngrams([7]) == 0.0


def test_easy_targets_lie_10_to_20_cm_from_a_recorded_hand(tiny):
    runs = tiny[0]["paper"]["runs"]
    from scipy.spatial import cKDTree

    tree = cKDTree(runs.hands())
    targets = paper_experiments.easy_targets(runs, 20)
    assert all(10.0 <= tree.query(t)[0] <= 20.0 for t in targets) and len(set(targets)) == 20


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
