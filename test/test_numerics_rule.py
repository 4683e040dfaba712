"""The code that computes a run calls no numpy function whose bits depend on the CPU.

numpy's transcendental ufuncs run SIMD kernels chosen by the CPU, and ``@``/``dot``/``linalg``
run BLAS kernels chosen by the CPU; neither may decide a bit of a run (``core/exact.py`` and
``core/lanes.py`` say why and give the replacements). This scan keeps the rule for code that
is added later; ``test/engine/test_cpu_independence.py`` checks the results themselves.
"""
import ast
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / 'hydro_sync_nodes'

RUN_CODE = ('core', 'engine', 'nodes')
"""Where a run's numbers are computed: models, laws, engine, nodes."""

ALLOWED = {
    'core/metrics/': 'scores, not a run: the same code scores a bag and a run log; compared with tolerances '
                       'across machines',
    'core/graph.py': 'np.linalg.cond only validates a topology (a threshold at 1e12)',
}

CPU_DEPENDENT = {
    'tanh', 'exp', 'expm1', 'exp2', 'log', 'log1p', 'log2', 'log10', 'sin', 'cos', 'tan', 'arcsin', 'arccos',
    'arctan', 'arctan2', 'sinh', 'cosh', 'arcsinh', 'arccosh', 'arctanh', 'power', 'float_power', 'cbrt', 'hypot',
    'logaddexp', 'logaddexp2', 'sinc', 'dot', 'vdot', 'inner', 'matmul', 'einsum', 'tensordot', 'linalg',
}

LANE_GENERIC = ('core/lanes.py', 'core/controllers/', 'core/plants/normalized_cylinder.py', 'core/nonideal.py',
                'core/integrators.py', 'engine/agents.py', 'engine/batch.py', 'engine/simulate.py')
"""Code that runs on floats and on lane arrays alike, where ``x ** p`` is ``pow`` for a float but
numpy's ``square``/``sqrt``/SIMD power for lanes: ``lanes.power`` instead."""


def _offences(path: Path, rel: str) -> list[str]:
    tree = ast.parse(path.read_text())
    lane_generic = rel.startswith(LANE_GENERIC)
    exception_names = {id(node.value) for node in ast.walk(tree)  # np.linalg.LinAlgError: raising what numpy raises
                       if isinstance(node, ast.Attribute) and node.attr == 'LinAlgError'}
    out = []
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in ('np', 'numpy')
                and node.attr in CPU_DEPENDENT and id(node) not in exception_names):
            out.append(f'{rel}:{node.lineno}: np.{node.attr}')
        elif isinstance(node, ast.BinOp) and isinstance(node.op, ast.MatMult):
            out.append(f'{rel}:{node.lineno}: @')
        elif lane_generic and isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
            out.append(f'{rel}:{node.lineno}: **')
    return sorted(out, key=lambda o: int(o.split(':')[1]))


def test_run_code_uses_no_cpu_dependent_numpy_kernel():
    offenders = []
    for layer in RUN_CODE:
        for path in sorted((PKG / layer).rglob('*.py')):
            rel = str(path.relative_to(PKG))
            if not rel.startswith(tuple(ALLOWED)):
                offenders += _offences(path, rel)
    assert not offenders, 'use core/exact.py or core/lanes.py instead: ' + ', '.join(offenders)


def test_the_scan_finds_what_it_forbids(tmp_path):
    sample = tmp_path / 'sample.py'
    sample.write_text('import numpy as np\n'
                      'a = np.tanh(x)\n'
                      'b = m @ v\n'
                      'c = np.linalg.solve(m, v)\n'
                      'd = s ** 0.6\n'
                      'raise np.linalg.LinAlgError("singular")\n')
    rel = 'core/controllers/sample.py'
    assert _offences(sample, rel) == [f'{rel}:2: np.tanh', f'{rel}:3: @', f'{rel}:4: np.linalg', f'{rel}:5: **']
    assert _offences(sample, 'core/plants/other.py') == ['core/plants/other.py:2: np.tanh', 'core/plants/other.py:3: @',
                                                         'core/plants/other.py:4: np.linalg']
