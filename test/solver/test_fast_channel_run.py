"""``FastChannel.run`` against the pure channel, sample by sample, across contact changes."""

import dataclasses
import math

import numpy as np
import pytest
from support import assert_same_reading

from thickwrap_ros.model.presets import load_muscles, thesis_config_path
from thickwrap_ros.offline import process as analysis
from thickwrap_ros.solver import jit
from thickwrap_ros.solver.channel import MuscleChannel
from thickwrap_ros.solver.drives import HumerusDrive
from thickwrap_ros.solver.fast_channel import FastChannel
from thickwrap_ros.solver.pose import Model
from thickwrap_ros.solver.surface import Ellipse
from thickwrap_ros.solver.thickness import deltoid_parabola

pytestmark = pytest.mark.skipif(not jit.JIT, reason='the compiled loop needs numba')


def lifting_channel():
    """Return a channel on test_contact's geometry, which lifts off near 87 deg."""
    model = Model(
        Ellipse(0.042, 0.030),
        deltoid_parabola(0.0, 0.01, 0.16, 0.5),
        HumerusDrive((0.01, 0.045), (-0.02, 0.0), 0.1125),
    )
    return MuscleChannel(model, load_muscles(thesis_config_path())[0].hill, -0.2, 1.9)


def trajectory():
    """70 -> 100 -> 70 deg and up again, with the stream's irregular samples mixed in."""
    up = np.radians(np.linspace(70.0, 100.0, 700))
    th = np.concatenate([up, up[::-1], up[:300]])
    n = len(th)
    t = 1.0 + np.arange(n) * 2e-3
    vel = np.gradient(th, t)
    u = 0.5 + 0.4 * np.sin(3.0 * t)
    vel[100:160] = math.nan  # not given: estimated
    t[400] = t[399]  # a repeated stamp
    th[500] = math.nan  # a bad position
    vel[600] = 80.0  # beyond max_joint_velocity
    th[1000] = 2.5  # out of range
    t[1500:] -= 0.5  # the stream restarts (stamps go back)
    u[1200] = math.inf
    return t, th, vel, u


def test_batch_matches_the_channel_across_liftoff_and_touchdown():
    t, th, vel, u = trajectory()
    ref_ch = lifting_channel()
    ref = [
        ref_ch.step(t[k], th[k], None if math.isnan(vel[k]) else vel[k], u[k])
        for k in range(len(t))
    ]
    contact = [r.in_contact for r in ref if r.ok]
    assert True in contact and False in contact  # the trajectory crosses both ways
    assert len(ref_ch.tracker.transitions) >= 2  # lift-off and touchdown
    ch = lifting_channel()
    res = FastChannel(ch).run(t, th, vel, u)
    assert res.compiled.sum() > len(t) // 2  # the wrapped stretches ran compiled
    assert (res.compiled & ~res.in_contact).any()  # and the free ones
    for k, r in enumerate(ref):
        if res.compiled[k]:
            assert r.ok, k
        assert_same_reading(res, k, r)
        assert res.restarted[k] == r.restarted, k
    # the state handed back: the same as the channel's after the last sample
    assert ch.last_t == ref_ch.last_t and ch.activation.a == pytest.approx(
        ref_ch.activation.a, rel=1e-12)
    # the pose of a compiled sample is the tracker's
    k = int(np.flatnonzero(res.compiled)[-1])
    pose, want = res.pose(k), ref[k].pose
    for f in ('s_oa', 'sigma_a', 'sigma_b', 'strain', 'length', 'wrap_angle', 'dlength_dp'):
        assert getattr(pose, f) == pytest.approx(getattr(want, f), rel=1e-12, abs=1e-15), f
    assert pose.e_cb == pytest.approx(want.e_cb, rel=1e-12)
    assert pose.r_b == pytest.approx(want.r_b, rel=1e-12)


def test_process_tables_agree_between_the_paths():
    t, th, vel, u = trajectory()
    base = analysis.settings(thesis_config_path())
    m = base.muscles[0].with_values(bmax=0.01, origin=(0.01, 0.045))
    lifting = dataclasses.replace(m, joint=dataclasses.replace(m.joint, max_angle=1.9))
    # the geometry of lifting_channel
    st = dataclasses.replace(base, muscles=(lifting,))
    arrays = {'time': t, 'position': th, 'velocity': vel, 'excitation': u}
    _, rec, fast = analysis.analyse(arrays, st)
    _, _, slow = analysis.analyse(arrays, st, batch=False)
    assert fast[0].compiled > len(t) // 2 and slow[0].compiled == 0
    a, b = fast[0].columns, slow[0].columns
    for f in b:
        if b[f].dtype.kind == 'f':
            ok = np.abs(a[f] - b[f]) <= 1e-15 + 1e-12 * np.abs(b[f])
            assert np.all(ok | (np.isnan(a[f]) & np.isnan(b[f]))), f
        else:
            assert list(a[f]) == list(b[f]), f
    assert True in a['in_contact'][a['status'] == 0] and False in a['in_contact']
    # the review contours: the same stamps from either path
    assert [c[0] for c in fast[0].contours] == [c[0] for c in slow[0].contours]
    np.testing.assert_allclose(fast[0].contours[-1][1], slow[0].contours[-1][1], rtol=1e-9,
                               atol=1e-15)
