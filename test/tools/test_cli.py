"""The sweep and validate commands, run as a user runs them."""

import csv
import io
import json
import math
import os

import pytest

from support import ROOT
from thickwrap_ros.model import model_file
from thickwrap_ros.model.presets import load_model, thesis_config_path
from thickwrap_ros.model.spec import ConfigError

THESIS = thesis_config_path()


def test_sweep_json(cli):
    r = cli('sweep', '--config', THESIS, '--start-deg', '0', '--stop-deg', '80', '--steps', '9',
            '--format', 'json')
    assert r.returncode == 0, r.stderr
    recs = json.loads(r.stdout)['records']
    assert len(recs) == 9
    keys = {
        'theta',
        'length',
        'moment_arm',
        'line_of_action_moment_arm',
        'strain',
        'sigma_a',
        'sigma_b',
        's_oa',
        's_ob',
        'in_contact',
        'residual',
    }
    assert keys <= set(recs[0])
    assert recs[-1]['theta'] == pytest.approx(math.radians(80))
    assert all(rec['residual'] <= 1e-10 for rec in recs)
    lengths = [rec['length'] for rec in recs]
    assert lengths == sorted(lengths, reverse=True)


def test_sweep_on_the_outline_preset_answers_as_its_tracker(cli):
    outline = os.path.join(ROOT, 'config', 'shoulder_outline.yaml')
    args = ('--muscle', 'middle_deltoid', '--start-deg', '0', '--stop-deg', '80', '--steps',
            '9', '--format', 'json')
    r = cli('sweep', '--config', outline, *args)
    assert r.returncode == 0, r.stderr
    recs = json.loads(r.stdout)['records']
    tracker = load_model(outline).muscle('middle_deltoid').tracker()
    for rec in recs:
        ref = tracker.update(rec['theta'], 0.0)
        assert rec['length'] == pytest.approx(ref.pose.length, rel=1e-9)
        assert rec['moment_arm'] == pytest.approx(ref.moment_arm, rel=1e-7, abs=1e-9)
    # the outline is a noisy trace of the ellipse preset's head: near, not equal
    r = cli('sweep', '--config', os.path.join(ROOT, 'config', 'shoulder.yaml'), *args)
    ellipse = json.loads(r.stdout)['records']
    gap = max(abs(a['length'] / b['length'] - 1.0) for a, b in zip(recs, ellipse))
    assert 0.0 < gap < 0.03, gap


def test_sweep_csv_and_out_of_range(cli):
    r = cli('sweep', '--config', THESIS, '--start-deg', '50', '--stop-deg', '150', '--steps', '3',
            '--format', 'csv')
    rows = list(csv.DictReader(io.StringIO(r.stdout)))
    assert [row['status'] for row in rows] == ['OK', 'OK', 'OUT_OF_RANGE']
    assert r.returncode == 3


def test_validate_json(cli):
    r = cli('validate', '--json')
    assert r.returncode == 0, r.stdout[-2000:]
    data = json.loads(r.stdout)
    items = [row['item'] for row in data['rows']]
    assert any('Table 3.1' in i for i in items) and any('3.62' in i for i in items)
    assert all(row['ok'] for row in data['rows'])
    source = {row['item']: row['source'] for row in data['rows']}
    assert {'thesis', 'target', 'identity'} == set(source.values())
    assert all(source[i] == 'target' for i in items if 'integration vs iteration' in i)
    assert [source[i] for i in items if '3.68' in i] == ['identity']
    assert source[next(i for i in items if '3.62' in i)] == 'thesis'
    assert any('3.59' in d for d in data['departures'])


def test_bad_config_names_the_field(cli, tmp_path):
    base = model_file.flat(load_model(thesis_config_path()))
    for key, value, text in (
        ('humeral_head.a1', -1.0, 'humeral_head.a1'),
        ('deltoid.bmax', -0.01, 'deltoid.bmax'),
        ('deltoid.nu', 0.6, 'deltoid.nu'),
        ('deltoid.origin', [0.0, 0.01], 'deltoid.origin .* inside'),
        ('deltoid.insertion_distance', 0.005, 'insertion_distance .* inside the surface'),
        ('joint.min_angle', 1.8, 'joint.min_angle must be < joint.max_angle'),
        ('deltoid.profile', 'wedge', 'deltoid.profile must be one of'),
    ):
        bad = dict(base, **{key: value})
        with pytest.raises(ConfigError, match=text):
            model_file.from_flat(bad)
    p = tmp_path / 'bad.yaml'
    p.write_text(
        'thickwrap_node:\n  ros__parameters:\n'
        '    joint: {name: j, centre: [-0.02, 0.0], min_angle: 0.0, max_angle: 1.0}\n'
        '    surfaces: [head]\n    head: {shape: circle, radius: 0.02}\n'
        '    muscles: [deltoid]\n    deltoid: {surface: head, profile: constant}\n'
    )
    r = cli('sweep', '--config', str(p))
    assert r.returncode == 2 and 'missing parameter deltoid.origin' in r.stderr, r.stderr
    assert str(p) in r.stderr and 'Traceback' not in r.stderr


def test_sweep_all_prints_every_muscle_and_the_net_torque(cli):
    shoulder = os.path.join(ROOT, 'config', 'shoulder.yaml')
    r = cli('sweep', '--config', shoulder, '--muscle', 'all', '--steps', '4',
            '--activation', '0.5', '--format', 'json')
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    names = [m.name for m in load_model(shoulder).muscles]
    assert list(data['muscles']) == names
    for k, row in enumerate(data['sum']):
        each = [data['muscles'][n][k] for n in names]
        assert row['theta'] == each[0]['theta']
        assert row['torque'] == pytest.approx(sum(e['torque'] for e in each), rel=1e-12)
        assert row['torque'] > 0.0  # the deltoid abducts at half activation
    r = cli('sweep', '--config', THESIS, '--muscle', 'all', '--steps', '2', '--format', 'csv')
    rows = list(csv.DictReader(io.StringIO(r.stdout)))
    assert [x['muscle'] for x in rows] == ['deltoid', 'deltoid', 'sum', 'sum']
    r = cli('sweep', '--config', THESIS, '--muscle', 'nope')
    assert r.returncode == 2 and "no muscle named 'nope'" in r.stderr and 'deltoid' in r.stderr


def test_readme_parameter_tables_are_generated_from_the_declarations():
    from thickwrap_ros.tools.params import parameter_table_markdown

    with open(os.path.join(ROOT, 'README.md'), encoding='utf-8') as fh:
        readme = fh.read()
    begin, end = '<!-- parameters:begin -->\n', '\n<!-- parameters:end -->'
    section = readme[readme.index(begin) + len(begin):readme.index(end)]
    assert section == parameter_table_markdown(), 'run: python -m thickwrap_ros params'
