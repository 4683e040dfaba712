"""Plant models, one per module, and the registry that builds them from config mappings.

=======================  ==========  ==============================================
kind                     stage       model
=======================  ==========  ==============================================
``normalized_cylinder``  position    spec 3.2 normalized cylinder
``single_rod_cylinder``  position    one valve-controlled single-rod cylinder (spec 10)
``two_link_arm``         angle       spec 2.2 Liu two-link arm
``excavator_arm``        arm3        spec 8-10 swing/boom/stick hydraulic arm
=======================  ==========  ==============================================
"""
from __future__ import annotations

from typing import Any, Mapping

from ..errors import ConfigError, did_you_mean
from ..plugins import BUILTIN_PACKAGE, Registry
from ._common import ConfiguredPlant, PlantDrawing, PlantParams
from .base import Plant
from .excavator_arm import ExcavatorArm, ExcavatorArmParams
from .normalized_cylinder import NormalizedCylinder, NormalizedCylinderParams
from .single_rod_cylinder import CylinderLinearization, SingleRodCylinder, SingleRodCylinderParams
from .two_link_arm import TwoLinkArm, TwoLinkArmParams

__all__ = [
    'PLANTS',
    'ConfiguredPlant',
    'CylinderLinearization',
    'ExcavatorArm',
    'ExcavatorArmParams',
    'NormalizedCylinder',
    'NormalizedCylinderParams',
    'Plant',
    'PlantDrawing',
    'PlantParams',
    'SingleRodCylinder',
    'SingleRodCylinderParams',
    'TwoLinkArm',
    'TwoLinkArmParams',
    'make_params',
    'make_plant',
    'plant_class',
    'register',
]

def _check_plant(item: Any) -> str | None:
    if not (isinstance(item, type) and issubclass(item, ConfiguredPlant)):
        return f'{item!r} is not a subclass of hydro_sync_nodes.core.plants.ConfiguredPlant'
    missing = [a for a in ('kind', 'stage', 'Params') if not hasattr(item, a)]
    return f'plant class {item.__name__} does not declare {", ".join(missing)}' if missing else None


PLANTS: Registry[type[ConfiguredPlant]] = Registry('plant', lambda cls: cls.kind, _check_plant)
"""Registry: config name -> plant class (built in, then the ``hydro_sync_nodes.plants`` entry points)."""
for _cls in (NormalizedCylinder, SingleRodCylinder, TwoLinkArm, ExcavatorArm):
    PLANTS.register(_cls)


def register(cls: type[ConfiguredPlant], package: str = BUILTIN_PACKAGE) -> type[ConfiguredPlant]:
    """Add a plant class under ``cls.kind``; a kind already taken by another class is a ConfigError."""
    problem = _check_plant(cls)
    if problem:
        raise ConfigError(problem)
    return PLANTS.register(cls, package)


def plant_class(kind: Any) -> type[ConfiguredPlant]:
    """The plant class registered as ``kind`` (its class attributes are the plant's declared facts)."""
    if not isinstance(kind, str):
        raise ConfigError(f'plant kind must be a string, got {kind!r}')
    try:
        return PLANTS.lookup(kind)
    except ConfigError as exc:
        raise ConfigError(str(exc).replace('unknown plant ', 'unknown plant kind ', 1)) from None


def make_params(kind: str, params: Mapping[str, Any] | None = None) -> PlantParams:
    """Resolve a parameter mapping (for example from YAML) into the plant's ``Params``.

    Missing keys take their defaults, lists become float arrays, and every value is type- and
    range-checked.

    Raises:
        ConfigError: one line naming the unknown kind, an unknown key, or a bad value.
    """
    cls = plant_class(kind)
    if params is None:
        params = {}
    if not isinstance(params, Mapping):
        raise ConfigError(f'parameters of plant {kind!r} must be a mapping, got {type(params).__name__}')
    names = cls.Params.field_names()
    unknown = [str(key) for key in params if key not in names]
    if unknown:
        if len(unknown) == 1:
            named = f'parameter {unknown[0]!r} for plant {kind!r}{did_you_mean(unknown[0], names)}'
        else:  # each suggestion follows the key it is for
            named = f'parameters {", ".join(f"{k!r}{did_you_mean(k, names)}" for k in unknown)} for plant {kind!r}'
        raise ConfigError(f'unknown {named}; expected one of {", ".join(names)}')
    try:
        return cls.Params(**dict(params))
    except ConfigError as exc:
        raise ConfigError(f'plant {kind!r}: {exc}') from None


def make_plant(kind: str, params: Mapping[str, Any] | None = None) -> ConfiguredPlant:
    """Build the plant registered as ``kind`` from a parameter mapping (see :func:`make_params`).

    Example:
        >>> plant = make_plant('normalized_cylinder', {'mass': 1.3})
        >>> plant.position_model().mass
        1.3
    """
    resolved = make_params(kind, params)
    return plant_class(kind)(resolved)  # type: ignore[arg-type]
