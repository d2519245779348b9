"""The 3-D model file (issue 26): planar files unchanged, the planar case in 3-D keys, refusals."""

import copy
import math
import os
import warnings

import numpy as np
import pytest

from thickwrap_ros.model import model_file as mf
from thickwrap_ros.model.presets import default_config_path, load_model, thesis_config_path
from thickwrap_ros.solver.spatial.solve3d import Model3D
from thickwrap_ros.solver.spatial.surfaces import Cylinder, EllipticCylinder, Sphere
from thickwrap_ros.solver.spatial.tracker3d import Tracker3D
from thickwrap_ros.solver.tracker import Tracker

SHOULDER = default_config_path()
SHOULDER_3D = default_config_path('shoulder_3d.yaml')
#: Relative agreement of the 3-D solver with the planar one on the planar case (issue 26).
PLANE_RTOL = 1e-10


def raw(path):
    """Return the params mapping of a file, for editing."""
    return mf.read_yaml(path)


def params(data):
    return data['/**']['ros__parameters']


def planar_in_3d_keys(path):
    """Return the params of a planar file rewritten with every 3-D key set to the plane's."""
    data = raw(path)
    p = params(data)
    p['joint'] = {**p['joint'], 'axis': [0.0, 0.0, -1.0], 'reference': [0.0, -1.0, 0.0],
                  'centre': [*p['joint']['centre'], 0.0]}
    for name in p['muscles']:
        p[name] = {**p[name], 'origin': [*p[name]['origin'], 0.0], 'insertion_axial': 0.0}
    return data


def sweep(tracker, thetas):
    """Return (length, moment arm, line-of-action arm) of each angle, warm in order."""
    out = []
    for th in thetas:
        res = tracker.try_update(float(th))
        assert res.sample is not None, f'theta = {th}: {res.status} {res.message}'
        s = res.sample
        out.append((s.pose.length, s.moment_arm, s.line_of_action_moment_arm))
    return np.array(out)


def test_planar_files_stay_planar():
    for path in (SHOULDER, thesis_config_path()):
        model = load_model(path, solve=False)
        assert model.joint.axis == (0.0, 0.0, -1.0) and model.joint.reference == (0.0, -1.0, 0.0)
        for m in model.muscles:
            assert not m.spatial
            assert type(m.tracker()) is Tracker
            assert 'insertion_axial' not in m.block()
        names = [n for n, _, _ in mf.parameters(model)]
        assert 'joint.axis' not in names and 'joint.reference' not in names
        assert 'axis:' not in mf.dump(model).split('surfaces')[0]


def test_explicit_planar_keys_load_the_same():
    """A planar file written with axis [0, 0, -1], reference [0, -1, 0] and z = 0 is the same."""
    for path in (SHOULDER, thesis_config_path()):
        assert mf.parse(planar_in_3d_keys(path)) == load_model(path, solve=False)


def test_a_non_unit_planar_axis_is_normalised_with_a_warning():
    data = planar_in_3d_keys(SHOULDER)
    params(data)['joint']['axis'] = [0.0, 0.0, -2.0]
    with pytest.warns(UserWarning, match=r'joint\.axis .* has length 2, not 1: normalised'):
        model = mf.parse(data)
    assert model == load_model(SHOULDER, solve=False)


@pytest.mark.parametrize('path', [SHOULDER, 'thesis'])
def test_the_planar_file_through_the_3d_solver_gives_the_planar_numbers(path):
    """Issue 26, check 1: the planar file's muscles in ``Model3D`` agree to 1e-10 relative."""
    path = thesis_config_path() if path == 'thesis' else path
    model = load_model(path, solve=False)
    m = model.muscles[0]
    j = model.joint
    thetas = np.linspace(j.min_angle, j.max_angle, 12)
    planar = sweep(m.tracker(), thetas)
    m3 = m.model3d()
    assert isinstance(m3, Model3D) and isinstance(m3.surface, EllipticCylinder)
    spatial = sweep(Tracker3D(m3, min_angle=j.min_angle, max_angle=j.max_angle), thetas)
    scale = np.abs(planar).max(axis=0)
    assert np.all(np.abs(spatial - planar) <= PLANE_RTOL * scale), np.abs(spatial - planar)


def test_the_3d_preset_loads_into_the_3d_solver():
    model = mf.load(SHOULDER_3D)
    m = model.muscles[0]
    assert m.spatial and isinstance(m.surface.build3d(), Sphere)
    assert isinstance(m.model(), Model3D) and type(m.tracker()) is Tracker3D
    axis = np.array(model.joint.axis)
    assert math.isclose(np.linalg.norm(axis), 1.0, rel_tol=0, abs_tol=1e-12)
    assert abs(axis @ np.array(model.joint.reference)) < 1e-9
    # I(0) - J decomposes back along reference, reference x axis and axis
    i0 = m.drive().insertion(0.0)
    assert np.allclose(i0, [-0.027133575698873466, -0.060443635857919245, 0.006916352828791047],
                       atol=1e-9)


def test_3d_files_round_trip():
    model = mf.load(SHOULDER_3D)
    text = mf.dump(model)
    assert 'insertion_axial' in text and 'reference' in text and 'shape: sphere' in text
    assert mf.parse(mf.yaml.safe_load(text)) == model
    assert mf.from_flat(mf.flat(model)) == model


