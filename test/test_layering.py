"""The core and the engine never import ROS or bag libraries."""
import ast
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / 'hydro_sync_nodes'
FORBIDDEN = ('rclpy', 'rosbags', 'mcap', 'mcap_ros2', 'sensor_msgs', 'std_msgs', 'trajectory_msgs',
             'rosgraph_msgs', 'builtin_interfaces', 'matplotlib')


def _imports(path: Path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module


def test_core_and_engine_import_no_ros_or_io_libraries():
    offenders = []
    for layer in ('core', 'engine'):
        for path in (PKG / layer).rglob('*.py'):
            for name in _imports(path):
                if name.split('.')[0] in FORBIDDEN:
                    offenders.append(f'{path.relative_to(PKG)} imports {name}')
    assert not offenders, offenders


def test_core_does_not_import_upper_layers():
    offenders = []
    for path in (PKG / 'core').rglob('*.py'):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module:
                mod = node.module
                if node.level >= 2 and mod.split('.')[0] in ('engine', 'bag', 'cli', 'nodes'):
                    offenders.append(f'{path.relative_to(PKG)} imports {mod}')
                if node.level == 0 and mod.startswith('hydro_sync_nodes.') and mod.split('.')[1] in ('engine', 'bag', 'cli', 'nodes'):
                    offenders.append(f'{path.relative_to(PKG)} imports {mod}')
    assert not offenders, offenders
