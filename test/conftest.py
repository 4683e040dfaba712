"""Shared fixtures: repository paths, a small scenario factory, the colcon install and the example plugin."""
from __future__ import annotations

import copy
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path
from types import SimpleNamespace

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


PKG = 'hydro_sync_nodes'


@pytest.fixture(scope='session')
def colcon_install(tmp_path_factory) -> SimpleNamespace:
    """The package built by ``colcon build`` in a fresh workspace (the files a release holds, no tests):
    ``prefix``, ``share``, ``site`` (its Python path) and ``env`` (PATH with this Python's tools)."""
    bindir = str(Path(sys.executable).parent)
    colcon = shutil.which('colcon', path=os.pathsep.join([bindir, os.environ['PATH']]))
    if colcon is None:
        pytest.skip('colcon is not installed (requirements.txt: colcon-common-extensions)')
    ws = tmp_path_factory.mktemp('colcon') / 'ws'
    src = ws / 'src' / PKG
    ignore = shutil.ignore_patterns('__pycache__', '*.egg-info', 'runs', '.venv', '.git', 'test', 'bench', 'docs')
    src.mkdir(parents=True)
    for name in ('setup.py', 'setup.cfg', 'package.xml', 'README.md'):
        shutil.copy(REPO / name, src / name)
    for folder in ('resource', PKG, 'config', 'launch', 'interfaces_doc'):
        shutil.copytree(REPO / folder, src / folder, ignore=ignore)
    env = {**os.environ, 'PATH': os.pathsep.join([bindir, os.environ['PATH']])}
    argv = [colcon, 'build', '--event-handlers', 'console_cohesion-', '--packages-select', PKG]
    proc = subprocess.run(argv, cwd=ws, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    prefix = ws / 'install' / PKG
    site = next((prefix / 'lib').glob('python3*/site-packages'))
    return SimpleNamespace(prefix=prefix, share=prefix / 'share' / PKG, site=site, env=env)


@pytest.fixture(scope='session')
def example_law_dir(tmp_path_factory) -> Path:
    """``pip install --no-deps --target DIR`` of a copy of examples/example_law (the copy keeps build files out
    of the tree); a process finds its entry points with ``DIR`` on ``PYTHONPATH``."""
    root = tmp_path_factory.mktemp('example_law')
    source = shutil.copytree(REPO / 'examples' / 'example_law', root / 'source',
                             ignore=shutil.ignore_patterns('build', '*.egg-info'))
    target = root / 'site'
    proc = subprocess.run([sys.executable, '-m', 'pip', 'install', '-q', '--no-deps', '--target', str(target),
                           str(source)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return target


def write_plugin(site: Path, dist: str, group: str, entries: dict[str, str], modules: dict[str, str] | None = None) -> Path:
    """What ``pip install --target site`` of a plugin leaves: the metadata of distribution ``dist`` declaring
    ``entries`` (name -> ``module:object``) in the entry-point group ``hydro_sync_nodes.<group>``, and its
    ``modules`` (name -> source) beside it. Returns ``site``, for ``PYTHONPATH``."""
    site.mkdir(parents=True, exist_ok=True)
    for module, source in (modules or {}).items():
        (site / f'{module}.py').write_text(textwrap.dedent(source))
    info = site / f'{dist.replace("-", "_")}-0.1.dist-info'
    info.mkdir()
    (info / 'METADATA').write_text(f'Metadata-Version: 2.1\nName: {dist}\nVersion: 0.1\n')
    lines = ''.join(f'{name} = {value}\n' for name, value in entries.items())
    (info / 'entry_points.txt').write_text(f'[hydro_sync_nodes.{group}]\n{lines}')
    return site


@pytest.fixture
def plugin_site():
    """:func:`write_plugin`: a fabricated installed plugin, for the registries' entry points."""
    return write_plugin