def test_3d_shapes_and_a_planar_shape_in_3d():
    p = params(raw(SHOULDER_3D))
    base = {'/**': {'ros__parameters': p}}
    for block, kind in (({'shape': 'cylinder', 'axis': [0, 0, 1], 'radius': 0.03}, Cylinder),
                        ({'shape': 'elliptic_cylinder', 'centre': [-0.006, 0.0],
                          'axis': [0, 0, 1], 'major_axis': [1, 0, 0], 'a1': 0.03,
                          'a2': 0.025}, EllipticCylinder),
                        ({'shape': 'circle', 'radius': 0.03}, Cylinder),
                        ({'shape': 'ellipse', 'a1': 0.03, 'a2': 0.025}, EllipticCylinder)):
        data = copy.deepcopy(base)
        params(data)['humeral_head'] = block
        m = mf.parse(data).muscles[0]
        assert m.spatial and type(m.model().surface) is kind
    # a sphere without centre sits at the origin
    data = copy.deepcopy(base)
    params(data)['humeral_head'] = {'shape': 'sphere', 'radius': 0.03}
    assert np.all(mf.parse(data).muscles[0].surface.build3d().centre == 0.0)


def refused(mutate, match, path=SHOULDER_3D):
    data = raw(path)
    mutate(params(data))
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        with pytest.raises(mf.ModelFileError, match=match):
            mf.parse(data)


def test_each_bad_3d_value_is_refused_naming_the_field():
    refused(lambda p: p['joint'].update(axis=[0, 0, 0]), r'joint\.axis must be a non-zero')
    refused(lambda p: p['joint'].update(reference=[0.0, 0.0, 0.0]),
            r'joint\.reference must be a non-zero')
    refused(lambda p: p['joint'].update(reference=list(p['joint']['axis'])),
            r'joint\.reference .* must be perpendicular to joint\.axis')
    refused(lambda p: p['joint'].update(reference=[0.0, -1.0, 0.0]),
            r'joint\.reference .* must be perpendicular to joint\.axis')
    refused(lambda p: p['joint'].update(axis=[0, 0]), r'joint\.axis must be a list \[x, y, z\]')
    refused(lambda p: p['joint'].update(centre=[0, 0, 0, 0]),
            r'joint\.centre must be a list \[x, y\] or \[x, y, z\]')
    refused(lambda p: p['humeral_head'].update(radius=0.0), r'humeral_head\.radius must lie in')
    refused(lambda p: p.update(humeral_head={'shape': 'cylinder', 'axis': [0, 0, 0],
                                             'radius': 0.03}),
            r'humeral_head\.axis must be a non-zero')
    refused(lambda p: p.update(humeral_head={'shape': 'elliptic_cylinder', 'axis': [0, 0, 1],
                                             'major_axis': [0, 0, 2], 'a1': 0.03,
                                             'a2': 0.02}),
            r'humeral_head\.major_axis .* must be perpendicular to humeral_head\.axis')
    refused(lambda p: p.update(humeral_head={'shape': 'elliptic_cylinder', 'axis': [0, 0, 1],
                                             'major_axis': [1, 0, 0], 'a1': 0.03}),
            r'missing parameter humeral_head\.a2')
    refused(lambda p: p['humeral_head'].update(axis=[0, 0, 1]),
            r'unknown parameter humeral_head\.axis for shape sphere')
    refused(lambda p: p['middle_deltoid'].update(origin=[-0.006, 0.0, 0.01]),
            r'middle_deltoid\.origin .* lies inside the surface')
    refused(lambda p: p['middle_deltoid'].update(insertion_distance=0.0, insertion_offset=0.0,
                                                 insertion_axial=0.0),
            r'middle_deltoid\.insertion_distance = 0\.0 .*insertion_axial = 0\.0 puts the '
            r'insertion inside the surface')
    refused(lambda p: p['middle_deltoid'].update(insertion_axial=0.7),
            r'middle_deltoid\.insertion_axial must lie in')


def test_an_outline_in_a_3d_model_is_refused():
    data = raw(os.path.join(os.path.dirname(SHOULDER), 'shoulder_outline.yaml'))
    params(data)['joint']['axis'] = [0.0, 0.1, -1.0]
    params(data)['joint']['reference'] = [0.0, -1.0, -0.1]
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')  # the non-unit axis and reference
        with pytest.raises(mf.ModelFileError, match=r'humeral_head\.shape = outline: an '
                                                    'outline is planar only'):
            mf.parse(data, base_dir=os.path.dirname(SHOULDER))


def test_an_outline_shift_has_no_z():
    data = raw(os.path.join(os.path.dirname(SHOULDER), 'shoulder_outline.yaml'))
    params(data)['humeral_head']['centre'] = [0.0, 0.0, 0.001]
    with pytest.raises(mf.ModelFileError, match=r'humeral_head\.centre .* an outline is planar'):
        mf.parse(data, base_dir=os.path.dirname(SHOULDER))
    params(data)['humeral_head']['centre'] = [0.0, 0.0, 0.0]
    assert mf.parse(data, base_dir=os.path.dirname(SHOULDER)).surfaces[0].centre == (0.0, 0.0)


def test_a_3d_end_inside_a_planar_path_is_still_named():
    """A planar muscle keeps its own refusals (the planar check)."""
    refused(lambda p: p['middle_deltoid'].update(origin=[0.0, 0.0]),
            r'middle_deltoid\.origin .* lies inside the surface', path=SHOULDER)
