"""docs/design.md's worked example stays true: the look-at control it walks through is in the three files
it names, block for block, and it does what the example says (the head faces the point; its record
replays; a bad target is refused by name)."""

import re
from pathlib import Path

import numpy as np
import pytest

import workbench as wb
from workbench.core.fk import forward_kinematics_with_rotations
from workbench.core.quat import quat_rotate

ROOT = Path(__file__).parents[1]
DESIGN = ROOT / "docs" / "design.md"


def example_blocks() -> list[tuple[str, str]]:
    """``(file, code)`` of every code block in the worked example's section."""
    text = DESIGN.read_text()
    section = text[text.index("### A worked example: a look-at control") :]
    section = section[: section.find("\n## ")] if "\n## " in section else section
    return re.findall(r"```python (\S+)\n(.*?)```", section, re.S)


def test_the_example_is_the_code_and_touches_three_files():
    blocks = example_blocks()
    assert len(blocks) >= 6
    files = {name for name, _ in blocks}
    assert len(files) <= 3, files
    for name, code in blocks:
        source = lines_of((ROOT / "workbench" / name).read_text())
        block = lines_of(code)
        found = any(source[i : i + len(block)] == block for i in range(len(source) - len(block) + 1))
        assert found, f"docs/design.md's block for {name} is no longer in it:\n{code}"


def lines_of(code: str) -> list[str]:
    """The code's lines, each stripped, blank ones left out: a block matches its file whatever its indent
    in the page (a method shown on its own, a formatter's blank lines)."""
    return [line.strip() for line in code.splitlines() if line.strip()]


def facing_error_deg(frames, skeleton, look_at) -> np.ndarray:
    """Per frame, the angle between where the look-at's joint faces and the way to its target."""
    positions, world = forward_kinematics_with_rotations(frames.rotations, skeleton.offsets, skeleton.parents)
    facing = quat_rotate(world[:, look_at.joint], look_at.forward)
    wanted = look_at.target - positions[:, look_at.joint]
    cos = (facing * wanted).sum(-1) / (np.linalg.norm(facing, axis=-1) * np.linalg.norm(wanted, axis=-1))
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def test_the_head_faces_the_point_and_the_body_dances_on(model, dance_a):
    plain = wb.Engine(model, dance_a, cache=False)
    looking = wb.Engine(model, dance_a, cache=False)
    looking.set_look_at((150, 60, 100))
    look_at = looking.controls.look_at
    assert look_at.name == "neck" and np.isclose(np.linalg.norm(look_at.forward), 1.0)
    free, held = plain.render(200), looking.render(200)
    assert np.median(facing_error_deg(free, dance_a.skeleton, look_at)) > 30
    assert np.median(facing_error_deg(held, dance_a.skeleton, look_at)) < 1.0
    others = [j for j in range(dance_a.skeleton.n_joints) if j != look_at.joint]
    assert np.allclose(held.rotations[:, others], free.rotations[:, others]), "only the look-at's joint is turned"
    looking.clear_look_at()
    assert looking.controls.look_at is None


def test_a_look_at_replays_from_its_record_and_an_old_record_has_none(model, dance_a):
    engine = wb.Engine(model, dance_a, cache=False)
    engine.set_look_at((-40, 170, 80), joint="neck")
    record = engine.controls.to_dict()
    assert record["look_at"] == {"joint": "neck", "target": [-40.0, 170.0, 80.0]}
    again = wb.Engine(model, dance_a, cache=False)
    again.apply(record)
    assert again.controls.look_at.name == "neck" and np.array_equal(again.controls.look_at.target, (-40, 170, 80))
    del record["look_at"]
    again.apply(record)
    assert again.controls.look_at is None


@pytest.mark.parametrize(
    "target, joint, message",
    [
        ((1, 2), "neck", r"look-at target \(x, y, z\) cm must be 3 finite numbers, got \(1, 2\)"),
        ((0, float("nan"), 0), "neck", "look-at target"),
        ((0, 100, 50), "tail", "no joint 'tail' in this skeleton"),
    ],
)
def test_a_bad_look_at_is_refused_by_name_and_the_controls_stay(model, dance_a, target, joint, message):
    engine = wb.Engine(model, dance_a, cache=False)
    engine.set_look_at((0, 150, 100))
    before = engine.controls
    with pytest.raises(wb.ControlError, match=message):
        engine.set_look_at(target, joint=joint)
    assert engine.controls is before
