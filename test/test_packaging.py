"""Install paths: setup.py mirrors requirements.txt, package.xml declares what the code imports, colcon installs it all."""
from __future__ import annotations

import ast
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

from packaging.requirements import Requirement

REPO = Path(__file__).resolve().parents[1]
PKG = 'hydro_sync_nodes'
EXECUTABLES = ('hydrosync', 'hydrosync_leader', 'hydrosync_follower', 'hydrosync_plant', 'hydrosync_recorder',
               'hydrosync_composed')


def _setup_lists() -> tuple[list[str], dict[str, list[str]]]:
    tree = ast.parse((REPO / 'setup.py').read_text())
    found = {}
    for node in tree.body:
        if isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Name):
            if node.targets[0].id in ('INSTALL_REQUIRES', 'EXTRAS_REQUIRE'):
                found[node.targets[0].id] = ast.literal_eval(node.value)
    return found['INSTALL_REQUIRES'], found['EXTRAS_REQUIRE']


def _pins() -> dict[str, str]:
    out = {}
    for line in (REPO / 'requirements.txt').read_text().splitlines():
        line = line.split('#')[0].strip()
        if line:
            name, _, version = line.partition('==')
            assert version, f'requirements.txt pins exact versions: {line}'
            out[name.lower()] = version
    return out


def test_install_requires_and_extras_mirror_requirements_txt():
    install, extras = _setup_lists()
    ranges = {Requirement(r).name.lower(): Requirement(r) for r in install + [r for rs in extras.values() for r in rs]}
    pins = _pins()
    assert set(ranges) == set(pins), f'only in setup.py: {set(ranges) - set(pins)}, only pinned: {set(pins) - set(ranges)}'
    for name, version in pins.items():
        assert ranges[name].specifier.contains(version), f'{name}=={version} is outside setup.py\'s {ranges[name]}'
    assert all(not r.startswith('ros-jazzy') for r in install)  # a Jazzy install brings ROS through package.xml
    assert {Requirement(r).name for r in extras['ros']} >= {'ros-jazzy-rclpy', 'ros-jazzy-rmw-fastrtps-cpp'}


def _imports() -> set[str]:
    out = set()
    for path in (REPO / PKG).rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                out |= {a.name.split('.')[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                out.add(node.module.split('.')[0])
    for node in ast.walk(ast.parse((REPO / 'launch' / 'hydro_sync.launch.py').read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module.split('.')[0])
    return out


ROS_PACKAGES = {'rclpy', 'rcl_interfaces', 'builtin_interfaces', 'std_msgs', 'sensor_msgs', 'trajectory_msgs',
                'rosgraph_msgs', 'diagnostic_msgs', 'visualization_msgs', 'launch', 'launch_ros'}
ROSDEP_KEYS = {'numpy': 'python3-numpy', 'yaml': 'python3-yaml', 'matplotlib': 'python3-matplotlib',
               'tqdm': 'python3-tqdm'}
PIP_ONLY = {'rosbags', 'mcap', 'zstandard', 'lz4', 'optuna', 'dask', 'distributed'}  # no rosdep key: install_requires


def test_package_xml_declares_every_ros_and_python_dependency():
    root = ET.parse(REPO / 'package.xml').getroot()
    assert root.get('format') == '3' and root.findtext('name') == PKG
    depends = {e.text for e in root if e.tag in ('depend', 'exec_depend')}
    imported = _imports()
    ros = {name for name in imported if name in ROS_PACKAGES or name.endswith('_msgs') or name.endswith('_interfaces')}
    assert ros <= depends, f'imported ROS packages missing from package.xml: {ros - depends}'
    assert {ROSDEP_KEYS[n] for n in imported if n in ROSDEP_KEYS} <= depends
    third_party = {n for n in imported if n not in sys.stdlib_module_names and n != PKG} - ROS_PACKAGES
    assert third_party <= set(ROSDEP_KEYS) | PIP_ONLY | ros, f'undeclared imports: {third_party}'
    install, _ = _setup_lists()
    assert PIP_ONLY <= {Requirement(r).name.lower() for r in install}
    assert 'rmw_fastrtps_cpp' in depends and root.find('export/build_type').text == 'ament_python'


def _tracked(folder: str) -> list[str]:
    return sorted(str(p.relative_to(REPO)) for p in (REPO / folder).rglob('*') if p.is_file()
                  and '__pycache__' not in p.parts)


def test_colcon_builds_the_package_and_installs_every_file_and_executable(colcon_install, tmp_path):
    prefix, share, site, env = colcon_install.prefix, colcon_install.share, colcon_install.site, colcon_install.env
    assert (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / PKG).is_file()
    assert (share / 'package.xml').is_file() and (share / 'launch' / 'hydro_sync.launch.py').is_file()
    for rel in _tracked('config') + _tracked('interfaces_doc'):
        assert (share / rel).is_file(), f'{rel} is not installed'
    for name in ('comparison.yaml', 'link_drop_sweep.yaml', 'controllers/tuned/ftsmc.yaml',
                 'controllers/tuned/tuning.csv', 'layouts/s0_foxglove.json', 'layouts/s0_plotjuggler.xml'):
        assert (share / 'config' / name).is_file(), name
    for exe in EXECUTABLES:
        assert os.access(prefix / 'lib' / PKG / exe, os.X_OK), exe
    run_env = {**env, 'PYTHONPATH': str(site), 'AMENT_PREFIX_PATH': str(prefix)}
    helped = subprocess.run([str(prefix / 'lib' / PKG / 'hydrosync_plant'), '--help'], capture_output=True, text=True,
                            env=run_env, cwd=tmp_path, timeout=60)
    assert helped.returncode == 0 and 'recorder_window' in helped.stdout, helped.stderr
    validated = subprocess.run([str(prefix / 'lib' / PKG / 'hydrosync'), 'validate',
                                str(share / 'config' / 'scenarios' / 's0_step_disturbances.yaml')],
                               capture_output=True, text=True, env=run_env, cwd=tmp_path, timeout=60)
    assert validated.returncode == 0, validated.stderr
    where = subprocess.run([sys.executable, '-c', 'import hydro_sync_nodes; print(hydro_sync_nodes.__file__)'],
                           capture_output=True, text=True, env=run_env, cwd=tmp_path, timeout=60)
    assert where.stdout.startswith(str(site)), where.stdout + where.stderr  # the installed copy, not the source
