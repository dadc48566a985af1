"""A line on the page that says what went wrong while the dancer goes on, and how to undo it."""

from __future__ import annotations

import html

from .common import KernelThread, Line

__all__ = ["ProblemLine"]


class ProblemLine(Line):
    """Shows the engine's problems still going on (seen within ``recent`` s), refreshed on the kernel's
    thread twice a second; empty while all is well. The engine logs each problem once."""

    def __init__(self, engine, recent: float = 2.0, **kwargs):
        super().__init__(**kwargs)
        self.engine, self.recent = engine, recent
        self.add_class("workbench-problems")
        self._repeat = KernelThread().every(0.5, self.refresh)

    def refresh(self) -> None:
        problems = self.engine.problems.recent(self.recent)
        text = "".join(
            f"<div style='color:#b00020'>⚠ {html.escape(p.where)} failed ({p.count}×): {html.escape(p.message)}. "
            "The dancer goes on; undo the last change you made (or press a panel's reset) to clear this.</div>"
            for p in problems
        )
        if text != self.value:
            self.value = text

    def close(self):
        self._repeat.cancel()
        super().close()
