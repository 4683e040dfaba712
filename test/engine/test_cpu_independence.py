"""Results do not depend on the CPU's SIMD kernels or the BLAS kernel.

The same comparison (S3 batched, the angle stage A0 and the 3-DOF arm B0 with every controller
that applies) runs twice, as a user runs it: once as numpy and OpenBLAS choose for this CPU,
once with numpy's SIMD dispatch switched off above its baseline (``NPY_DISABLE_CPU_FEATURES``,
every dispatch target this numpy was built with: AVX2 and AVX-512 on x86-64) and OpenBLAS held
to a generic kernel without fused multiply-add (``OPENBLAS_CORETYPE``). Both switches change
results here (``np.tanh`` on AVX2, ``np.power`` on AVX-512, a 3x3 ``@`` with the FMA kernel),
so a result that rested on either would differ between the two runs. The results tables (but
for the wall-time column) and every bag must be byte-identical.
"""
from __future__ import annotations

import csv
import os
import platform
import subprocess
import sys
from pathlib import Path

from numpy._core._multiarray_umath import __cpu_dispatch__

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / 'config' / 'scenarios'

GENERIC_KERNELS = {
    'NPY_DISABLE_CPU_FEATURES': ' '.join(__cpu_dispatch__),
    'OPENBLAS_CORETYPE': 'ARMV8' if platform.machine() in ('aarch64', 'arm64') else 'Prescott',
}


def _compare(out: Path, env_changes: dict[str, str]) -> None:
    env = {**os.environ, **env_changes}
    proc = subprocess.run(
        [sys.executable, '-m', 'hydro_sync_nodes.cli.main', 'compare', str(SCENARIOS / 's3_nonideal.yaml'),
         str(SCENARIOS / 'a0_angle_stage.yaml'), str(SCENARIOS / 'b0_arc_arm.yaml'), '--controllers', 'all',
         '--gains', 'spec', '--seeds', '2', '--duration', '0.4', '--jobs', '1', '--out', str(out), '--quiet'],
        capture_output=True, text=True, cwd=REPO, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr


def _rows(out: Path) -> list[dict[str, str]]:
    with (out / 'results.csv').open() as f:
        return [{k: v for k, v in row.items() if k != 'wall_s'} for row in csv.DictReader(f)]


def test_results_and_bags_do_not_depend_on_simd_or_blas_kernels(tmp_path):
    native, generic = tmp_path / 'native', tmp_path / 'generic'
    _compare(native, {})
    _compare(generic, GENERIC_KERNELS)
    rows = _rows(native)
    assert {r['scenario'] for r in rows} >= {'S3', 'A0', 'B0'}
    assert {'ftsmc', 'fixed_time_smc', 'dobc', 'pid', 'arc'} <= {r['controller'] for r in rows}
    assert rows == _rows(generic)
    bags = sorted(p.relative_to(native) for p in native.glob('bags/*/*'))
    assert len(bags) == 2 * sum(r['stat'] == 'run' for r in rows)
    assert bags == sorted(p.relative_to(generic) for p in generic.glob('bags/*/*'))
    for rel in bags:
        assert (native / rel).read_bytes() == (generic / rel).read_bytes(), rel
