"""Parameter plumbing shared by the plant modules.

Each plant's ``Params`` is a frozen dataclass that inherits :class:`PlantParams`. On
construction every field is coerced to the type of its default (float, bool, or a read-only
float64 vector of the default's length) and then ``validate()`` runs, so an invalid parameter
set cannot exist. Errors are one-line :class:`~hydro_sync_nodes.core.errors.ConfigError`
messages that name the offending field.
"""
from __future__ import annotations

import dataclasses
import math
from abc import abstractmethod
from numbers import Real
from typing import Any, ClassVar

import numpy as np

from ..errors import ConfigError
from .base import Plant

__all__ = [
    'ConfiguredPlant',
    'PlantDrawing',
    'PlantParams',
    'as_joint_vector',
    'check_nonnegative',
    'check_positive',
    'check_scale',
]


def _default_of(f: dataclasses.Field[Any]) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    raise TypeError(f'plant parameter {f.name!r} has no default')  # programming error, not config


def _is_number(value: Any) -> bool:
    return isinstance(value, Real) and not isinstance(value, (bool, np.bool_))


def _coerce(name: str, value: Any, default: Any) -> Any:
    """Return ``value`` converted to the kind of ``default``; raise ConfigError naming ``name``."""
    if isinstance(default, bool):
        if not isinstance(value, (bool, np.bool_)):
            raise ConfigError(f'parameter {name!r} must be true or false, got {_brief(value)}')
        return bool(value)
    if isinstance(default, float):
        if not _is_number(value):
            raise ConfigError(f'parameter {name!r} must be a number, got {_brief(value)}')
        out = float(value)
        if not math.isfinite(out):
            raise ConfigError(f'parameter {name!r} must be finite, got {out}')
        return out
    if isinstance(default, np.ndarray):
        if isinstance(value, (str, bytes)) or _is_number(value):
            raise ConfigError(
                f'parameter {name!r} must be a list of {default.size} numbers, got {_brief(value)}'
            )
        try:
            obj = np.asarray(value, dtype=object)
        except (TypeError, ValueError):
            obj = None
        if obj is None or obj.shape != default.shape:
            raise ConfigError(
                f'parameter {name!r} must be a list of {default.size} numbers, got {_brief(value)}'
            )
        items = list(obj.reshape(-1))
        for item in items:
            if not _is_number(item):
                raise ConfigError(f'parameter {name!r} must hold numbers only, got {_brief(item)}')
        out_arr = np.array([float(item) for item in items], dtype=float).reshape(default.shape)
        if not np.all(np.isfinite(out_arr)):
            raise ConfigError(f'parameter {name!r} must be finite, got {out_arr.tolist()}')
        out_arr.setflags(write=False)
        return out_arr
    raise TypeError(f'unsupported default type for plant parameter {name!r}')  # programming error


