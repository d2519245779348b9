"""
launch/thickwrap.launch.py: its arguments, their defaults and types, and what it starts.

The launch and launch_ros packages have no wheels, so the file is checked two ways: its
syntax tree, always, and a real launch where launch_ros is importable (a ROS 2 install).
That the shipped params files apply in a namespace is checked against real rclpy here.
"""

import ast
import importlib.util
import os
import signal
import subprocess
import sys
import tempfile

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import parameter_value_to_python
from support import ROOT


LAUNCH = os.path.join(ROOT, 'launch', 'thickwrap.launch.py')
PACKAGE = 'thickwrap_ros'
#: The launch arguments and their defaults ('config' is the shipped config/shoulder.yaml,
#: checked on its own).
ARGUMENTS = {
    'namespace': '',
    'joint_states': 'joint_states',
    'use_sim_time': 'false',
    'rrd_path': 'auto',
    'rerun_python': '',
    'start_source': 'true',
}


def _call_name(node):
    f = node.func
    return f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else None


def _kwargs(call):
    return {kw.arg: kw.value for kw in call.keywords}


class LaunchTree:
    """The launch file's syntax tree, with the names it binds resolved where they are simple."""

    def __init__(self, path):
        with open(path, encoding='utf-8') as fh:
            self.tree = ast.parse(fh.read(), path)
        self.calls = [n for n in ast.walk(self.tree) if isinstance(n, ast.Call)]
        # name -> value of every single-name assignment (module constants, local variables)
        self.bound = {}
        for n in ast.walk(self.tree):
            if isinstance(n, ast.Assign) and len(n.targets) == 1:
                if isinstance(n.targets[0], ast.Name):
                    self.bound.setdefault(n.targets[0].id, []).append(n.value)

    def resolve(self, node):
        """Follow a name to the one value assigned to it (several values: the first call)."""
        seen = set()
        while isinstance(node, ast.Name) and node.id in self.bound and node.id not in seen:
            seen.add(node.id)
            values = self.bound[node.id]
            node = next((v for v in values if isinstance(v, ast.Call)), values[0])
        return node

    def constant(self, node):
        node = self.resolve(node)
        assert isinstance(node, ast.Constant), ast.unparse(node)
        return node.value

    def evaluate(self, node, share_dir):
        """Evaluate a path expression with the share directory of the package at ``share_dir``."""
        consts = {k: self.constant(v[0]) for k, v in self.bound.items()
                  if isinstance(v[0], ast.Constant)}
        dirs = {PACKAGE: share_dir}
        env = dict(consts, os=os, get_package_share_directory=dirs.__getitem__)
        return eval(compile(ast.Expression(self.resolve(node)), LAUNCH, 'eval'), env)

    def calls_to(self, name):
        return [c for c in self.calls if _call_name(c) == name]

    def launch_configuration(self, node):
        """Return X for ``LaunchConfiguration('X')`` (through names), else None."""
        node = self.resolve(node)
        if isinstance(node, ast.Call) and _call_name(node) == 'LaunchConfiguration':
            return self.constant(node.args[0])
        return None


@pytest.fixture(scope='module')
def tree():
    return LaunchTree(LAUNCH)


def _declared(tree):
    out = {}
    for call in tree.calls_to('DeclareLaunchArgument'):
        name = tree.constant(call.args[0])
        assert name not in out, f'{name} declared twice'
        out[name] = _kwargs(call)
    return out


def _console_scripts():
    with open(os.path.join(ROOT, 'setup.py'), encoding='utf-8') as fh:
        setup = ast.parse(fh.read())
    for n in ast.walk(setup):
        if isinstance(n, ast.Dict):
            for k, v in zip(n.keys, n.values):
                if isinstance(k, ast.Constant) and k.value == 'console_scripts':
                    return {ast.literal_eval(e).split('=')[0].strip() for e in v.elts}
    raise AssertionError('setup.py has no console_scripts')


