"""Paper A's numbers as data (paper_a.yaml) and explanations whose numbers follow the config."""
from __future__ import annotations

import math

import pytest

from hydro_sync_nodes.core.errors import ConfigError
from hydro_sync_nodes.evaluation.paper.explanations import explanations, sine
from hydro_sync_nodes.evaluation.paper.numbers import PAPER, PAPER_CONTROLLERS, load_paper
from hydro_sync_nodes.evaluation.paper.report_view import ResultsView
from hydro_sync_nodes.evaluation.tables.summary import ComparisonResult, summarize


def test_every_paper_number_is_quoted_in_its_source_passage():
    assert PAPER_CONTROLLERS == ('ftsmc', 'smc', 'etasmc', 'pid', 'fixed_time_smc', 'dobc', 'asmc')
    for table, values in PAPER.items():
        for controller, v in values.items():
            assert controller in PAPER_CONTROLLERS, (table, controller)
            numbers = [str(x) for x in v.range] if v.range else [v.text.lstrip('≈')]
            for n in numbers:
                assert n in v.source, (table, controller, n)


def test_a_paper_number_without_its_passage_is_refused():
    with pytest.raises(ConfigError, match='text and source'):
        load_paper('controllers: {order: [pid]}\ntables: {t: {pid: {text: "1.0"}}}\n')


def _result(smc_k: float, levels: list[float]) -> ComparisonResult:
    rows = [{'gains': 'spec', 'scenario': s, 'controller': c, 'seed': 0, 'stat': 'run', 'n': 1, 'rmse': 0.02,
             'st1': 0.5, 'st2': 0.5, 'st2_max': 1.0, 'energy_u2': 10.0, 'energy_l2': math.sqrt(10.0),
             'peak_error': 0.03, 'events': math.nan, 'wall_s': 1.0, 'status': 'completed', 'bag': ''}
            for s in ('S0', 'S0-L') for c in PAPER_CONTROLLERS]
    resolved = {'duration': 12.0, 'dt': 0.001, 'metrics': {'eps': 0.025, 't_d': 3.0},
                'reference': {'kind': 'sinusoid', 'amplitude': 1.0, 'omega': 1.0}}
    scen = [{'name': 'S0', 'resolved': {**resolved, 'disturbance': {'levels': [0.0, 0.8]}}},
            {'name': 'S0-L', 'resolved': {**resolved, 'disturbance': {'levels': levels}}}]
    gains = [{'name': 'spec', 'source': 'spec', 'params': {'smc': {'resolved': {'K': smc_k, 'lam': 0.8}}}}]
    return ComparisonResult(summarize(rows), [], {'scenarios': scen, 'gain_sets': gains})


def test_explanations_take_the_gain_and_levels_from_the_results():
    text = ' '.join(explanations(ResultsView(_result(1.5, [0.0, 2.5, -2.5])), {'dual_stage': ['S0', 'S0-L']},
                                 ['spec']))
    assert "the paper's fixed K = 1.5 cannot reject a step larger than 1.5" in text
    assert 'past the new level 2.5' in text
    assert 'seven times its dual-stage RMSE (0.083)' in text


def test_sine_is_written_as_in_the_report():
    assert sine(1.0, 1.0) == 'sin t' and sine([2.0], 2.0) == '2 sin 2t' and sine(0.5, 3.0) == '0.5 sin 3t'
