"""Shared fixtures: repository paths and a small scenario factory."""
from __future__ import annotations

import copy
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / 'config' / 'scenarios'


@pytest.fixture
def repo() -> Path:
    return REPO


@pytest.fixture
def s0_dict() -> dict:
    """S0 as plain data, with the topology inlined, for building variants in tests."""
    from hydro_sync_nodes.engine.scenario import _load_with_bases

    data = copy.deepcopy(_load_with_bases(SCENARIOS / 's0_step_disturbances.yaml'))
    data['topology'] = {'preset': 'all_to_all', 'n': 3}
    data['controller'] = {'name': 'nominal'}
    return data