def test_arguments_and_their_defaults(tree):
    declared = _declared(tree)
    assert set(declared) == set(ARGUMENTS) | {'config'}
    for name, default in ARGUMENTS.items():
        assert tree.constant(declared[name]['default_value']) == default, name
    for name in ('use_sim_time', 'start_source'):
        assert ast.literal_eval(declared[name]['choices']) == ['true', 'false'], name
    for name, kw in declared.items():
        assert tree.constant(kw['description']), f'{name} has no description'


def test_config_defaults_to_the_shipped_shoulder_yaml(tree):
    expr = _declared(tree)['config']['default_value']
    # the source tree has the share directory's layout (setup.py installs config/*.yaml)
    path = tree.evaluate(expr, share_dir=ROOT)
    assert path == os.path.join(ROOT, 'config', 'shoulder.yaml') and os.path.isfile(path)


def test_every_launch_configuration_is_declared_and_used(tree):
    used = {tree.launch_configuration(c) for c in tree.calls_to('LaunchConfiguration')}
    assert used == set(_declared(tree))


def test_it_starts_the_package_executables(tree):
    nodes = {}
    for call in tree.calls_to('Node'):
        kw = _kwargs(call)
        assert tree.constant(kw['package']) == PACKAGE
        nodes[tree.constant(kw['executable'])] = kw
    assert set(nodes) == {'thickwrap_node', 'abduction_source'}
    assert _console_scripts() == set(nodes) | {'emg_envelope'}  # started beside, on its own
    for exe, kw in nodes.items():
        ns = tree.resolve(kw['namespace'])
        assert 'namespace' in {tree.launch_configuration(c) for c in ast.walk(ns)
                               if isinstance(c, ast.Call)}, f'{exe} ignores namespace'
    # abduction_source only with start_source
    cond = tree.resolve(nodes['abduction_source']['condition'])
    assert _call_name(cond) == 'IfCondition'
    assert tree.launch_configuration(cond.args[0]) == 'start_source'
    assert 'condition' not in nodes['thickwrap_node']
    # both nodes take the JointState topic from the joint_states argument
    for exe, kw in nodes.items():
        remaps = tree.resolve(kw['remappings'])
        pairs = [tree.resolve(e) for e in remaps.elts]
        assert [(tree.constant(p.elts[0]), tree.launch_configuration(p.elts[1]))
                for p in pairs] == [('joint_states', 'joint_states')], exe


def test_the_source_excites_every_muscle_of_the_chosen_config(tree):
    from thickwrap_ros.model.spec import ConfigError
    from thickwrap_ros.model.presets import excitation_topics

    # the launch file passes excitation_topics(config) to abduction_source
    source = next(_kwargs(c) for c in tree.calls_to('Node')
                  if tree.constant(_kwargs(c)['executable']) == 'abduction_source')
    topics = _parameter_dicts(tree, source)['excitation_topics']
    assert _call_name(topics) == 'excitation_topics'
    assert tree.launch_configuration(tree.resolve(topics.args[0]).func.value) == 'config'
    shoulder = os.path.join(ROOT, 'config', 'shoulder.yaml')
    assert excitation_topics(shoulder) == ['middle_deltoid/excitation',
                                           'supraspinatus/excitation']
    assert excitation_topics(os.path.join(ROOT, 'config', 'deltoid.yaml')) == [
        'deltoid/excitation']
    with pytest.raises(ConfigError, match='muscles must be a list'):
        bad = tempfile.NamedTemporaryFile('w', suffix='.yaml', delete=False)
        bad.write('/**:\n  ros__parameters:\n    muscles: 3\n')
        bad.close()
        excitation_topics(bad.name)


def _parameter_dicts(tree, node_kwargs):
    params = tree.resolve(node_kwargs['parameters'])
    out = {}
    for p in params.elts:
        p = tree.resolve(p)
        if isinstance(p, ast.Dict):
            out.update({tree.constant(k): tree.resolve(v) for k, v in zip(p.keys, p.values)})
    return out


