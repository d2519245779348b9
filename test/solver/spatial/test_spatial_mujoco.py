"""
Checks 3 and 4 (MuJoCo): the inflated obstacle and the thin limit against MuJoCo's tendons.

A strand of constant half-thickness b without contraction (nu = 0) over a sphere or a
circular cylinder of radius R is exactly a thin string over radius R + b (its centerline is a
geodesic of the inflated surface, ``wrap3d``); b = 0 is the thin string itself. Both are
compared with MuJoCo's spatial tendon wrapped on a sphere or cylinder geom (closed-form
wrapping), oblique wraps included: length to 1e-9 relative, moment arm to 1e-7.

Sign convention: MuJoCo's tendon Jacobian ``ten_J`` is dL/dq; ours, as OpenSim's, is the
moment arm r = -dl/dtheta, so r = -ten_J.
"""

import math

import numpy as np
import pytest
from spatial_cases import oblique_joint, unit

from thickwrap_ros.solver.spatial.solve3d import Model3D
from thickwrap_ros.solver.spatial.surfaces import Cylinder, Sphere
from thickwrap_ros.solver.spatial.tracker3d import Tracker3D
from thickwrap_ros.solver.thickness import constant
from thickwrap_ros.tools.mujoco_tendon import tendon_xml

try:
    import mujoco
except ImportError:  # pragma: no cover - requirements-dev.txt installs it
    pytest.skip('mujoco: pip install -r requirements-dev.txt', allow_module_level=True)

R = 0.03


def mujoco_tendon(surface, radius, drive, side):
    """Return (length, dL/dq) of MuJoCo's tendon at q, with the side site moved if given."""
    m = mujoco.MjModel.from_xml_string(tendon_xml(surface, radius, drive, side))
    d = mujoco.MjData(m)
    k = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, 'side')

    def at(q, side_at=None):
        if side_at is not None:
            m.site_pos[k] = side_at
        d.qpos[0] = q
        mujoco.mj_forward(m, d)
        return float(d.ten_length[0]), float(np.asarray(d.ten_J).reshape(-1)[0])

    return at


SURFACES = {
    'sphere': Sphere([0.0, 0.0, 0.003], R),
    'cylinder_oblique': Cylinder([0.0, 0.0, 0.0], unit([0.2, 0.0, 1.0]), R),
    'cylinder_steep': Cylinder([0.0, 0.004, 0.0], unit([0.0, 0.45, 1.0]), R),
}


@pytest.mark.parametrize('b', [0.0, 0.004])
@pytest.mark.parametrize('name', sorted(SURFACES))
def test_constant_thickness_is_a_thin_string_on_the_inflated_obstacle(name, b):
    surface = SURFACES[name]
    drive = oblique_joint()
    # a cylinder's strand turns counter-clockwise about +z; a sphere's the shorter way round
    hint = None if isinstance(surface, Sphere) else [0.0, 0.0, 1.0]
    tr = Tracker3D(Model3D(surface, constant(b, 0.16), drive, wrap_axis=hint))
    mj = None
    worst_l = worst_r = max_pitch = 0.0
    contacts = set()
    for th in np.arange(-0.2, 2.6, 0.1):
        out = tr.try_update(th)
        assert out.status == 'OK', out.message
        p = out.sample.pose
        # the side site: outside the geom, over the middle of our wrap (MuJoCo wraps on its side)
        mid = 0.5 * (p.z[1] + p.z[2])
        side = surface.centre + 3.0 * R * (math.cos(mid) * p.chart.e1
                                           + math.sin(mid) * p.chart.e2)
        if mj is None:
            mj = mujoco_tendon(surface, R + b, drive, side)
        length, dl_dq = mj(th, side if p.in_contact else None)
        contacts.add(p.in_contact)
        if p.in_contact and p.chart.kind == 0:
            max_pitch = max(max_pitch, abs(p.z[5]))
        worst_l = max(worst_l, abs(p.length / length - 1.0))
        worst_r = max(worst_r, abs(p.moment_arm + dl_dq) / abs(dl_dq))
        assert p.length == pytest.approx(length, rel=1e-9)
        assert p.moment_arm == pytest.approx(-dl_dq, rel=1e-7)
    print(f'{name} b={b}: length {worst_l:.2e}, arm {worst_r:.2e} relative; '
          f'largest pitch tan(beta) {max_pitch:.2f}')
    assert contacts == {True, False}
    if name.startswith('cylinder'):
        assert max_pitch > 0.3  # oblique wraps, where the tilt beta' matters
