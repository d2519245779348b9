"""The model-file loader: a good file, every kind of refusal, and the thesis deltoid."""

import copy
import math
import os

import pytest

from thickwrap_ros.model import model_file as mf, schema
from thickwrap_ros.solver.drives import HumerusDrive
from thickwrap_ros.solver.muscle import HillParameters
from thickwrap_ros.solver.surface import Ellipse
from thickwrap_ros.solver.thickness import cone, constant, curved_parabola, deltoid_parabola
import yaml

CONFIG = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                      'config')

HILL = {
    'max_isometric_force': 500.0,
    'optimal_fiber_length': 0.07,
    'tendon_slack_length': 0.04,
    'pennation_angle': 0.12,
    'max_contraction_velocity': 10.0,
    'activation_time_constant': 0.015,
    'deactivation_time_constant': 0.06,
}
GOOD = {
    '/**': {
        'ros__parameters': {
            'joint': {
                'name': 'shoulder_abduction',
                'centre': [-0.005, 0.0],
                'min_angle': -0.1,
                'max_angle': 2.1,
            },
            'surfaces': ['head', 'ball'],
            'head': {'shape': 'ellipse', 'a1': 0.025, 'a2': 0.022},
            'ball': {'shape': 'circle', 'radius': 0.02},
            'muscles': ['m1', 'm2', 'm3', 'm4'],
            'm1': dict(
                surface='head',
                origin=[0.01, 0.04],
                insertion_distance=0.1,
                insertion_offset=-0.004,
                profile='deltoid_parabola',
                l0=0.15,
                b0=0.001,
                bmax=0.008,
                nu=0.4,
                **HILL,
            ),
            'm2': dict(
                surface='head',
                origin=[-0.03, 0.04],
                insertion_distance=0.05,
                insertion_offset=0.0,
                profile='cone',
                l0=0.08,
                b0=0.002,
                tan_alpha=0.01,
                **HILL,
            ),
            'm3': dict(
                surface='ball',
                origin=[0.02, 0.035],
                insertion_distance=0.09,
                insertion_offset=0.01,
                profile='curved_parabola',
                l0=0.12,
                b_e=0.005,
                **{'lambda': 0.65},
                nu=0.5,
                **HILL,
            ),
            'm4': dict(
                surface='ball',
                origin=[0.02, 0.035],
                insertion_distance=0.09,
                insertion_offset=0.0,
                profile='constant',
                l0=0.12,
                b=0.005,
                nu=0.0,
                **HILL,
            ),
        }
    }
}


def params(data):
    return data['/**']['ros__parameters']


def test_good_file_builds_the_solver_models(tmp_path):
    path = tmp_path / 'good.yaml'
    path.write_text(yaml.safe_dump(GOOD))
    f = mf.load(str(path))
    assert f.joint == mf.Joint('shoulder_abduction', (-0.005, 0.0), -0.1, 2.1)
    assert f.muscle_names == ('m1', 'm2', 'm3', 'm4')
    m1 = f.model('m1')
    assert m1.surface == Ellipse(0.025, 0.022)
    assert m1.profile == deltoid_parabola(0.001, 0.008, 0.15, 0.4)
    assert m1.drive == HumerusDrive((0.01, 0.04), (-0.005, 0.0), 0.1, -0.004)
    assert f.model('m2').profile == cone(0.002, 0.01, 0.08)
    assert f.model('m3').surface == Ellipse(0.02, 0.02)
    assert f.model('m3').profile == curved_parabola(0.005, 0.65, 0.12, 0.5)
    assert f.model('m4').profile == constant(0.005, 0.12, 0.0)
    assert f.hill('m1') == HillParameters(*HILL.values())
    # muscles on one surface share it, and every muscle shares the joint
    assert f.muscle('m1').surface is f.muscle('m2').surface
    assert f.muscle('m3').joint is f.muscle('m1').joint
    # the writer reads back to the same file, bit for bit
    again = tmp_path / 'again.yaml'
    again.write_text(mf.dump(f, 'written back'))
    assert mf.load(str(again)) == f
    # every parameter has its key: type, range and description
    names = [n for n, _, _ in mf.parameters(f)]
    assert 'joint.centre' in names and 'm3.lambda' in names and 'ball.radius' in names
    assert len(names) == len(set(names))
    for n, key, v in mf.parameters(f):
        assert key == schema.key_for(n) and key.description


def refused(mutate, match, node_keys=()):
    data = copy.deepcopy(GOOD)
    mutate(params(data))
    with pytest.raises(mf.ModelFileError, match=match):
        mf.parse(data, node_keys)


def test_unknown_keys_are_refused_by_name():
    refused(lambda p: p['m1'].update(colour='red'), r'unknown parameter m1\.colour')
    refused(lambda p: p['joint'].update(twist=1.0), r'unknown parameter joint\.twist')
    refused(lambda p: p.update(rrd_path='x.rrd'), r'unknown parameter rrd_path')
    refused(lambda p: p['head'].update(radius=0.02), r'head\.radius for shape ellipse')
    refused(lambda p: p['m1'].update(tan_alpha=0.1), r'm1\.tan_alpha for profile deltoid')
    # a node accepts its own settings beside the model
    data = copy.deepcopy(GOOD)
    params(data)['rrd_path'] = 'x.rrd'
    assert mf.parse(data, node_keys=('rrd_path',)).muscle_names[0] == 'm1'