def test_parameter_types(tree):
    nodes = {tree.constant(_kwargs(c)['executable']): _kwargs(c) for c in tree.calls_to('Node')}
    expect = {
        'thickwrap_node': {'use_sim_time': ('use_sim_time', 'bool'),
                           'rrd_path': ('rrd_path', 'str'),
                           'rerun_python': ('rerun_python', 'str')},
        'abduction_source': {'use_sim_time': ('use_sim_time', 'bool')},
    }
    computed = {'abduction_source': {'excitation_topics'}, 'thickwrap_node': set()}
    for exe, params in expect.items():
        given = _parameter_dicts(tree, nodes[exe])
        assert set(given) == set(params) | computed[exe], exe
        for name, (argument, vtype) in params.items():
            value = given[name]
            # a typed ParameterValue: a bare LaunchConfiguration would be read as YAML
            # ('1' an int, '' nothing, 'true' a bool)
            assert _call_name(value) == 'ParameterValue', f'{exe}.{name}'
            assert tree.launch_configuration(value.args[0]) == argument
            assert ast.unparse(_kwargs(value)['value_type']) == vtype


def test_params_files_it_names_are_shipped(tree):
    share = tempfile.gettempdir()  # any directory: only the relative paths matter here
    named = set()
    for call in tree.calls_to('join'):
        if any(_call_name(a) == 'get_package_share_directory'
               for a in map(tree.resolve, call.args) if isinstance(a, ast.Call)):
            named.add(os.path.relpath(tree.evaluate(call, share_dir=share), share))
    assert named == {'config/shoulder.yaml', 'config/abduction_source.yaml'}
    assert all(os.path.isfile(os.path.join(ROOT, p)) for p in named), named


# the shipped params files in a namespace, with real rclpy


def _node_param(args, name, namespace, param, default):
    """Start a node ``name`` in ``namespace`` with ``args`` and return parameter ``param``."""
    ctx = rclpy.Context()
    rclpy.init(args=['--ros-args', *args], context=ctx)
    try:
        node = rclpy.create_node(name, namespace=namespace, context=ctx)
        try:
            return node.declare_parameter(param, default).value
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)


@pytest.mark.dds
@pytest.mark.parametrize('name, file, param, value, unset, other', [
    ('thickwrap_node', 'shoulder.yaml', 'joint.name', 'shoulder_abduction', 'unset', 'other'),
    ('abduction_source', 'abduction_source.yaml', 'rate_hz', 100.0, -1.0, 7.0),
])
def test_shipped_params_files_apply_in_any_namespace_and_name(tmp_path, name, file, param,
                                                              value, unset, other):
    shipped = os.path.join(ROOT, 'config', file)
    for node_name, namespace in ((name, ''), (name, '/arm'), ('renamed', '/a/b')):
        got = _node_param(['--params-file', shipped], node_name, namespace, param, unset)
        assert got == value, (node_name, namespace)
    # a file keyed by node name, by contrast, is ignored in a namespace
    keyed = tmp_path / 'keyed.yaml'
    keyed.write_text(f'{name}:\n  ros__parameters:\n    {param}: {other}\n'
                     if '.' not in param else
                     f'{name}:\n  ros__parameters:\n    {param.split(".")[0]}:\n'
                     f'      {param.split(".")[1]}: {other}\n')
    assert _node_param(['--params-file', str(keyed)], name, '', param, unset) == other
    assert _node_param(['--params-file', str(keyed)], name, '/arm', param, unset) == unset


# the real launch, where launch_ros exists

