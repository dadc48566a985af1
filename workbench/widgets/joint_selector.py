"""Choose a joint by a common name (``right_hand``) or by the skeleton's own name (``RightHand``)."""

from __future__ import annotations

import ipywidgets as widgets

__all__ = ["JointSelector", "joint_options"]


def joint_options(skeleton, joints_only: bool = False) -> list[tuple[str, str]]:
    """(label, name) for each point once: the common names the skeleton maps first, in plain words with
    the skeleton's own name beside them where it differs ("right hand (RightWrist)"), then the rest."""
    own = skeleton.joint_names if joints_only else skeleton.names
    common = {mine: name for name, mine in skeleton.aliases.items() if mine in own}
    options = [(name.replace("_", " ") + ("" if mine == name else f" ({mine})"), name) for mine, name in common.items()]
    return options + [(mine, mine) for mine in own if mine not in common]


class JointSelector(widgets.Dropdown):
    """A dropdown of the skeleton's points, each once: the common names it maps first, then its own names.

    ``joints_only`` leaves out fixed sites (orientation control needs a rotating joint).
    """

    def __init__(
        self,
        skeleton,
        value: str | None = None,
        joints_only: bool = False,
        description: str = "joint",
        tooltip: str = "Which joint of the dancer this control takes hold of.",
        **kwargs,
    ):
        options = joint_options(skeleton, joints_only)
        values = [v for _, v in options]
        super().__init__(
            options=options, value=value if value in values else values[0], description=description, tooltip=tooltip, **kwargs
        )
        self.skeleton = skeleton

    def pick(self, point: int) -> None:
        """Show the point ``point`` (set elsewhere, perhaps under another of its names)."""
        for _, value in self.options:
            if self.skeleton.index(value) == point:
                if self.value != value:
                    self.value = value
                return
