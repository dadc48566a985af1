"""Session files: the timeline of a performance's controls, so that it can be replayed.

A `SessionRecorder` listens to an engine's steps and notes, at each step whose controls or recording
differ from the previous step's, the step number, the controls (`Controls.to_dict`) and the recording's
source. `replay` runs a fresh engine with the same model, recording, hop, notch, glide, alignment and seed, applying each
entry before its step: the same frames come out, bit for bit. The model is named by its folder's name and
the SHA-256 of its weights, never by a path of the computer that recorded it, so that a session file can
be sent along: `replay` finds the model by name beside the session file, in ``models/`` or as the shipped
one, and takes it only if its weights are the ones recorded.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..engine.engine import Engine, Frames
from ..errors import SessionError, WorkbenchError
from ..model.trained import DEFAULT_MODEL, Model, load_model, model_fingerprint
from ..motion.motion import load_motion

__all__ = ["SessionError", "SessionRecorder", "load_session", "replay", "session_model"]

FORMAT = "puppeteering-workbench session"


class SessionRecorder:
    """Records ``engine``'s control timeline from its first step (attach it before stepping; detach with
    `stop`). Replaying needs the engine's random walk to start where this one's did: from its seed."""

    def __init__(self, engine: Engine):
        self.engine = engine
        model = engine.model  # named once: a live recording writes the session again every second
        name = (
            "default"
            if model.path is not None and Path(model.path).resolve() == DEFAULT_MODEL.resolve()
            else Path(model.path or "model").name
        )
        self.model = {"name": name, "sha256": model_fingerprint(model)}
        self.timeline: list[dict] = []
        self.steps = 0
        self._last = (None, None)
        engine.add_step_listener(self.on_step)

    def on_step(self, frames: Frames, motion) -> None:
        if (frames.controls, motion.source) != self._last:
            self._last = (frames.controls, motion.source)
            self.timeline.append({"step": self.steps, "motion": motion.source, "controls": frames.controls.to_dict()})
        self.steps += 1

    def stop(self) -> None:
        self.engine.remove_step_listener(self.on_step)

    def to_dict(self) -> dict:
        return {
            "format": FORMAT,
            "version": 1,
            "model": self.model,
            "hop": self.engine.hop,
            "notch": self.engine.notch,
            "glide": self.engine.glide,
            "align": self.engine.align,
            "seed": self.engine.seed,
            "steps": self.steps,
            "timeline": self.timeline,
        }

    def save(self, path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=1) + "\n")


def load_session(path) -> dict:
    """Read and check a session file; `SessionError` names what is wrong."""
    try:
        session = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SessionError(f"{path}: not a readable session file ({exc})") from None
    if not isinstance(session, dict) or session.get("format") != FORMAT:
        raise SessionError(f"{path}: not a {FORMAT} file (field 'format')")
    for field, kind in (("model", (str, dict)), ("hop", int), ("seed", int), ("steps", int), ("timeline", list)):
        if not isinstance(session.get(field), kind):
            raise SessionError(f"{path}: field {field!r} missing or of the wrong kind")
    named = session["model"]  # {"name", "sha256"}; a file of before names it by its path
    if isinstance(named, dict) and not all(isinstance(named.get(k), str) and named.get(k) for k in ("name", "sha256")):
        raise SessionError(f"{path}: field 'model' must name the model and its weights' sha256, got {named!r}")
    for field in ("notch", "glide", "align"):  # files from before any of them: the paper's blend and passes alone
        pole = session.setdefault(field, None)
        if pole is not None and not (type(pole) in (int, float) and 0 <= pole < 1):
            raise SessionError(f"{path}: field {field!r} must be null or a number in [0, 1), got {pole!r}")
    if not session["timeline"] or session["timeline"][0].get("step") != 0:
        raise SessionError(f"{path}: the timeline must start at step 0")
    session["path"] = str(path)
    return session


def session_model(session: dict, model: Model | None = None) -> Model:
    """The model the session was recorded with: ``model`` if its weights are the recorded ones, else the one of
    that name beside the session file, in ``models/`` (here) or shipped; a `SessionError` says which it needs."""
    where, named = session.get("path", "session"), session["model"]
    if isinstance(named, str):  # a session file of before: the model's path
        return model or load_model(named)
    if model is not None:
        if model_fingerprint(model) != named["sha256"]:
            raise SessionError(
                f"{where}: recorded with the model {named['name']!r} (weights sha256 {named['sha256'][:12]}…); "
                f"the model given has other weights, and would not dance the same"
            )
        return model
    beside = Path(where).parent
    places = [DEFAULT_MODEL] if named["name"] == "default" else []
    places += [beside / named["name"], Path("models") / named["name"], beside / "models" / named["name"]]
    for place in places:
        if (place / "card.json").is_file():
            candidate = load_model(place)
            if model_fingerprint(candidate) == named["sha256"]:
                return candidate
    raise SessionError(
        f"{where}: recorded with the model {named['name']!r} (weights sha256 {named['sha256'][:12]}…), which is "
        f"neither beside the session file nor in models/ with those weights: give its folder (--model DIR)"
    )


def replay(session: dict, model: Model | None = None) -> tuple[Frames, Engine]:
    """Run the session's steps again with its model (`session_model`); returns all the frames it made,
    together, and the engine."""
    where = session.get("path", "session")
    model = session_model(session, model)
    entries = {e["step"]: e for e in session["timeline"]}
    first = session["timeline"][0]
    engine = Engine(
        model,
        load_motion(first["motion"]),
        hop=session["hop"],
        seed=session["seed"],
        notch=session.get("notch"),
        glide=session.get("glide"),
        align=session.get("align"),
    )
    steps = []
    for k in range(session["steps"]):
        entry = entries.get(k)
        if entry is not None:
            try:
                if entry["motion"] != engine.motion.source:
                    engine.set_motion(load_motion(entry["motion"]))
                engine.apply(entry["controls"])
            except (KeyError, TypeError) as exc:
                raise SessionError(f"{where}: timeline entry at step {k}: {exc!r}") from None
            except WorkbenchError as exc:
                raise SessionError(f"{where}: timeline entry at step {k}: {exc}") from None
        steps.append(engine.step())
    return Frames.join(steps), engine
