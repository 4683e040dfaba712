"""Marker geometry of the arms (``/viz/arms``): one definition for the offline bags and the plant node.

A 3D view draws every follower's arm from its true joint positions (``plant_state``) at the
steps :func:`viz_steps` picks (about :data:`VIZ_RATE_HZ`), in the fixed frame :data:`FRAME_ID`,
arm ``i`` at ``y = (i - (N - 1) / 2) * spacing``, as its plant declares (``ConfiguredPlant.drawing``,
:class:`~hydro_sync_nodes.core.plants.PlantDrawing`):

- position stage (``cylinder`` joint): the barrel (translucent), the rod at the current stroke
  (``x = x_min`` fully retracted) and the load on the rod; stroke ``[x_min, x_max]`` from the
  plant parameters, ``[-1.5, 1.5]`` for the normalized cylinder (its positions read as metres);
- angle stage (two-link arm, angles from the horizontal): its two links in the x-z plane, link
  lengths 1.0 m and 0.8 m (the plant's lumped parameters give none; a drawing only);
- ``arm3`` (swing, boom, stick): the swing offset ``l1`` turned by the swing angle, boom and
  stick pitching in the turned vertical plane, lengths from the plant parameters;
- a plant that declares nothing else: a planar chain of 1 m links.

Every number comes from ``math`` functions per element, so the offline export
(:mod:`hydro_sync_nodes.bag.export`) and the plant node compute the same bits, and the
lockstep distributed bag equals the offline one. The markers are plain data here; the bag
layer encodes them as ``visualization_msgs/msg/MarkerArray`` (:mod:`hydro_sync_nodes.bag.markers`).
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..core.errors import CoreError
from ..core.plants import PLANTS, PlantDrawing, make_plant
from .yamlio import load_yaml_text

__all__ = ['FRAME_ID', 'VIZ_RATE_HZ', 'ArmsView', 'Marker', 'arms_view', 'viz_every', 'viz_steps']

FRAME_ID = 'world'
VIZ_RATE_HZ = 30.0

# visualization_msgs/msg/Marker types used here
CUBE, CYLINDER, LINE_STRIP, SPHERE_LIST, TEXT_VIEW_FACING = 1, 3, 4, 7, 9

_PALETTE = ((0.122, 0.467, 0.706), (1.0, 0.498, 0.055), (0.173, 0.627, 0.173), (0.839, 0.153, 0.157),
            (0.580, 0.404, 0.741), (0.549, 0.337, 0.294), (0.890, 0.467, 0.761), (0.498, 0.498, 0.498),
            (0.737, 0.741, 0.133), (0.090, 0.745, 0.812))
_GREY = (0.62, 0.64, 0.67)
_IDENTITY = (0.0, 0.0, 0.0, 1.0)
_NORMALIZED_STROKE = (-1.5, 1.5)


def viz_every(dt_ns: int) -> int:
    """Control steps between two marker messages: ``round(1 / (VIZ_RATE_HZ dt))``, at least 1."""
    return max(1, round(1e9 / (VIZ_RATE_HZ * dt_ns)))


def viz_steps(n_steps: int, dt_ns: int) -> range:
    """The steps ``k`` that carry a marker message: every :func:`viz_every`-th from 0."""
    return range(0, n_steps, viz_every(dt_ns))


@dataclass(frozen=True)
class Marker:
    """One ``visualization_msgs/msg/Marker`` (action ADD, no lifetime, in :data:`FRAME_ID`)."""

    ns: str
    id: int
    type: int
    position: tuple[float, float, float]
    scale: tuple[float, float, float]
    color: tuple[float, float, float, float]
    orientation: tuple[float, float, float, float] = _IDENTITY
    points: tuple[tuple[float, float, float], ...] = ()
    text: str = ''


def _finite(values: Sequence[float], fallback: float = 0.0) -> list[float]:
    return [float(v) if math.isfinite(v) else fallback for v in values]


class ArmsView:
    """The drawing of the arms of one run: :meth:`markers` of the joint positions of every arm."""

    def __init__(self, shape: str, n_arms: int, *, stroke: tuple[float, float] = _NORMALIZED_STROKE,
                 lengths: Sequence[float] = (), n_joints: int = 1) -> None:
        self.shape = shape
        self.n_arms = int(n_arms)
        self.stroke = (float(stroke[0]), float(stroke[1]))
        self.lengths = tuple(float(v) for v in lengths)
        self.n_joints = int(n_joints)
        if shape == 'stroke':
            size = self.stroke[1] - self.stroke[0]
            self.spacing = 0.8 * size
        else:
            self.spacing = 1.3 * sum(self.lengths) + 0.4
        self._colors = [(*_PALETTE[i % len(_PALETTE)], 1.0) for i in range(self.n_arms)]

    def y(self, i: int) -> float:
        return (i - 0.5 * (self.n_arms - 1)) * self.spacing

    def markers(self, positions: Sequence[Sequence[float]]) -> list[Marker]:
        """Every arm's markers for one instant; ``positions[i]``: arm i's joint positions."""
        out: list[Marker] = []
        for i, q in enumerate(positions):
            draw = self._cylinder if self.shape == 'stroke' else self._links
            out.extend(draw(i, _finite(q)))
        return out

    # ------------------------------------------------------------------ position stage

    def _cylinder(self, i: int, q: list[float]) -> list[Marker]:
        lo, hi = self.stroke
        size = hi - lo
        ns, y, color = f'arm_{i + 1}', self.y(i), self._colors[i]
        barrel = 1.1 * size
        radius = 0.06 * size
        piston = 0.05 * size + (q[0] if q else lo) - lo
        load = 0.05 * size
        return [
            Marker(ns, 0, CYLINDER, (0.0, y, 0.5 * barrel), (2 * radius, 2 * radius, barrel), (*_GREY, 0.45)),
            Marker(ns, 1, CYLINDER, (0.0, y, piston + 0.5 * barrel), (radius, radius, barrel), color),
            Marker(ns, 2, CUBE, (0.0, y, piston + barrel + 0.5 * load), (3 * radius, 3 * radius, load), color),
            Marker(ns, 3, TEXT_VIEW_FACING, (0.0, y, -0.12 * size), (0.0, 0.0, 0.08 * size), (1.0, 1.0, 1.0, 1.0),
                   text=ns),
        ]

    # ------------------------------------------------------------------ arms

    def _chain(self, q: list[float]) -> list[tuple[float, float, float]]:
        """Joint points of one arm at the origin (x forward, z up)."""
        if self.shape == 'swing_arm':
            l1, l2, l3 = self.lengths
            swing, boom, stick = (q + [0.0, 0.0, 0.0])[:3]
            cx, cy = math.cos(swing), math.sin(swing)
            r2, z2 = l1 + l2 * math.cos(boom), l2 * math.sin(boom)
            r3, z3 = r2 + l3 * math.cos(boom + stick), z2 + l3 * math.sin(boom + stick)
            return [(0.0, 0.0, 0.0), (l1 * cx, l1 * cy, 0.0), (r2 * cx, r2 * cy, z2), (r3 * cx, r3 * cy, z3)]
        points = [(0.0, 0.0, 0.0)]
        angle = x = z = 0.0
        for k, length in enumerate(self.lengths):
            angle += q[k] if k < len(q) else 0.0
            x += length * math.cos(angle)
            z += length * math.sin(angle)
            points.append((x, 0.0, z))
        return points

    def _links(self, i: int, q: list[float]) -> list[Marker]:
        ns, y, color = f'arm_{i + 1}', self.y(i), self._colors[i]
        reach = sum(self.lengths)
        points = tuple((px, py + y, pz) for px, py, pz in self._chain(q))
        width = 0.04 * reach
        post = 0.3 * reach
        return [
            Marker(ns, 0, CYLINDER, (0.0, y, -0.5 * post), (3 * width, 3 * width, post), (*_GREY, 1.0)),
            Marker(ns, 1, LINE_STRIP, (0.0, 0.0, 0.0), (width, 0.0, 0.0), color, points=points),
            Marker(ns, 2, SPHERE_LIST, (0.0, 0.0, 0.0), (2 * width, 2 * width, 2 * width), (*_GREY, 1.0),
                   points=points[1:]),
            Marker(ns, 3, TEXT_VIEW_FACING, (0.0, y, -post - 0.1 * reach), (0.0, 0.0, 0.08 * reach),
                   (1.0, 1.0, 1.0, 1.0), text=ns),
        ]


def _plant_section(config_yaml: str | None) -> Mapping[str, Any] | None:
    if not config_yaml:
        return None
    try:
        data = load_yaml_text(config_yaml)
    except Exception:  # noqa: BLE001 - an unreadable config gives the default drawing
        return None
    plant = data.get('plant') if isinstance(data, dict) else None
    return plant if isinstance(plant, dict) and isinstance(plant.get('kind'), str) else None


def arms_view(config_yaml: str | None, n_arms: int, joint_names: Sequence[str]) -> ArmsView:
    """The drawing of a run from its resolved config (``config_yaml``: the plant kind and parameters),
    as the plant declares it (``ConfiguredPlant.drawing``).

    Without a readable config (a hand-made run log) the first registered plant with these joint
    names draws it, with its default parameters; a chain of unit links if none has them.
    """
    joints = tuple(joint_names)
    plant = None
    section = _plant_section(config_yaml)
    if section is not None:
        try:
            plant = make_plant(section['kind'], section.get('params') or {})
        except (CoreError, TypeError, ValueError):
            plant = None
    if plant is None or tuple(plant.joint_names) != joints:
        plant = next((p for p in (cls() for cls in PLANTS.values()) if tuple(p.joint_names) == joints), None)
    drawing = plant.drawing() if plant is not None else PlantDrawing('links', lengths=(1.0,) * max(1, len(joints)))
    if drawing.shape == 'stroke':
        return ArmsView('stroke', n_arms, stroke=drawing.stroke)
    return ArmsView(drawing.shape, n_arms, lengths=drawing.lengths, n_joints=len(drawing.lengths))
