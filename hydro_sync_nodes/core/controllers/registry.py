"""Registry of follower controllers: name -> class, and construction from config dicts."""
from __future__ import annotations

import dataclasses
from typing import Any, Mapping

from ..errors import ConfigError, did_you_mean
from ..plugins import BUILTIN_PACKAGE, Registry
from ..models import ControlModel
from ..nonideal import Actuator
from ..schema import check_params
from ..types import LocalGraph
from .arc import ArcController
from .asmc import AsmcController
from .base import Controller
from .dobc import DobcController
from .etasmc import EtasmcController
from .fixed_time_smc import FixedTimeSmcController
from .ftsmc import FtsmcController
from .nominal import NominalController
from .pid import PidController
from .smc import SmcController

__all__ = ['CONTROLLERS', 'default_controllers', 'leader_required', 'make_controller', 'make_params', 'register']


def _check_controller(item: Any) -> str | None:
    if not (isinstance(item, type) and issubclass(item, Controller)):
        return f'{item!r} is not a subclass of hydro_sync_nodes.core.controllers.Controller'
    missing = [a for a in ('name', 'stages', 'Params') if not hasattr(item, a)]
    if missing:
        return f'controller class {item.__name__} does not declare {", ".join(missing)}'
    if not dataclasses.is_dataclass(item.Params):
        return f'{item.__name__}.Params is not a dataclass'
    return None


CONTROLLERS: Registry[type[Controller]] = Registry('controller', lambda cls: cls.name, _check_controller)
"""Registry: config name -> controller class (built in, then the ``hydro_sync_nodes.controllers`` entry points)."""


def register(cls: type[Controller], package: str = BUILTIN_PACKAGE) -> type[Controller]:
    """Add a controller class under ``cls.name``; a name already taken by another class is a ConfigError."""
    problem = _check_controller(cls)
    if problem:
        raise ConfigError(problem)
    return CONTROLLERS.register(cls, package)


for _cls in (
    NominalController,
    FtsmcController,
    SmcController,
    EtasmcController,
    PidController,
    FixedTimeSmcController,
    DobcController,
    AsmcController,
    ArcController,
):
    register(_cls)


def default_controllers() -> tuple[str, ...]:
    """The laws a comparison runs when it names none: every registered one that is compared by default."""
    return tuple(name for name, cls in CONTROLLERS.items() if cls.compared_by_default)


def _coerce(name: str, field: dataclasses.Field, value: Any, controller: str) -> Any:
    default = field.default
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ConfigError(f'parameter {name!r} of controller {controller!r} must be true or false, got {value!r}')
        return value
    if isinstance(default, (int, float)) and not isinstance(default, bool):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f'parameter {name!r} of controller {controller!r} must be a number, got {value!r}')
        return float(value) if isinstance(default, float) else value
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ConfigError(f'parameter {name!r} of controller {controller!r} must be a string, got {value!r}')
        return value
    if isinstance(default, tuple):
        if not isinstance(value, (list, tuple)) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value
        ):
            raise ConfigError(f'parameter {name!r} of controller {controller!r} must be a list of numbers, got {value!r}')
        return tuple(float(v) for v in value)
    return value


def make_params(name: str, values: Mapping[str, Any] | None = None) -> Any:
    """Validated parameter dataclass of controller ``name`` from a plain mapping (unknown keys rejected)."""
    cls = CONTROLLERS.lookup(name).Params
    fields = {f.name: f for f in dataclasses.fields(cls)}
    values = dict(values or {})
    unknown = sorted(set(values) - set(fields))
    if unknown:
        raise ConfigError(
            f'unknown parameter {unknown[0]!r} for controller {name!r}{did_you_mean(unknown[0], fields)}; '
            f'expected one of {sorted(fields)}'
        )
    kwargs = {k: _coerce(k, fields[k], v, name) for k, v in values.items()}
    params = cls(**kwargs)
    check_params(params)
    return params


def leader_required(cls: type[Controller], params: Any, stage: str | None) -> bool:
    """True if a follower running ``cls`` with ``params`` on plant ``stage`` must be pinned.

    Controllers whose need depends on their parameters (``error: tracking | consensus``) answer
    through a ``leader_required(params, stage)`` classmethod; the others through ``needs_leader``.
    """
    return bool(cls.leader_required(params, stage))


def make_controller(name: str, params: Any, local: LocalGraph, model: ControlModel,
                    actuator: Actuator | None = None) -> Controller:
    """Build controller ``name`` for one follower. ``params`` is a mapping or a ready Params instance;
    ``actuator`` the law's copy of the follower's actuator model (see :class:`Controller`)."""
    cls = CONTROLLERS.lookup(name)
    if params is None or isinstance(params, Mapping):
        params = make_params(name, params)
    return cls(params, local, model, actuator)
