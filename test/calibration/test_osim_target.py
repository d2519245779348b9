"""
``python -m thickwrap_ros target`` on a small OpenSim model that the test builds.

The model: an arm on a pin joint ``theta`` about z at the ground origin J; a wrap cylinder
of radius R on the ground, its axis the joint axis; a muscle from an origin O to an
insertion I on the arm, over the cylinder. O sits on a ``shoulder`` body that a pin
``tilt`` (about the same axis) and a slider ``shift`` (along x) carry, so that ``--set``
has a rotational and a translational coordinate to hold.

With ``shift`` = 0, |JO| = d_O and |JI| = d_I stay fixed and the angle from O to I about J
is Delta = b + theta - a - tilt (a, b: the angles of O and I in their bodies' frames).

- Straight path (the segment OI clears the cylinder): l^2 = d_O^2 + d_I^2
  - 2 d_O d_I cos Delta, so -dl/dtheta = -d_O d_I sin Delta / l.
- Wrapped path: two tangents and an arc. A tangent from a point at distance d to a circle
  of radius R centred on J has length sqrt(d^2 - R^2) and touches it at acos(R/d) from
  the point's direction, so l = sqrt(d_O^2 - R^2) + sqrt(d_I^2 - R^2)
  + R (Delta - acos(R/d_O) - acos(R/d_I)). Only the arc depends on theta, one for one:
  dl/dtheta = R, so the moment arm is -R, the cylinder's radius, whatever the angle.
  That holds because the cylinder is centred on the joint axis: the tangent lengths and
  tangent angles then do not change with theta. A cylinder off the axis gives another
  arm, which the last test shows.
The path wraps when Delta exceeds acos(R/d_O) + acos(R/d_I) (below 180 deg).
"""

import csv
import io
import math
import os
import subprocess
import sys

import pytest

from thickwrap_ros.calibration.osim_target import import_opensim, OsimTargetError

try:
    # through import_opensim: a plain import would leave LD_LIBRARY_PATH broken for every
    # process the test session starts afterwards (see its docstring)
    osim = import_opensim()
except OsimTargetError:
    pytest.skip('opensim: pip install -r requirements-opensim.txt', allow_module_level=True)

R = 0.025  # cylinder radius [m]
D_O, A = 0.10, math.radians(90.0)  # origin: distance from J [m], angle in its frame
D_I, B = 0.06, math.radians(190.0)  # insertion: distance from J [m], angle on the arm
#: Defaults of the held coordinates, away from the values the tests set.
DEFAULTS = {'theta': 0.3, 'tilt': 0.2, 'shift': 0.003}
TILT_DEG = 10.0
GRID = [float(a) for a in range(0, 81, 5)]  # theta [deg]: Delta from 90 to 170 deg


def build_model(path, cylinder_centre=(0.0, 0.0)):
    """Print the pin-joint and wrap-cylinder model to ``path`` (.osim)."""
    osim.Logger.setLevelString('error')
    model = osim.Model()
    model.setName('pin_cylinder')
    ground = model.getGround()
    zero = osim.Vec3(0.0)

    def body(name):
        b = osim.Body(name, 1.0, zero, osim.Inertia(0.01, 0.01, 0.01))
        model.addBody(b)
        return b

    carriage, shoulder, arm = body('carriage'), body('shoulder'), body('arm')
    joints = [
        osim.SliderJoint('shift', ground, zero, zero, carriage, zero, zero),
        osim.PinJoint('tilt', carriage, zero, zero, shoulder, zero, zero),
        osim.PinJoint('theta', ground, zero, zero, arm, zero, zero),
    ]
    for j in joints:
        c = j.updCoordinate()
        c.setName(j.getName())
        c.setDefaultValue(DEFAULTS[j.getName()])
        if j.getName() == 'shift':
            c.setRangeMin(-0.05)
            c.setRangeMax(0.05)
        else:
            c.setRangeMin(-math.pi / 2)
            c.setRangeMax(math.pi)
        model.addJoint(j)
    cyl = osim.WrapCylinder()
    cyl.setName('head')
    cyl.set_radius(R)
    cyl.set_length(1.0)
    cyl.set_translation(osim.Vec3(cylinder_centre[0], cylinder_centre[1], 0.0))
    ground.addWrapObject(cyl)
    muscle = osim.Thelen2003Muscle('wrapped', 100.0, 0.1, 0.05, 0.0)
    muscle.addNewPathPoint('origin', shoulder, osim.Vec3(D_O * math.cos(A), D_O * math.sin(A), 0))
    muscle.addNewPathPoint('insertion', arm, osim.Vec3(D_I * math.cos(B), D_I * math.sin(B), 0))
    muscle.updGeometryPath().addPathWrap(cyl)
    model.addForce(muscle)
    model.finalizeConnections()
    model.printToXML(str(path))
    return str(path)