#: Runs a launch file as ``ros2 launch`` does: ``python -c RUNNER <file> name:=value ...``.
RUNNER = """
import sys
from launch import LaunchService
from launch.actions import IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource
arguments = [tuple(a.split(':=', 1)) for a in sys.argv[2:]]
ls = LaunchService(noninteractive=True)
ls.include_launch_description(IncludeLaunchDescription(
    PythonLaunchDescriptionSource(sys.argv[1]), launch_arguments=arguments))
sys.exit(ls.run())
"""


def _load_launch_module():
    spec = importlib.util.spec_from_file_location('thickwrap_launch', LAUNCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _get_parameters(peer, node, names):
    from rcl_interfaces.srv import GetParameters

    client = peer.create_client(GetParameters, f'{node}/get_parameters')
    if not client.wait_for_service(timeout_sec=60.0):
        return None
    future = client.call_async(GetParameters.Request(names=names))
    executor = SingleThreadedExecutor(context=peer.context)
    executor.add_node(peer)
    executor.spin_until_future_complete(future, timeout_sec=30.0)
    values = future.result().values
    return {n: (v.type, parameter_value_to_python(v)) for n, v in zip(names, values)}


@pytest.mark.dds
def test_real_launch_where_launch_ros_exists(tmp_path):
    if importlib.util.find_spec('launch_ros') is None:
        # (where it is installed, a broken launch_ros fails the imports below)
        pytest.skip('launch_ros is not installed (no wheel in the Python registry; a ROS 2 '
                    'Jazzy install has it)')
    from ament_index_python.packages import get_package_share_directory
    from launch import LaunchContext
    from launch.actions import DeclareLaunchArgument
    from rcl_interfaces.msg import ParameterType

    # the declared defaults, as launch performs them
    ld = _load_launch_module().generate_launch_description()
    args = {e.name: e for e in ld.entities if isinstance(e, DeclareLaunchArgument)}
    ctx = LaunchContext()
    defaults = {n: ''.join(s.perform(ctx) for s in a.default_value) for n, a in args.items()}
    share = get_package_share_directory(PACKAGE)
    assert defaults == dict(ARGUMENTS, config=os.path.join(share, 'config', 'shoulder.yaml'))

    # a launch in a namespace, with its own config, sim time and recording path
    config = tmp_path / 'custom.yaml'
    with open(os.path.join(ROOT, 'config', 'shoulder.yaml'), encoding='utf-8') as fh:
        config.write_text(fh.read().replace('  ros__parameters:\n',
                                            '  ros__parameters:\n    frame_id: launch_test\n'))
    rrd = tmp_path / 'launch.rrd'
    env = dict(os.environ, ROS_LOG_DIR=str(tmp_path / 'log'), TMPDIR=str(tmp_path))
    proc = subprocess.Popen(
        [sys.executable, '-c', RUNNER, LAUNCH, f'config:={config}', 'namespace:=tw_launch',
         'use_sim_time:=true', f'rrd_path:={rrd}', 'start_source:=false'],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )
    rctx = rclpy.Context()
    rclpy.init(context=rctx)
    try:
        peer = rclpy.create_node('thickwrap_launch_test', context=rctx)
        names = ['frame_id', 'use_sim_time', 'rrd_path']
        got = _get_parameters(peer, '/tw_launch/thickwrap_node', names)
        nodes = peer.get_node_names_and_namespaces()
    finally:
        rclpy.shutdown(context=rctx)
        proc.send_signal(signal.SIGINT)
        try:
            out = proc.communicate(timeout=30)[0]
        except subprocess.TimeoutExpired:
            proc.kill()
            out = proc.communicate()[0]
    assert got is not None, f'thickwrap_node did not come up:\n{out[-3000:]}'
    assert got == {
        'frame_id': (ParameterType.PARAMETER_STRING, 'launch_test'),
        'use_sim_time': (ParameterType.PARAMETER_BOOL, True),
        'rrd_path': (ParameterType.PARAMETER_STRING, str(rrd)),
    }
    assert ('thickwrap_node', '/tw_launch') in nodes
    assert not [n for n, _ in nodes if n == 'abduction_source']
