"""Controller interface shared by the offline engine and the follower nodes.

A controller instance belongs to one follower. It is built from its validated parameters,
the follower's :class:`~hydro_sync_nodes.core.types.LocalGraph` and the follower's nominal
plant model, keeps its own internal state (integrators, adaptive gains, observers, event
memory) and is stepped once per control period with a
:class:`~hydro_sync_nodes.core.types.ControlInput`. It never sees another follower's state
except through ``ControlInput.neighbours``. Given the same inputs it returns the same outputs.
"""
from __future__ import annotations

import sys
from abc import ABC, abstractmethod
from pathlib import Path
from typing import Any, ClassVar

from ..errors import ConfigError
from ..models import ControlModel, model_stage
from ..nonideal import Actuator
from ..types import ControlInput, ControlOutput, LocalGraph

__all__ = ['Controller', 'gain_file_path', 'label_of']


class Controller(ABC):
    """Base class of every follower controller.

    Class attributes:
        name: registry key used in scenario configs.
        stages: plant families the law applies to (``'position'``, ``'angle'``, ``'arm3'``).
        Params: frozen dataclass of gains with defaults and a ``validate()`` method.
        needs_leader: True if every follower running it must be pinned (``b_i > 0``).
        label, lane_form, tuned_gains, gain_file, compared_by_default: what tables, batch mode,
            tuning and comparisons need to know (below); ``Params`` declares its parameters with
            :func:`~hydro_sync_nodes.core.schema.param`.

    The model is the follower's nominal plant; what a law may read of it is the protocol of its
    stage (:mod:`hydro_sync_nodes.core.models`), checked here with the pinning the law needs.
    ``actuator`` is the law's copy of the follower's actuator model (saturation and rate limit,
    :class:`~hydro_sync_nodes.core.nonideal.Actuator`), for laws that need the input the plant
    receives (DOBC's observer, PID's anti-windup); None where it is not known.
    Instance attributes: ``stage``, and ``diagnostic_names`` listing, in order, the keys of
    ``ControlOutput.diagnostics`` (fixed after construction).
    """

    name: ClassVar[str]
    label: ClassVar[str] = ''
    """Name in tables and figures (the registry name where empty): :func:`label_of`."""
    stages: ClassVar[tuple[str, ...]]
    Params: ClassVar[type]
    needs_leader: ClassVar[bool] = False
    lane_form: ClassVar[bool] = False
    """True if one instance can run many runs at once, each value a lane array on its last axis
    (:mod:`hydro_sync_nodes.core.lanes`): batch mode then runs it; otherwise every run runs alone."""
    tuned_gains: ClassVar[tuple[str, ...]] = ()
    """The main gains ``hydrosync tune`` searches (2-3 names of ``Params`` fields); none: not tuned."""
    gain_file: ClassVar[str] = ''
    """Tuned gains shipped with the law: a YAML file of ``Params`` overrides, relative to the law's
    module; a comparison's tuned gain set takes it where its directory has no file for the law."""
    compared_by_default: ClassVar[bool] = True
    """Part of a comparison that names no controllers (the nominal law is not)."""
    pinning_hint: ClassVar[str] = ''
    """Appended to the error for a follower that must be pinned but is not."""

    def __init__(self, params: Any, local: LocalGraph, model: ControlModel,
                 actuator: Actuator | None = None) -> None:
        self.stage: str = model_stage(model, self.name, self.stages)
        self.actuator = actuator
        if self.leader_required(params, self.stage) and not local.pinned:
            raise ConfigError(f'controller {self.name!r} needs leader data but follower {local.index + 1} is not '
                              f'pinned in the topology{self.pinning_hint}')
        self.params = params
        self.local = local
        self.model = model
        self.diagnostic_names: tuple[str, ...] = ()

    def applied_input(self, u: Any, dt: float) -> Any:
        """The input the plant receives for command ``u`` held ``dt`` seconds: ``u`` through the law's copy
        of the follower's actuator (saturation, rate limit), or ``u`` itself where the law has none.
        The copy keeps its own state: call once per step."""
        return u if self.actuator is None else self.actuator.apply(u, dt)

    @classmethod
    def leader_required(cls, params: Any, stage: str) -> bool:
        """True if a follower running these parameters on ``stage`` must be pinned."""
        return cls.needs_leader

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


def label_of(cls: type[Controller]) -> str:
    """The law's name in tables and figures."""
    return cls.label or cls.name


def gain_file_path(cls: type[Controller]) -> Path | None:
    """The law's own tuned-gain file (``gain_file``, relative to its module), None if it declares none."""
    if not cls.gain_file:
        return None
    return Path(sys.modules[cls.__module__].__file__ or '.').resolve().parent / cls.gain_file
