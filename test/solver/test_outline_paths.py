"""An outline sampled from the ellipse or the circle reproduces their wraps, on both paths."""

import dataclasses
import math
import os

import numpy as np
import pytest

from thickwrap_ros.model.presets import default_config_path, load_muscles, thesis_config_path
from thickwrap_ros.solver import jit, wrap
from thickwrap_ros.solver.channel import MuscleChannel
from thickwrap_ros.solver.fast_channel import FastChannel
from thickwrap_ros.solver.outline import Outline
from thickwrap_ros.solver.surface import circle
from thickwrap_ros.solver.thickness import constant
from thickwrap_ros.solver.tracker import Tracker
from thickwrap_ros.tools.validate import ellipse_points

THETA_DOT = 0.7  # [rad/s], so that the length rate is -r theta_dot
FIELDS = ('length', 'length rate', 'moment arm', 'line-of-action arm')


def on_outline(model, n, sampling='parameter'):
    points = ellipse_points(model.surface.a1, model.surface.a2, n, sampling)
    return dataclasses.replace(model, surface=Outline(points, 0.0))


def sweep(model, thetas):
    tr = Tracker(model)
    rows = []
    for th in thetas:
        s = tr.update(th, THETA_DOT)
        rows.append((s.pose.length, s.length_rate, s.moment_arm, s.line_of_action_moment_arm,
                     float(s.pose.in_contact)))
    return np.array(rows)


def relative_errors(got, ref):
    return np.abs(got[:, :4] - ref[:, :4]).max(axis=0) / np.abs(ref[:, :4]).max(axis=0)


def muscle(path, name=None):
    muscles = load_muscles(path)
    return muscles[0] if name is None else next(m for m in muscles if m.name == name)


SWEEPS = {
    # the thesis deltoid over its range; the shoulder's middle deltoid lifts off near its top
    'thesis deltoid': (thesis_config_path(), None, 0.0, math.radians(85.0), 35),
    'shoulder middle deltoid': (default_config_path(), 'middle_deltoid', None, None, 41),
}


@pytest.mark.parametrize('case', sorted(SWEEPS))
@pytest.mark.parametrize('integrator', ['auto', 'reference'])
@pytest.mark.parametrize('sampling', ['parameter', 'arc'])
def test_sampled_ellipse_reproduces_the_ellipse(case, integrator, sampling):
    if integrator == 'auto' and not jit.JIT:
        pytest.skip('numba is not installed: auto is the reference path, run as such')
    path, name, lo, hi, steps = SWEEPS[case]
    m = muscle(path, name)
    lo = m.joint.min_angle if lo is None else lo
    hi = m.joint.max_angle if hi is None else hi
    thetas = np.linspace(lo, hi, steps)
    model = m.model(integrator)
    ref = sweep(model, thetas)
    if case == 'shoulder middle deltoid':  # the sweep crosses lift-off
        assert 0 < ref[:, 4].sum() < len(thetas)
    errors = {}
    for n in (32, 64, 256):
        got = sweep(on_outline(model, n, sampling), thetas)
        assert np.array_equal(got[:, 4], ref[:, 4])  # in contact at the same angles
        errors[n] = relative_errors(got, ref)
        print(f'{case}, {wrap.choose(integrator, model.surface)} path, {n} points at equal '
              f'{sampling} steps: ' + ', '.join(f'{f} {e:.1e}' for f, e in zip(FIELDS, errors[n])))
    assert np.all(errors[256] < 1e-6), errors[256]
    if sampling == 'parameter':  # one harmonic: rounding from 32 points on
        assert np.all(errors[32] < 1e-12), errors[32]


@pytest.mark.skipif(not jit.JIT, reason='numba is not installed: no compiled loop')
def test_compiled_trajectory_loop_on_the_outline():
    m = muscle(default_config_path(), 'middle_deltoid')
    t = np.arange(400) * 0.005
    theta = m.joint.min_angle + (m.joint.max_angle - m.joint.min_angle) * 0.5 * (
        1.0 - np.cos(np.pi * t))
    nan = np.full(len(t), math.nan)
    u = np.full(len(t), 0.3)
    ch_e = m.channel()
    ch_o = MuscleChannel(on_outline(ch_e.model, 256), m.hill, m.joint.min_angle,
                         m.joint.max_angle)
    fast_o = FastChannel(ch_o)
    assert fast_o.is_compiled
    a = FastChannel(ch_e).run(t, theta, nan, u)
    b = fast_o.run(t, theta, nan, u)
    assert b.compiled.sum() > len(t) // 2  # the outline's samples ran in the compiled loop
    assert np.array_equal(a.status, b.status) and np.array_equal(a.in_contact, b.in_contact)
    for name in ('length', 'moment_arm', 'length_rate', 'force'):
        x, y = a.column(name), b.column(name)
        assert np.max(np.abs(x - y)) <= 1e-6 * np.max(np.abs(x)), name


