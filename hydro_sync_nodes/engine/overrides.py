"""Overrides of a loaded scenario: another controller, duration or seed, re-validated."""
from __future__ import annotations

from .scenario import Scenario, scenario_from_dict

__all__ = ['apply_overrides']


def apply_overrides(scenario: Scenario, *, controller: str | None = None, duration: float | None = None,
                    seed: int | None = None) -> Scenario:
    """``scenario`` with the given overrides applied and validated again (unchanged if none is given).

    Args:
        controller: run this controller instead; it keeps the scenario's own parameters for it
            when the scenario names the same controller, else starts from the defaults.
        duration: simulated time [s].
        seed: random seed.
    """
    if controller is None and duration is None and seed is None:
        return scenario
    data = scenario.resolved()
    if controller is not None:
        data['controller'] = {'name': controller, 'params': {}}
        raw_ctrl = scenario.raw.get('controller', {}) or {}
        if raw_ctrl.get('name') == controller:
            data['controller']['params'] = dict(raw_ctrl.get('params') or {})
    if duration is not None:
        data['duration'] = duration
    if seed is not None:
        data['seed'] = seed
    return scenario_from_dict(data, f'{scenario.source} (with command-line overrides)')
