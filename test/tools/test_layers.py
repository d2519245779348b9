"""
The package's layers: every import, function-level ones included, points down or sideways.

The order, lowest first: ``solver`` -> ``model`` -> ``review`` -> ``offline`` -> ``ros``,
then ``calibration`` and ``tools`` on top; ``__main__`` only dispatches the verbs. A module
imports from its own layer or a lower one, and no set of modules imports itself in a circle.
``solver`` and ``model`` import no ROS, no Rerun and no pyarrow; ``offline`` needs no
``thickwrap_msgs``.
"""

import ast
import os

from support import ROOT


PACKAGE = 'thickwrap_ros'
LAYERS = ('solver', 'model', 'review', 'offline', 'ros', 'calibration', 'tools')
_ROS = ('rclpy', 'rcl_interfaces', 'ament_index_python', 'thickwrap_msgs', 'sensor_msgs',
        'std_msgs', 'geometry_msgs', 'visualization_msgs', 'diagnostic_msgs', 'launch')
#: What a layer may not import from outside the package (module names and their children).
FORBIDDEN = {
    'solver': _ROS + ('rerun', 'pyarrow', 'rosbags', 'mcap', 'yaml'),
    'model': _ROS + ('rerun', 'pyarrow', 'rosbags', 'mcap'),
    'offline': ('thickwrap_msgs', 'rclpy'),
}


def modules(package_dir):
    """Return {module name: path} of every module of the package in ``package_dir``."""
    out = {}
    for folder, _, files in os.walk(package_dir):
        for f in files:
            if f.endswith('.py'):
                path = os.path.join(folder, f)
                name = os.path.relpath(path, os.path.dirname(package_dir))[:-3]
                name = name.replace(os.sep, '.')
                out[name[: -len('.__init__')] if name.endswith('.__init__') else name] = path
    return out


def imports(name: str, path: str, known) -> set:
    """Return the modules ``name`` imports anywhere in its file, as absolute names."""
    with open(path, encoding='utf-8') as fh:
        tree = ast.parse(fh.read(), path)
    here = name.split('.') if path.endswith('__init__.py') else name.split('.')[:-1]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = here[: len(here) - node.level + 1] if node.level else []
            mod = '.'.join(base + ([node.module] if node.module else []))
            submodules = {f'{mod}.{a.name}' for a in node.names} & set(known)
            # 'from . import x' of a module x depends on x, not on the package's other names
            out.update(submodules if len(submodules) == len(node.names) else {mod, *submodules})
    return out


def layer_of(name: str) -> str:
    """Return the layer folder (or ``__main__``, ``__init__``) a module name belongs to."""
    parts = name.split('.')
    return parts[1] if len(parts) > 1 else '__init__'


def upward(graph: dict) -> list:
    """Return the imports that point up a layer or reach a forbidden module."""
    bad = []
    for mod, targets in graph.items():
        own = layer_of(mod)
        if own not in LAYERS:
            continue
        for target in targets:
            other = layer_of(target) if target.startswith(PACKAGE + '.') else None
            if other in LAYERS and LAYERS.index(other) > LAYERS.index(own):
                bad.append(f'{mod} imports {target} (layer {other} above {own})')
            if any(target == p or target.startswith(p + '.') for p in FORBIDDEN.get(own, ())):
                bad.append(f'{mod} imports {target} (not allowed in {own})')
    return sorted(bad)


def circles(graph: dict) -> list:
    """Return the import circles among the package's modules (Tarjan's components)."""
    index, low, stack, on, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in graph or w == v:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while not comp or comp[-1] != v:
                comp.append(stack.pop())
                on.discard(comp[-1])
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def graph_of(package_dir):
    known = modules(package_dir)
    return {m: imports(m, p, known) for m, p in known.items()}


GRAPH = graph_of(os.path.join(ROOT, PACKAGE))


def test_every_module_lives_in_a_layer():
    loose = sorted(m for m in GRAPH if layer_of(m) not in LAYERS + ('__main__', '__init__'))
    assert loose == []


def test_imports_point_down_and_avoid_what_a_layer_may_not_use():
    assert upward(GRAPH) == []


def test_no_import_circle():
    assert circles(GRAPH) == []


def test_the_checks_find_a_function_level_upward_import_and_a_circle(tmp_path):
    pkg = tmp_path / PACKAGE
    for sub in ('solver', 'ros'):
        (pkg / sub).mkdir(parents=True)
        (pkg / sub / '__init__.py').write_text('')
    (pkg / '__init__.py').write_text('')
    (pkg / 'solver' / 'a.py').write_text('import math\n\n\ndef f():\n    from ..ros import b\n')
    (pkg / 'solver' / 'c.py').write_text('import rclpy\n')
    (pkg / 'ros' / 'b.py').write_text('from ..solver import a\n')
    graph = graph_of(str(pkg))
    assert upward(graph) == [
        'thickwrap_ros.solver.a imports thickwrap_ros.ros.b (layer ros above solver)',
        'thickwrap_ros.solver.c imports rclpy (not allowed in solver)',
    ]
    assert circles(graph) == [['thickwrap_ros.ros.b', 'thickwrap_ros.solver.a']]