def thin_string_length(o, i, r):
    """Return the closed form: tangent O -> A, arc A -> B counter-clockwise, tangent B -> I."""
    o, i = np.asarray(o), np.asarray(i)
    e = i - o
    t = min(1.0, max(0.0, -float(o @ e) / float(e @ e)))
    if np.hypot(*(o + t * e)) > r:  # the straight line clears the circle
        return float(np.hypot(*e))
    do, di = math.hypot(*o), math.hypot(*i)
    a = math.atan2(o[1], o[0]) + math.acos(r / do)
    b = math.atan2(i[1], i[0]) - math.acos(r / di)
    arc = (b - a) % (2.0 * math.pi)
    return math.sqrt(do * do - r * r) + r * arc + math.sqrt(di * di - r * r)


@pytest.mark.parametrize('n', [64, 256])
def test_circle_points_reproduce_the_circle_and_the_thin_string(n):
    m = muscle(default_config_path(), 'middle_deltoid')
    r = 0.02
    base = dataclasses.replace(m.model(), surface=circle(r))
    out = dataclasses.replace(base, surface=Outline(ellipse_points(r, r, n), 0.0))
    thetas = np.linspace(m.joint.min_angle, m.joint.max_angle, 23)
    ref, got = sweep(base, thetas), sweep(out, thetas)
    assert 0 < ref[:, 4].sum() < len(thetas)  # across lift-off
    assert np.array_equal(got[:, 4], ref[:, 4])
    assert np.all(relative_errors(got, ref) < (1e-6 if n == 256 else 1e-4))
    # a constant half-thickness b (nu = 0) wraps its centerline as a thin string over the
    # circle of radius r + b (Eq. 3.61-3.66); b = 0 is the thin string itself
    h = 1e-6
    for b in (0.0, 0.003):
        thin = dataclasses.replace(out, profile=constant(b, out.profile.l0))
        tr = Tracker(thin)
        for th in thetas:
            s = tr.update(th)
            o = s.pose.o
            i, ip, im = (thin.drive.insertion(th + d) for d in (0.0, h, -h))
            assert s.pose.length == pytest.approx(thin_string_length(o, i, r + b), rel=1e-8)
            arm = -(thin_string_length(o, ip, r + b) - thin_string_length(o, im, r + b)) / (2 * h)
            assert s.moment_arm == pytest.approx(arm, rel=1e-6, abs=1e-9)


def test_validate_passes_with_every_surface_as_256_points():
    from thickwrap_ros.tools import validate

    rows = validate.rows(points=256)
    bad = [(r.item, r.difference, r.tolerance) for r in rows if not r.ok]
    assert not bad and len(rows) == len(validate.rows())


@pytest.mark.skipif(not jit.JIT, reason='a 0.1-degree sweep on the reference path takes minutes')
def test_noisy_outline_keeps_the_moment_arm_smooth():
    from thickwrap_ros.model.presets import load_model
    from test_outline import bumpy_points

    m = muscle(default_config_path(), 'middle_deltoid')
    thetas = np.radians(np.arange(0.0, 100.0 + 1e-9, 0.1))  # wrapped over the whole sweep

    def arms(model):
        tr = Tracker(model)
        return np.array([tr.update(th).moment_arm for th in thetas])

    def roughness(arm):
        d2 = np.abs(np.diff(arm, 2))
        return d2.max() / np.median(d2)

    # the example: today's head as 90 points with 1 mm of noise (config/shoulder_outline.yaml)
    example = load_model(os.path.join(os.path.dirname(default_config_path()),
                                      'shoulder_outline.yaml')).muscle('middle_deltoid')
    ref, got = arms(m.model()), arms(example.model())
    print(f'example: roughness {roughness(got):.3f} (ellipse {roughness(ref):.3f}), arm off '
          f"the ellipse's by at most {np.abs(got - ref).max() * 1e3:.3f} mm")
    assert roughness(got) <= 3.0
    # a head that is no ellipse, 1 mm of noise along the normals, the default smoothing
    t = np.linspace(0.0, 2.0 * np.pi, 90, endpoint=False)
    clean = bumpy_points(90)
    pts = clean + np.random.default_rng(1).normal(scale=1e-3, size=(90, 1)) * np.c_[
        np.cos(t), np.sin(t)]
    noisy_arm = arms(dataclasses.replace(m.model(), surface=Outline(pts)))
    clean_arm = arms(dataclasses.replace(m.model(), surface=Outline(clean, 0.0)))
    print(f'bumpy head: roughness {roughness(noisy_arm):.3f} (noiseless '
          f"{roughness(clean_arm):.3f}), arm off the noiseless fit's by at most "
          f'{np.abs(noisy_arm - clean_arm).max() * 1e3:.3f} mm')
    assert roughness(noisy_arm) <= 3.0
    assert np.abs(noisy_arm - clean_arm).max() < 2e-3
