"""Foxglove's decoders for the tests: npm packages of package.json, installed once beside the venv.

``decode(bag, topics)`` runs ``decode_bag.mjs`` on a bag's MCAP file and returns its JSON. Tests
load this module by path (test directories are not packages) and skip where node or npm is missing.
"""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
INSTALL = Path(sys.prefix) / 'node_foxglove'  # inside the venv: `make clean` removes it with the venv


def unavailable() -> str:
    """Why Foxglove's decoders cannot run here ('' if they can); installs them on first use."""
    if shutil.which('node') is None or shutil.which('npm') is None:
        return 'node and npm are not installed (the Foxglove decoders are npm packages)'
    manifest = (HERE / 'package.json').read_text()
    installed = INSTALL / 'package.json'
    if not (installed.is_file() and installed.read_text() == manifest and (INSTALL / 'node_modules').is_dir()):
        INSTALL.mkdir(parents=True, exist_ok=True)
        installed.write_text(manifest)
        proc = subprocess.run(['npm', 'install', '--no-package-lock', '--no-audit', '--no-fund', '--ignore-scripts'],
                              cwd=INSTALL, capture_output=True, text=True, timeout=600)
        if proc.returncode != 0:
            installed.unlink(missing_ok=True)
            last = (proc.stderr.strip().splitlines() or ['?'])[-1]
            return f'npm could not install the Foxglove packages: {last}'
    for script in ('decode_bag.mjs', 'run_script.mjs'):  # ESM resolves packages beside the script
        shutil.copy(HERE / script, INSTALL / script)
    return ''


def decode(bag: Path, topics: list[str], limit: int | None = None, only: bool = False) -> dict:
    """What Foxglove reads of the bag's MCAP file: ``profile``, ``compression``, ``topics`` ({topic: {type,
    count}}), ``messages`` ({topic: [{logTime, message}]} for ``topics``, at most ``limit`` each). Every
    message is decoded unless ``only`` (then those of ``topics`` only; the counts are theirs)."""
    mcap = bag if bag.suffix == '.mcap' else next(bag.glob('*.mcap'))
    argv = ['node', str(INSTALL / 'decode_bag.mjs'), str(mcap), *topics] + (['--limit', str(limit)] if limit else [])
    argv += ['--only'] if only else []
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=300)
    if proc.returncode != 0:
        raise AssertionError(f'Foxglove\'s reader failed on {mcap}: {proc.stderr.strip()[-2000:]}')
    return json.loads(proc.stdout)


_TYPES = '''// What Foxglove gives a user script (the message types are generated from the bag's schemas there)
export type Time = { sec: number; nsec: number };
export type Input<T extends string> = { topic: T; receiveTime: Time; message: unknown };
'''


def run_user_script(source: str, decoded: Path, work: Path) -> dict:
    """Compile a layout's user script with TypeScript (strict) and run it over decoded messages."""
    src = INSTALL / 'scripts' / work.name
    if src.exists():
        shutil.rmtree(src)
    src.mkdir(parents=True)
    (src / 'types.ts').write_text(_TYPES)
    (src / 'script.ts').write_text(source)
    tsc = [str(INSTALL / 'node_modules' / 'typescript' / 'bin' / 'tsc'), '--strict', '--target', 'es2020', '--module',
           'es2020', '--moduleResolution', 'node', '--outDir', str(src / 'out'), str(src / 'types.ts'),
           str(src / 'script.ts')]
    proc = subprocess.run(['node', *tsc], capture_output=True, text=True, timeout=300)
    if proc.returncode != 0:
        raise AssertionError(f'the user script does not compile: {proc.stdout} {proc.stderr}')
    proc = subprocess.run(['node', str(INSTALL / 'run_script.mjs'), str(src / 'out' / 'script.js'), str(decoded)],
                          capture_output=True, text=True, timeout=300)
    if proc.returncode != 0:
        raise AssertionError(f'the user script failed: {proc.stderr.strip()[-2000:]}')
    return json.loads(proc.stdout)


def render(out: Path, panels: list[str]) -> None:
    """The markers of decoded bags as a picture (``render_markers.py``)."""
    subprocess.run([sys.executable, str(HERE / 'render_markers.py'), str(out), *panels], check=True, timeout=300)
