"""A line on the page that says what went wrong while the dancer goes on, and how to undo it."""

from __future__ import annotations

import html

from .common import RED, KernelThread, Line

__all__ = ["ProblemLine"]


class ProblemLine(Line):
    """Shows the engine's problems still going on (seen within ``recent`` s), refreshed on the kernel's
    thread twice a second, and what the panels' status lines say was refused (`follow`), until they
    clear; empty while all is well. The engine logs each problem once."""

    def __init__(self, engine, recent: float = 2.0, **kwargs):
        super().__init__(**kwargs)
        self.engine, self.recent = engine, recent
        self._followed: list[tuple[str, object]] = []
        self.add_class("workbench-problems")
        self._repeat = KernelThread().every(0.5, self.refresh)

    def follow(self, panels) -> None:
        """Repeat the refusals of ``panels``' status lines (``(title, statuses)`` pairs, `common.statuses_in`)."""
        self._unfollow()
        self._followed = [(title, status) for title, statuses in panels for status in statuses]
        for _, status in self._followed:
            status.observe(self._on_status, "problem")
        self.refresh()

    def _on_status(self, change) -> None:
        self.refresh()

    def refresh(self) -> None:
        problems = self.engine.problems.recent(self.recent)
        text = "".join(
            f"<div style='color:{RED}'>⚠ {html.escape(p.where)} failed ({p.count}×): {html.escape(p.message)}. "
            "The dancer goes on; undo the last change you made (or press a panel's reset) to clear this.</div>"
            for p in problems
        ) + "".join(
            f"<div style='color:{RED}'>⚠ {html.escape(title)}: {html.escape(status.problem)}</div>"
            for title, status in self._followed
            if status.problem
        )
        if text != self.value:
            self.value = text

    def _unfollow(self) -> None:
        for _, status in self._followed:
            status.unobserve(self._on_status, "problem")
        self._followed = []

    def close(self):
        self._repeat.cancel()
        self._unfollow()
        super().close()