def test_listed_name_without_block_is_refused():
    refused(lambda p: p.pop('m2'), "no parameter block for 'm2'")
    refused(lambda p: p.pop('ball'), "no parameter block for 'ball'")
    refused(lambda p: p.update(m2=3.0), 'm2 must be a block')


def test_missing_keys_are_refused_by_name():
    refused(lambda p: p['m1'].pop('l0'), r'missing parameter m1\.l0 \(unstretched')
    refused(lambda p: p['m3'].pop('lambda'), r'missing parameter m3\.lambda')
    refused(lambda p: p['joint'].pop('centre'), r'missing parameter joint\.centre')
    refused(lambda p: p['ball'].pop('radius'), r'missing parameter ball\.radius')
    refused(lambda p: p.pop('muscles'), 'missing parameter muscles')


@pytest.mark.parametrize(
    'block,key,value,match',
    [
        ('m1', 'nu', 0.7, r'm1\.nu must lie in \[0, 0\.5\]'),
        ('m1', 'l0', -0.1, r'm1\.l0 must lie in'),
        ('m1', 'l0', 'long', r'm1\.l0 must be a number'),
        ('m1', 'l0', True, r'm1\.l0 must be a number'),
        ('m1', 'l0', '0.15', r'm1\.l0 must be a number'),
        ('m1', 'l0', math.nan, r'm1\.l0 must lie in'),
        ('m1', 'origin', [0.01], r'm1\.origin must be a list \[x, y\]'),
        ('m1', 'origin', [0.01, 5.0], r'm1\.origin\[1\] must lie in'),
        ('m1', 'profile', 'banana', r'm1\.profile must be one of deltoid_parabola'),
        ('m1', 'surface', 'femur', r"m1\.surface = 'femur' is not listed"),
        ('m1', 'pennation_angle', 1.5, r'm1\.pennation_angle must lie in'),
        ('m3', 'lambda', 0.5, r'm3\.lambda must lie in'),
        ('head', 'shape', 'torus', r'head\.shape must be one of ellipse, circle'),
        ('head', 'a1', 0.0, r'head\.a1 must lie in'),
        ('joint', 'max_angle', 4.0, r'joint\.max_angle must lie in'),
        ('joint', 'name', '', r'joint\.name must not be empty'),
    ],
)
def test_bad_values_are_refused_by_name(block, key, value, match):
    refused(lambda p: p[block].update({key: value}), match)


def test_cross_field_checks():
    refused(lambda p: p['joint'].update(min_angle=2.5, max_angle=2.0), 'min_angle must be <')
    refused(lambda p: p['m1'].update(b0=0.01), r'm1\.b0 must be <= m1\.bmax')
    refused(lambda p: p['m1'].update(origin=[0.0, 0.01]), r'm1\.origin .* inside the surface')
    refused(
        lambda p: p['m1'].update(insertion_distance=0.01),
        r'm1\.insertion_distance = 0\.01 .* inside the surface',
    )
    refused(lambda p: p['m2'].update(tan_alpha=-0.5), r'm2: profile cone: .*thickness')
    refused(lambda p: p.update(muscles=['m1', 'm1']), 'lists a name twice')
    refused(lambda p: p.update(muscles=['m1', 'head']), "'head' names both")
    refused(lambda p: p.update(surfaces=['joint']), "'joint' cannot name")


def test_file_level_refusals(tmp_path):
    with pytest.raises(mf.ModelFileError, match='ros__parameters'):
        mf.parse({'/**': {'joint': {}}})
    p = tmp_path / 'bad.yaml'
    p.write_text('/**: [unclosed\n')
    with pytest.raises(mf.ModelFileError, match='not valid YAML'):
        mf.load(str(p))


def test_with_values_checks_like_the_loader():
    f = mf.parse(copy.deepcopy(GOOD))
    m = f.muscle('m1').with_values(insertion_offset=0.003, origin=(0.012, 0.041))
    assert m.drive() == HumerusDrive((0.012, 0.041), (-0.005, 0.0), 0.1, 0.003)
    assert f.with_muscle(m).muscle('m1') == m and f.with_muscle(m).muscle('m2') is f.muscle('m2')
    with pytest.raises(mf.ModelFileError, match=r'm1\.nu must lie'):
        f.muscle('m1').with_values(nu=0.9)
    with pytest.raises(mf.ModelFileError, match='not a key'):
        f.muscle('m1').with_values(tan_alpha=0.1)


def test_default_config_is_the_thesis_deltoid_in_metres():
    """config/deltoid.yaml: the deltoid of thesis section 6.6, its numbers read as cm."""
    cm = 0.01
    f = mf.load(os.path.join(CONFIG, 'deltoid.yaml'))
    assert f.muscle_names == ('deltoid',) and f.joint.centre == (-2.0 * cm, 0.0)
    m = f.model('deltoid')
    assert m.surface == Ellipse(4.2 * cm, 3.0 * cm)
    assert m.profile == deltoid_parabola(0.0, 3.0 * cm, 16.0 * cm, 0.5)
    assert m.drive == HumerusDrive((1.22 * cm, 3.04 * cm), (-2.0 * cm, 0.0), 11.25 * cm, 0.0)


def test_an_integer_literal_is_a_double():
    """ROS types `l0: 1` as an integer; the model takes it as 1.0, as the node does."""
    data = copy.deepcopy(GOOD)
    params(data)['joint']['min_angle'] = 0
    assert mf.parse(data).joint.min_angle == 0.0
