"""The house: the core's rooms import one way, down (a module imports from its own room or from rooms below
it, and the core nothing of the widgets or the devices: docs/design.md, "Each module's one job"), no class
is longer than 250 lines and no function than 80, and the whole tree passes ruff."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import workbench

CORE = Path(workbench.__file__).parent / "core"
# the rooms from the bottom up; the engine and the instrument stand side by side
LAYERS = {"top": 0, "motion": 1, "model": 2, "engine": 3, "instrument": 3, "performance": 4, "training": 5}


def room_of(parts: list[str]) -> str:
    """The room of a module given as its parts under ``workbench.core``."""
    return parts[0] if len(parts) > 1 and parts[0] in LAYERS else "top"


def imported(path: Path) -> list[tuple[int, list[str]]]:
    """(line, parts under workbench) of every import of the package in one file of the core."""
    package = ["core"] + list(path.relative_to(CORE).parent.parts)
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                parts = base + (node.module.split(".") if node.module else [])
            elif node.module and node.module.startswith("workbench."):
                parts = node.module.split(".")[1:]
            else:
                continue
            names = [alias.name for alias in node.names]
            # `from . import bvh` names modules; `from .x import y` names what a module holds
            found += [(node.lineno, parts + [n]) for n in names] if not node.module else [(node.lineno, parts)]
        elif isinstance(node, ast.Import):
            found += [(node.lineno, a.name.split(".")[1:]) for a in node.names if a.name.startswith("workbench.")]
    return found


def core_files():
    return sorted(p for p in CORE.rglob("*.py"))


@pytest.mark.parametrize("path", core_files(), ids=lambda p: str(p.relative_to(CORE)))
def test_core_imports_point_down(path):
    own = room_of(list(path.relative_to(CORE).with_suffix("").parts))
    for line, parts in imported(path):
        where = f"{path.relative_to(CORE.parent)}:{line} imports workbench.{'.'.join(parts)}"
        assert parts[0] == "core", f"{where}: the core imports nothing outside it (no widgets, no devices)"
        if path.name == "__init__.py" and path.parent == CORE:
            continue  # the core's own front door re-exports every room
        other = room_of(parts[1:])
        if other == own:
            continue
        assert LAYERS[other] < LAYERS[own], f"{where}: the {own} room may import only rooms below it, not {other}"


def test_the_check_sees_an_upward_import(tmp_path, monkeypatch):
    """A motion module that imported the engine would fail the check above."""
    room = tmp_path / "core" / "motion"
    room.mkdir(parents=True)
    (room / "bad.py").write_text("from ..engine.engine import Engine\nfrom ..quat import quat_mul\n")
    monkeypatch.setattr(f"{__name__}.CORE", tmp_path / "core")
    with pytest.raises(AssertionError, match="motion room may import only rooms below it, not engine"):
        test_core_imports_point_down(room / "bad.py")


def test_every_room_says_what_it_holds():
    for room in LAYERS:
        if room != "top":
            init = CORE / room / "__init__.py"
            doc = ast.get_docstring(ast.parse(init.read_text()))
            assert doc and len(doc.split()) > 10, f"{init}: a docstring that says what the room holds"


CLASS_LINES, FUNCTION_LINES = 250, 80


@pytest.mark.parametrize("path", sorted(CORE.parent.rglob("*.py")), ids=lambda p: str(p.relative_to(CORE.parent)))
def test_no_class_over_250_lines_and_no_function_over_80(path):
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        lines = getattr(node, "end_lineno", 0) - getattr(node, "lineno", 0) + 1
        if isinstance(node, ast.ClassDef):
            assert lines <= CLASS_LINES, f"{path}:{node.lineno}: class {node.name} is {lines} lines"
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            assert lines <= FUNCTION_LINES, f"{path}:{node.lineno}: {node.name} is {lines} lines"


def test_the_tree_passes_ruff():
    """`ruff check` and `ruff format --check` with pyproject.toml's settings: the same lint and layout everywhere."""
    root = CORE.parents[1]
    if not (root / "pyproject.toml").is_file():
        pytest.skip("an installed workbench, not the source tree")
    for command in (["check", "--no-cache", "."], ["format", "--check", "--no-cache", "."]):
        done = subprocess.run([sys.executable, "-m", "ruff", *command], cwd=root, capture_output=True, text=True)
        assert done.returncode == 0, f"ruff {' '.join(command)}:\n{done.stdout}{done.stderr}"
