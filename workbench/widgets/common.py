"""What the widget components share: where the bundled front ends are, and how a control reports a
value the engine refused (in the panel, not as a traceback in the kernel's log)."""

from __future__ import annotations

import html
from pathlib import Path

import ipywidgets as widgets

from ..core.errors import WorkbenchError

#: the front ends bundled from js/ by the package's build hook (npm run build)
STATIC = Path(__file__).parent / "static"


class Status(widgets.HTML):
    """A line under a control: empty while all is well, the engine's message when a value was refused."""

    def run(self, action, *args, **kwargs) -> bool:
        """Call ``action``; show a refusal instead of raising. Returns whether it was applied."""
        try:
            action(*args, **kwargs)
        except WorkbenchError as exc:
            self.value = f"<span style='color:#b00020'>{html.escape(str(exc))}</span>"
            return False
        self.value = ""
        return True
