"""Choose a joint by a common name (``right_hand``) or by the skeleton's own name (``RightHand``)."""

from __future__ import annotations

import ipywidgets as widgets

__all__ = ["JointSelector"]


class JointSelector(widgets.Dropdown):
    """A dropdown of the skeleton's points: the common names it maps first, then its own names.

    ``joints_only`` leaves out fixed sites (orientation control needs a rotating joint).
    """

    def __init__(self, skeleton, value: str | None = None, joints_only: bool = False, description: str = "joint", **kwargs):
        own = skeleton.joint_names if joints_only else skeleton.names
        common = [(f"{name} ({mine})", name) for name, mine in skeleton.aliases.items() if mine in own]
        options = common + [(name, name) for name in own]
        values = [v for _, v in options]
        super().__init__(options=options, value=value if value in values else values[0], description=description, **kwargs)
