"""Session files: a performance's control timeline, recorded while it plays, replays bit for bit."""

import json

import numpy as np
import pytest

import workbench as wb
from workbench.core.performance.session import SessionError, SessionRecorder, load_session, replay


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("PUPPETEER_CACHE", str(tmp_path / "cache"))


def perform_with_changes(model):
    """Twenty steps with controls changed along the way, as a person at the panels would."""
    engine = wb.Engine(model, wb.load_motion("deepmimic:dance_a"), seed=7)
    recorder = SessionRecorder(engine)
    steps = []
    for k in range(40):
        if k == 3:
            engine.set_orientation("right_shoulder", euler=(0, 0, -120), enc=5, int=3)
        if k == 8:
            engine.set_reach("left_hand", (30, 40, -40), png=10, sca=0.7)
            engine.set_random_walk(0.05)
        if k == 15:
            engine.set_motion(wb.load_motion("deepmimic:dance_b"))
            engine.clear_orientation()
        if k == 22:
            engine.set_playhead(start=20, stop=90, increment=2)
        steps.append(engine.step())
    recorder.stop()
    return wb.Frames.join(steps), recorder


def test_a_recorded_session_replays_bit_identically(tmp_path):
    model = wb.load_model()
    original, recorder = perform_with_changes(model)
    recorder.save(tmp_path / "session.json")
    session = load_session(tmp_path / "session.json")
    assert session["steps"] == 40 and [e["step"] for e in session["timeline"]] == [0, 3, 8, 15, 22]
    again, _ = replay(session, model)
    assert np.array_equal(again.rotations, original.rotations) and np.array_equal(again.positions, original.positions)


def test_a_session_file_from_before_the_notch_glide_and_alignment_replays_with_the_papers_blend_and_passes(tmp_path):
    model = wb.load_model()
    _, recorder = perform_with_changes(model)
    session = recorder.to_dict()
    assert (session["notch"], session["glide"], session["align"]) == (wb.Engine.NOTCH, wb.Engine.GLIDE, None)
    del session["notch"], session["glide"], session["align"]  # as files were written before the engine had them
    (tmp_path / "old.json").write_text(json.dumps(session))
    again, engine = replay(load_session(tmp_path / "old.json"), model)
    assert engine.notch is None and engine.glide is None and engine.align is None
    blend_alone = wb.Engine(model, wb.load_motion("deepmimic:dance_a"), seed=7, notch=None).render(12)
    assert np.array_equal(again.rotations[:12], blend_alone.rotations)


def test_perform_replays_a_session_file(tmp_path, capsys):
    from workbench.cli import main

    original, recorder = perform_with_changes(wb.load_model())
    recorder.save(tmp_path / "session.json")
    assert main(["perform", "--session", str(tmp_path / "session.json"), "--out", str(tmp_path / "out")]) == 0
    replayed = wb.load_motion(tmp_path / "out" / "motion.bvh")
    assert replayed.n_frames == len(original)
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert metrics["frames"] == len(original) and metrics["session"].endswith("session.json")


@pytest.mark.parametrize(
    "content, field",
    [
        ("not json", "not a readable session file"),
        ('{"format": "something else"}', "field 'format'"),
        (
            '{"format": "puppeteering-workbench session", "model": "m", "hop": 4, "seed": 0, "steps": "x", "timeline": []}',
            "'steps'",
        ),
        (
            '{"format": "puppeteering-workbench session", "model": "m", "hop": 4, "seed": 0, "steps": 1, "timeline": [], "notch": 1.5}',
            "'notch'",
        ),
        (
            '{"format": "puppeteering-workbench session", "model": "m", "hop": 4, "seed": 0, "steps": 1, "timeline": [], "glide": "on"}',
            "'glide'",
        ),
        (
            '{"format": "puppeteering-workbench session", "model": "m", "hop": 4, "seed": 0, "steps": 1, "timeline": [], "align": 1}',
            "'align'",
        ),
    ],
)
def test_bad_session_files_are_refused_by_name(tmp_path, content, field):
    path = tmp_path / "bad.json"
    path.write_text(content)
    with pytest.raises(SessionError, match="bad.json") as info:
        load_session(path)
    assert field in str(info.value)


def test_a_bad_entry_names_its_step(tmp_path):
    _, recorder = perform_with_changes(wb.load_model())
    session = recorder.to_dict()
    session["timeline"][2]["controls"]["reaches"][0]["png"] = 10_000
    with pytest.raises(SessionError, match="step 8.*png"):
        replay(session)


def test_the_session_names_its_model_by_name_and_weights_never_by_a_path(tmp_path):
    """A session file sent to another computer: the shipped model is found as such, a trained one beside the
    file by its folder's name, and a model of other weights is refused by name."""
    import shutil

    from workbench.core.model.trained import DEFAULT_MODEL, model_fingerprint

    model = wb.load_model()
    _, recorder = perform_with_changes(model)
    recorder.save(tmp_path / "session.json")
    text = (tmp_path / "session.json").read_text()
    assert str(DEFAULT_MODEL) not in text and str(DEFAULT_MODEL.parent) not in text
    assert load_session(tmp_path / "session.json")["model"] == {"name": "default", "sha256": model_fingerprint(model)}
    replay(load_session(tmp_path / "session.json"))  # found without being given

    mine = tmp_path / "sent" / "my dancer"
    shutil.copytree(DEFAULT_MODEL, mine)
    engine = wb.Engine(wb.load_model(mine), wb.load_motion("deepmimic:dance_a"))
    recorder = SessionRecorder(engine)
    engine.render(8)
    recorder.save(tmp_path / "sent" / "take.json")
    session = load_session(tmp_path / "sent" / "take.json")
    assert session["model"]["name"] == "my dancer"
    assert replay(session)[1].model.path == mine  # beside the session file

    other = wb.load_model()
    other.weights[next(iter(other.weights))] = other.weights[next(iter(other.weights))] + 1e-3
    with pytest.raises(SessionError, match="recorded with the model 'my dancer'.*other weights"):
        replay(session, other)
    shutil.rmtree(mine)
    with pytest.raises(SessionError, match="'my dancer'.*neither beside the session file nor in models/.*--model DIR"):
        replay(session)
