"""The model file's outline surface: points_file and inline points, their folder, refusals."""

import os
import shutil

import numpy as np
import pytest
from support import ROOT
from thickwrap_ros.model import model_file as mf
from thickwrap_ros.model.presets import load_model
from thickwrap_ros.model.spec import ConfigError
from thickwrap_ros.solver.outline import Outline
import yaml

EXAMPLE = os.path.join(ROOT, 'config', 'shoulder_outline.yaml')
CSV = os.path.join(ROOT, 'config', 'humeral_head_outline.csv')
A1, A2 = 0.028416024388183508, 0.01947547661162372


def csv_points(path=CSV):
    return np.loadtxt(path, delimiter=',', comments='#', skiprows=4)


def params_with(head: dict) -> dict:
    """Return config/shoulder.yaml's parameters with the head block replaced."""
    data = mf.read_yaml(os.path.join(ROOT, 'config', 'shoulder.yaml'))
    p = data['/**']['ros__parameters']
    p['humeral_head'] = head
    return p


def test_the_example_reads_its_csv_beside_it():
    model = load_model(EXAMPLE)
    s = model.surfaces[0]
    assert s.shape == 'outline' and s.points_path == CSV
    pts = csv_points()
    assert len(pts) == 90 and np.allclose(np.reshape(s.points, (-1, 2)), pts)
    out = s.build()
    assert isinstance(out, Outline)
    assert 0.5e-3 < out.fitted.rms < 1.6e-3  # the file carries 1 mm of noise
    # it is today's head to within the noise
    from thickwrap_ros.solver.surface import Ellipse
    e = Ellipse(A1, A2)
    assert max(abs(e.closest(*p)[0]) for p in out.curve(181)) < 1e-3


def test_a_relative_points_file_is_taken_from_the_params_file_folder(tmp_path, monkeypatch):
    os.makedirs(tmp_path / 'model' / 'heads')
    shutil.copy(CSV, tmp_path / 'model' / 'heads' / 'head.csv')
    text = open(EXAMPLE).read().replace('points_file: humeral_head_outline.csv',
                                        'points_file: heads/head.csv')
    (tmp_path / 'model' / 'p.yaml').write_text(text)
    monkeypatch.chdir(tmp_path)  # not the params file's folder
    m = mf.load(str(tmp_path / 'model' / 'p.yaml'))
    assert m.surfaces[0].points_path == str(tmp_path / 'model' / 'heads' / 'head.csv')
    with pytest.raises(ConfigError, match='humeral_head.points_file .* is relative'):
        mf.from_parameters(params_with({'shape': 'outline', 'points_file': 'heads/head.csv'}))
    absolute = mf.from_parameters(params_with({'shape': 'outline', 'points_file': CSV}))
    assert absolute.surfaces[0].points_path == CSV


def test_inline_points_give_the_same_surface_and_round_trip():
    flat = [float(v) for v in csv_points().ravel()]
    head = {'shape': 'outline', 'points': flat, 'centre': [0.001, -0.002], 'scale': 1.05,
            'smoothing': 0.001}
    m = mf.from_parameters(params_with(head))
    s = m.surfaces[0]
    assert s.points_file == '' and s.centre == (0.001, -0.002) and s.scale == 1.05
    f = mf.from_parameters(params_with({**head, 'points': None, 'points_file': CSV}))
    for sig in np.linspace(0.0, 6.0, 7):
        got, want = s.build().frame(sig), f.surfaces[0].build().frame(sig)
        assert tuple(got) == pytest.approx(tuple(want))
    p = s.build().frame(1.0)
    q = Outline(csv_points(), 0.001).frame(1.0)  # centre + scale * points
    assert (p.x, p.y) == pytest.approx((0.001 + 1.05 * q.x, -0.002 + 1.05 * q.y), abs=1e-12)
    again = mf.parse(yaml.safe_load(mf.dump(m)))
    assert again.surfaces[0] == s
    assert mf.from_flat(mf.flat(m)).surfaces[0] == s
    back = mf.parse(yaml.safe_load(mf.dump(f)), base_dir=os.path.dirname(CSV))
    assert back.surfaces[0].points_file == CSV and back.surfaces[0].points == f.surfaces[0].points


