"""Recorded meshcat commands (no server needed) and the viewer's exception.

A scene is drawn into a :class:`RecordingWindow`, which keeps each command as a
:class:`SceneCommand` (msgpack bytes, exactly what a meshcat server would receive); the static
page (:mod:`mm_fac.viz.meshcat.page`) embeds them, the server (:mod:`mm_fac.viz.meshcat.server`)
replays them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import umsgpack
from meshcat.animation import Animation

from mm_fac.errors import MmFacError


class ViewError(MmFacError):
    """The viewer cannot be built as asked (output exists, terrain mismatch, server failure)."""


@dataclass(frozen=True)
class SceneCommand:
    """One recorded meshcat command: its type, scene path and msgpack payload."""

    type: str
    path: str
    data: bytes

    def decoded(self) -> dict[str, Any]:
        """The command as meshcat's JSON-like dict (arrays stay ``umsgpack.Ext``)."""
        return umsgpack.unpackb(self.data)


class RecordingWindow:
    """Stands in for ``meshcat.visualizer.ViewerWindow``: records commands, no server."""

    def __init__(self) -> None:
        self.commands: list[SceneCommand] = []

    def send(self, command: Any) -> None:
        """Record ``command`` (a meshcat command object) instead of sending it."""
        data = command.lower()
        self.commands.append(SceneCommand(data["type"], data["path"], umsgpack.packb(
            data, force_float_precision="single")))


class SetAnimationCommand:
    """``meshcat.commands.SetAnimation`` that loops (all clips share one duration)."""

    def __init__(self, animation: Animation):
        self.animation = animation

    def lower(self) -> dict[str, Any]:
        """The command as meshcat's message dict."""
        return {"type": "set_animation", "animations": self.animation.lower(),
                "options": {"play": True, "repetitions": 1_000_000}, "path": ""}
