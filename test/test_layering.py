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


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PKG.parent).with_suffix('').parts)
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def _resolve(importer: str, is_package: bool, node: ast.ImportFrom) -> list[str]:
    """Package modules an ``import``/``from`` statement reads (a name that is a submodule counts as that module)."""
    if node.level:
        base = importer.split('.') if is_package else importer.split('.')[:-1]
        base = base[:len(base) - node.level + 1]
        target = '.'.join(base + ([node.module] if node.module else []))
    else:
        target = node.module or ''
    if not target.startswith('hydro_sync_nodes'):
        return []
    out = []
    for alias in node.names:
        sub = f'{target}.{alias.name}'
        out.append(sub if sub in MODULES else target)
    return out


MODULES = {_module_name(p) for p in PKG.rglob('*.py')}


def _import_graph() -> dict[str, set[str]]:
    """Module -> package modules it imports anywhere in its file (inside functions and TYPE_CHECKING too)."""
    graph: dict[str, set[str]] = {}
    for path in PKG.rglob('*.py'):
        name = _module_name(path)
        edges = graph.setdefault(name, set())
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                edges.update(_resolve(name, path.name == '__init__.py', node))
            elif isinstance(node, ast.Import):
                edges.update(a.name for a in node.names if a.name in MODULES)
        edges.discard(name)
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_circle_in_the_package():
    # a package's __init__ importing its own submodules is not a circle unless a submodule imports the package back
    assert _cycles(_import_graph()) == []


LAYERS = {'core': 0, 'contract': 0, 'signals': 0, 'engine': 1, 'bag': 2, 'nodes': 3, 'evaluation': 3, 'cli': 4}
"""Every room of the package and its layer: a module imports only its own layer and the ones below."""


def test_every_layer_imports_only_its_own_and_lower_layers():
    graph = _import_graph()
    rooms = {name.split('.')[1] for name in graph if name.count('.') >= 1}
    assert rooms <= set(LAYERS) | {'__main__'}, rooms - set(LAYERS)
    offenders = []
    for importer, targets in graph.items():
        if importer.count('.') < 1:
            continue
        here = LAYERS.get(importer.split('.')[1])
        for target in targets:
            there = LAYERS.get(target.split('.')[1]) if target.count('.') >= 1 else None
            if here is not None and there is not None and there > here:
                offenders.append(f'{importer} imports {target}')
    assert not offenders, offenders


EVALUATION_ROOMS = {'tables': 0, 'scoring': 1, 'campaigns': 2, 'paper': 3}
"""The rooms of evaluation/ and their order: a room imports only itself and the rooms before it."""


def test_every_evaluation_room_imports_only_itself_and_earlier_rooms():
    graph = _import_graph()
    prefix = 'hydro_sync_nodes.evaluation.'
    modules = [name for name in graph if name.startswith(prefix)]
    rooms = {name[len(prefix):].split('.')[0] for name in modules}
    assert rooms == set(EVALUATION_ROOMS), f'modules outside a room: {rooms - set(EVALUATION_ROOMS)}'
    offenders = []
    for importer in modules:
        here = EVALUATION_ROOMS[importer[len(prefix):].split('.')[0]]
        for target in graph[importer]:
            if target.startswith(prefix) and EVALUATION_ROOMS[target[len(prefix):].split('.')[0]] > here:
                offenders.append(f'{importer} imports {target}')
    assert not offenders, offenders