def test_defaults_of_the_optional_keys():
    s = mf.from_parameters(params_with({'shape': 'outline', 'points_file': CSV})).surfaces[0]
    assert (s.centre, s.scale, s.smoothing) == ((0.0, 0.0), 1.0, 1e-3)


def write(tmp_path, text, name='p.csv'):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize('head,message', [
    ({'shape': 'outline'}, r'humeral_head: an outline needs exactly one of'),
    ({'shape': 'outline', 'points_file': CSV, 'points': [0.0] * 40}, 'exactly one of'),
    ({'shape': 'outline', 'points': [0.03, 0.0, 0.0]}, r'humeral_head\.points must hold pairs'),
    ({'shape': 'outline', 'points': 'x'}, r'humeral_head\.points must be a list of numbers'),
    ({'shape': 'outline', 'points_file': CSV, 'scale': 0.0}, r'humeral_head\.scale must lie'),
    ({'shape': 'outline', 'points_file': CSV, 'smoothing': -1.0},
     r'humeral_head\.smoothing must lie'),
    ({'shape': 'outline', 'points_file': CSV, 'a1': 0.02},
     r'unknown parameter humeral_head\.a1 for shape outline'),
    ({'shape': 'outline', 'points_file': '/nonexistent/head.csv'},
     r'humeral_head\.points_file: cannot read /nonexistent/head\.csv'),
])
def test_refused_outline_blocks(head, message):
    with pytest.raises(ConfigError, match=message):
        mf.from_parameters(params_with(head))


def test_refused_outline_points_name_the_key_and_the_reason(tmp_path):
    t = np.linspace(0.0, 2.0 * np.pi, 40, endpoint=False)
    ring = np.c_[A1 * np.cos(t), A2 * np.sin(t)]
    cases = [
        (ring[:10], 'outline has 10 points; at least 16'),
        (ring[::-1], 'clockwise'),
        (np.vstack([ring, ring[:1]]), 'points 0 and 40 coincide'),
        (ring[np.random.default_rng(1).permutation(40)], 'out of order'),
    ]
    for pts, reason in cases:
        head = {'shape': 'outline', 'points': [float(v) for v in pts.ravel()], 'smoothing': 0.0}
        with pytest.raises(ConfigError, match=r'humeral_head\.points: .*' + reason):
            mf.from_parameters(params_with(head))
    r = 0.02 * (1.0 - 0.3 * np.cos(t) ** 8)  # dented
    dent = [float(v) for v in np.c_[r * np.cos(t), r * np.sin(t)].ravel()]
    with pytest.raises(ConfigError, match=r'humeral_head\.points: outline is not convex'):
        mf.from_parameters(params_with({'shape': 'outline', 'points': dent, 'smoothing': 0.0}))
    bad = write(tmp_path, 'x,y\n0.01,0.0\n0.0,oops\n')
    with pytest.raises(ConfigError, match=r'p\.csv: line 3: expected two numbers'):
        mf.from_parameters(params_with({'shape': 'outline', 'points_file': bad}))
    bad = write(tmp_path, '# a comment\nX;Y\n', 'q.csv')
    with pytest.raises(ConfigError, match=r'q\.csv: line 2: expected the header x,y'):
        mf.from_parameters(params_with({'shape': 'outline', 'points_file': bad}))


def test_a_muscle_end_inside_the_outline_is_refused():
    big = 3.0  # the origin of the deltoid then lies inside the head
    with pytest.raises(ConfigError, match=r'middle_deltoid\.origin .* lies inside the surface'):
        mf.from_parameters(params_with({'shape': 'outline', 'points_file': CSV, 'scale': big,
                                        'smoothing': big * 1e-3}))