class PlantParams:
    """Mixin for the frozen ``Params`` dataclass of a plant.

    Subclasses are declared ``@dataclass(frozen=True, eq=False)``; vector fields use
    ``field(default_factory=...)`` returning an ndarray. Equality compares :meth:`to_dict`.
    """

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = _coerce(f.name, getattr(self, f.name), _default_of(f))
            object.__setattr__(self, f.name, value)
        self.validate()

    def validate(self) -> None:
        """Check physical consistency; raise ConfigError naming the bad parameter."""

    def to_dict(self) -> dict[str, Any]:
        """The parameters as plain Python types (floats, bools, lists), e.g. for YAML dumps."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            out[f.name] = value.tolist() if isinstance(value, np.ndarray) else value
        return out

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """Names of all parameters, in declaration order."""
        return tuple(f.name for f in dataclasses.fields(cls))  # type: ignore[arg-type]

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return self.to_dict() == other.to_dict()  # type: ignore[attr-defined]

    __hash__ = None  # type: ignore[assignment]


@dataclasses.dataclass(frozen=True)
class PlantDrawing:
    """What the arm markers draw for a plant.

    Attributes:
        shape: ``'stroke'`` (a cylinder whose rod moves along ``stroke``), ``'links'`` (serial links
            in a vertical plane, one per joint, of ``lengths``) or ``'swing_arm'`` (swing, boom and
            stick: link 1 turned about the vertical by joint 1, links 2-3 pitching in the turned plane).
        stroke: ``(low, high)`` rod travel [position unit] of a ``'stroke'`` drawing.
        lengths: link lengths [m] of a ``'links'`` drawing.
    """

    shape: str
    stroke: tuple[float, float] = (-1.5, 1.5)
    lengths: tuple[float, ...] = ()


class ConfiguredPlant(Plant):
    """A :class:`Plant` built from a validated ``Params`` dataclass.

    Class attributes:
        kind: registry key used in scenario configs.
        stage: plant family (``'position'``, ``'angle'`` or ``'arm3'``); controllers declare
            the stages they apply to, and the plant provides the methods of that stage's
            protocol (:data:`hydro_sync_nodes.core.models.STAGE_MODELS`).
        Params: the frozen parameter dataclass (a :class:`PlantParams` subclass).
        position_unit: unit of the joint positions, for axis labels (``'rad'``, ``'m'``).
        input_label: what the input is, with its unit (``'valve command [V]'``).
        pressure_internals: the names among ``internal_names`` that are chamber pressures [Pa].
        run_cost: CPU cost of one integration step relative to the normalized cylinder.

    Instance attribute ``params`` holds the resolved parameters.
    """

    stage: ClassVar[str]
    Params: ClassVar[type[PlantParams]]
    position_unit: ClassVar[str]
    input_label: ClassVar[str]
    pressure_internals: ClassVar[tuple[str, ...]] = ()
    run_cost: ClassVar[float] = 1.0
    params: PlantParams

    def _init_params(self, params: PlantParams | None) -> None:
        if params is None:
            params = self.Params()
        if not isinstance(params, self.Params):
            raise ConfigError(
                f'plant {self.kind!r} expects {self.Params.__name__}, got {type(params).__name__}'
            )
        params.validate()
        self.params = params

    def drawing(self) -> PlantDrawing:
        """How the arm markers (``/viz/arms``) draw this plant: by default a chain of unit-length links,
        one per joint; plants with a shape of their own say so."""
        return PlantDrawing('links', lengths=(1.0,) * max(1, len(self.joint_names)))

    def to_dict(self) -> dict[str, Any]:
        """The resolved parameters as plain Python types (see :meth:`PlantParams.to_dict`)."""
        return self.params.to_dict()

    @abstractmethod
    def perturbed(self, mass: float = 1.0, damping: float = 1.0) -> ConfiguredPlant:
        """A new plant with mass-like parameters scaled by ``mass`` (> 0) and damping/friction-like
        parameters scaled by ``damping`` (>= 0). Each plant documents which parameters it scales."""

    @abstractmethod
    def initial_state(self, positions: Any, velocities: Any) -> np.ndarray:
        """Full state, (n_states,), for joint positions and velocities, each (n_joints,);
        actuator states (pressures) are set to their equilibrium for that motion."""

    def __repr__(self) -> str:
        return f'{type(self).__name__}({self.params!r})'


def check_positive(name: str, value: float | np.ndarray) -> None:
    """Raise ConfigError unless every element of ``value`` is > 0."""
    if np.any(np.asarray(value) <= 0.0):
        raise ConfigError(f'parameter {name!r} must be > 0, got {_show(value)}')


def check_nonnegative(name: str, value: float | np.ndarray) -> None:
    """Raise ConfigError unless every element of ``value`` is >= 0."""
    if np.any(np.asarray(value) < 0.0):
        raise ConfigError(f'parameter {name!r} must be >= 0, got {_show(value)}')


def check_scale(name: str, factor: float) -> float:
    """Validate a perturbation factor (finite, > 0 for masses, >= 0 for damping) and return it."""
    if not _is_number(factor) or not math.isfinite(float(factor)):
        raise ConfigError(f'perturbation factor {name!r} must be a finite number, got {factor!r}')
    factor = float(factor)
    if name == 'mass' and factor <= 0.0:
        raise ConfigError(f'perturbation factor \'mass\' must be > 0, got {factor}')
    if factor < 0.0:
        raise ConfigError(f'perturbation factor {name!r} must be >= 0, got {factor}')
    return factor


def as_joint_vector(name: str, value: Any, n: int) -> np.ndarray:
    """``value`` as a new float64 array of shape ``(n,)``; a scalar is accepted when ``n == 1``."""
    try:
        arr = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ConfigError(f'{name} must be {n} number(s), got {_brief(value)}') from None
    if arr.shape != (n,):
        raise ConfigError(f'{name} must have {n} element(s), got {arr.size}')
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f'{name} must be finite, got {arr.tolist()}')
    return arr


def _show(value: float | np.ndarray) -> str:
    return str(value.tolist()) if isinstance(value, np.ndarray) else str(value)


def _brief(value: Any, limit: int = 80) -> str:
    """One-line, length-limited repr for error messages."""
    text = repr(value.tolist()) if isinstance(value, np.ndarray) else repr(value)
    text = ' '.join(text.split())
    return text if len(text) <= limit else text[: limit - 3] + '...'