@pytest.fixture(scope='module')
def centred(tmp_path_factory):
    return build_model(tmp_path_factory.mktemp('osim') / 'pin_cylinder.osim')


def run(*args):
    return subprocess.run(
        [sys.executable, '-m', 'thickwrap_ros', 'target', *args],
        capture_output=True, text=True, timeout=300,
    )


def table(text):
    rows = list(csv.DictReader(io.StringIO(text)))
    return [(float(r['angle_deg']), float(r['moment_arm_m']), float(r['length_m']))
            for r in rows]


def sweep(path, sets, start=0, stop=80, step=5, out=None):
    args = ['--osim', path, '--muscle', 'wrapped', '--coordinate', 'theta',
            '--range', str(start), str(stop), '--step', str(step)]
    for k, v in sets.items():
        args += ['--set', f'{k}={v}']
    if out:
        args += ['--out', str(out)]
    r = run(*args)
    assert r.returncode == 0, r.stderr
    return r


def opensim_values(path, sets_internal, angles_deg):
    """Return OpenSim's own computeMomentArm and getLength, by the API in this process."""
    model = osim.Model(path)
    state = model.initSystem()
    coords = model.getCoordinateSet()
    muscle = model.getMuscles().get('wrapped')
    theta = coords.get('theta')
    out = []
    for a in angles_deg:
        for name, v in sets_internal.items():
            coords.get(name).setValue(state, v, False)
        theta.setValue(state, math.radians(a), False)
        model.realizePosition(state)
        out.append((a, muscle.computeMomentArm(state, theta), muscle.getLength(state)))
    return out


def analytic(theta_deg, tilt_deg):
    """Return (-dl/dtheta, l) of the path on the centred cylinder, with shift = 0."""
    delta = B + math.radians(theta_deg) - A - math.radians(tilt_deg)
    wrap_from = math.acos(R / D_O) + math.acos(R / D_I)
    if delta <= wrap_from:
        length = math.sqrt(D_O ** 2 + D_I ** 2 - 2 * D_O * D_I * math.cos(delta))
        return -D_O * D_I * math.sin(delta) / length, length
    length = (math.sqrt(D_O ** 2 - R ** 2) + math.sqrt(D_I ** 2 - R ** 2)
              + R * (delta - wrap_from))
    return -R, length


def test_table_is_opensims_own_values(centred, tmp_path):
    out = tmp_path / 'target.csv'
    r = sweep(centred, {'shift': 0, 'tilt': TILT_DEG}, out=out)
    assert r.stdout == ''
    got = table(out.read_text())
    want = opensim_values(centred, {'shift': 0.0, 'tilt': math.radians(TILT_DEG)}, GRID)
    assert [g[0] for g in got] == GRID
    for (a, r_got, l_got), (_, r_want, l_want) in zip(got, want):
        assert r_got == pytest.approx(r_want, abs=1e-11), a
        assert l_got == pytest.approx(l_want, abs=1e-11), a
    # without --out the same table goes to stdout, and nothing else does
    assert sweep(centred, {'shift': 0, 'tilt': TILT_DEG}).stdout == out.read_text()


def test_table_is_the_analytic_path_and_the_wrapped_arm_is_the_radius(centred):
    got = table(sweep(centred, {'shift': 0, 'tilt': TILT_DEG}).stdout)
    wrapped = 0
    for a, r_got, l_got in got:
        r_want, l_want = analytic(a, TILT_DEG)
        assert l_got == pytest.approx(l_want, abs=1e-9), a
        assert r_got == pytest.approx(r_want, abs=1e-9), a
        wrapped += r_want == -R
    # both regimes are in the grid: straight up to 50 deg, wrapped from 55 deg
    assert wrapped == 6 and len(got) - wrapped == 11


def test_set_takes_degrees_and_metres(centred):
    sets = {'shift': 0.01, 'tilt': -20.0}
    got = table(sweep(centred, sets, 0, 60, 10).stdout)
    want = opensim_values(centred, {'shift': 0.01, 'tilt': math.radians(-20.0)},
                          [0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0])
    assert len(got) == len(want) == 7
    for (a, r_got, l_got), (_, r_want, l_want) in zip(got, want):
        assert (r_got, l_got) == pytest.approx((r_want, l_want), abs=1e-11), a
    # the held coordinates matter: at the defaults the table is another one
    default = table(sweep(centred, {}, 0, 60, 10).stdout)
    assert max(abs(d[2] - g[2]) for d, g in zip(default, got)) > 1e-3


