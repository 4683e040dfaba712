"""Controller interface shared by the offline engine and the follower nodes.

A controller instance belongs to one follower. It is built from its validated parameters,
the follower's :class:`~hydro_sync_nodes.core.types.LocalGraph` and the follower's nominal
plant model, keeps its own internal state (integrators, adaptive gains, observers, event
memory) and is stepped once per control period with a
:class:`~hydro_sync_nodes.core.types.ControlInput`. It never sees another follower's state
except through ``ControlInput.neighbours``. Given the same inputs it returns the same outputs.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

from ..plants.base import Plant
from ..types import ControlInput, ControlOutput, LocalGraph

__all__ = ['Controller']


class Controller(ABC):
    """Base class of every follower controller.

    Class attributes:
        name: registry key used in scenario configs.
        stages: plant families the law applies to (``'position'``, ``'angle'``, ``'arm3'``).
        Params: frozen dataclass of gains with defaults and a ``validate()`` method.
        needs_leader: True if every follower running it must be pinned (``b_i > 0``).

    Instance attribute ``diagnostic_names`` lists, in order, the keys of
    ``ControlOutput.diagnostics``; it is fixed after construction.
    """

    name: ClassVar[str]
    stages: ClassVar[tuple[str, ...]]
    Params: ClassVar[type]
    needs_leader: ClassVar[bool] = False

    def __init__(self, params: Any, local: LocalGraph, model: Plant) -> None:
        self.params = params
        self.local = local
        self.model = model
        self.diagnostic_names: tuple[str, ...] = ()

    @abstractmethod
    def reset(self) -> None:
        """Return every internal state to its initial value."""

    @abstractmethod
    def step(self, inp: ControlInput) -> ControlOutput:
        """Compute the command for one control period.

        The arrays of the returned output belong to the caller (the engine logs them later):
        return arrays the controller does not modify afterwards (a held command may be returned
        again, as long as it is not changed in place). ``inp`` must not be modified.
        """
