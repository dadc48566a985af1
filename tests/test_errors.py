"""One error family: every class in workbench/core/errors.py, a specific one for each kind of failure."""

import importlib
import pkgutil
import re
from pathlib import Path

import workbench
from workbench.core import errors


def every_module():
    for info in pkgutil.walk_packages(workbench.__path__, "workbench."):
        yield importlib.import_module(info.name)


def subclasses(cls):
    for sub in cls.__subclasses__():
        yield sub
        yield from subclasses(sub)


def test_every_error_class_of_the_family_is_in_errors_py():
    list(every_module())  # import all, so that a class defined anywhere is seen
    outside = sorted(f"{c.__module__}.{c.__name__}" for c in subclasses(errors.WorkbenchError) if c.__module__ != errors.__name__)
    assert outside == []


def test_no_module_raises_the_bare_base_class():
    raised = [
        f"{path.relative_to(Path(workbench.__file__).parent)}:{n}"
        for path in Path(workbench.__file__).parent.rglob("*.py")
        for n, line in enumerate(path.read_text().splitlines(), 1)
        if re.search(r"raise WorkbenchError\b", line)
    ]
    assert raised == []


def test_each_class_says_what_it_is_for():
    for cls in subclasses(errors.WorkbenchError):
        assert cls.__doc__ and len(cls.__doc__.split()) >= 5, cls