def test_fit_reads_the_table(centred, tmp_path):
    from thickwrap_ros.calibration.fit import read_target

    out = tmp_path / 't.csv'
    sweep(centred, {'shift': 0, 'tilt': TILT_DEG}, out=out)
    target = read_target(str(out))
    rows = table(out.read_text())
    assert list(target.angle) == pytest.approx([math.radians(a) for a, _, _ in rows])
    assert list(target.moment_arm) == [r for _, r, _ in rows]
    assert list(target.length) == [ln for _, _, ln in rows]


def test_an_off_axis_cylinder_does_not_give_the_radius(tmp_path):
    path = build_model(tmp_path / 'off_axis.osim', cylinder_centre=(-0.005, 0.0))
    got = table(sweep(path, {'shift': 0, 'tilt': TILT_DEG}, 60, 80, 5).stdout)
    # wrapped here too, but the last tangent's line passes ~R + 5 mm from J
    assert min(abs(r + R) for _, r, _ in got) > 2e-3


def check_refused(r, *words):
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('error: '), r.stderr
    assert 'Traceback' not in r.stderr and r.stdout == ''
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def base_args(path, **over):
    args = {'--osim': path, '--muscle': 'wrapped', '--coordinate': 'theta'}
    args.update(over)
    flat = [x for kv in args.items() for x in kv]
    return flat + ['--range', '0', '80', '--step', '5']


def test_unknown_muscle_names_the_known_ones(centred):
    line = check_refused(run(*base_args(centred, **{'--muscle': 'DELT2'})), '--muscle', 'DELT2')
    assert line.endswith('known: wrapped')


def test_unknown_coordinate_names_the_known_ones(centred):
    line = check_refused(run(*base_args(centred, **{'--coordinate': 'shoulder_elv'})),
                         '--coordinate', 'shoulder_elv')
    assert line.endswith('known: shift, theta, tilt')
    line = check_refused(run(*base_args(centred), '--set', 'elv_angle=0'), '--set', 'elv_angle')
    assert line.endswith('known: shift, theta, tilt')


def test_other_bad_input_is_refused_in_one_line(centred, tmp_path):
    missing = str(tmp_path / 'none.osim')
    check_refused(run(*base_args(missing)), '--osim', missing)
    # theta's range is [-90, 180] deg
    r = run('--osim', centred, '--muscle', 'wrapped', '--coordinate', 'theta',
            '--range', '0', '200', '--step', '10')
    check_refused(r, '--range', '200', 'theta', '[-90, 180] deg')
    check_refused(run(*base_args(centred, **{'--coordinate': 'shift'})), 'not rotational')
    check_refused(run(*base_args(centred), '--set', 'tilt=abc'), '--set', 'abc')
    check_refused(run(*base_args(centred), '--set', 'shift=0.2'), 'shift', '[-0.05, 0.05] m')
    check_refused(run(*base_args(centred), '--set', 'theta=3'), 'swept')
    r = run('--osim', centred, '--muscle', 'wrapped', '--coordinate', 'theta',
            '--range', '0', '80', '--step', '0')
    check_refused(r, '--step')
    bad = tmp_path / 'bad.osim'
    bad.write_text('not a model\n')
    check_refused(run(*base_args(str(bad))), '--osim', str(bad))


def test_without_opensim_it_says_how_to_install(centred):
    code = ('import sys; sys.modules["opensim"] = None\n'
            'from thickwrap_ros.__main__ import main\n'
            f'sys.exit(main(["target"] + {base_args(centred)!r}))\n')
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                       timeout=300)
    check_refused(r, 'opensim', 'requirements-opensim.txt')


def test_importing_opensim_leaves_the_environment_alone():
    code = ('import os\n'
            'before = dict(os.environ)\n'
            'from thickwrap_ros.calibration.osim_target import import_opensim\n'
            'import_opensim()\n'
            'print(sorted(k for k in set(before) | set(os.environ)'
            ' if before.get(k) != os.environ.get(k)))\n')
    env = dict(os.environ, LD_LIBRARY_PATH='/nowhere/lib', PATH=os.environ['PATH'])
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                       env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == '[]'
