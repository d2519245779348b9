"""
MuJoCo's spatial tendon over a 3-D muscle's surface: the thin-string reference of checks 3-4.

``tendon_xml(surface, radius, drive, side)`` is the MJCF of a site at the origin O, a wrap
geom (a sphere or a cylinder, of ``radius``: the bone's, or the bone's plus b for an inflated
obstacle) with a side site, and a body on a hinge about the joint axis carrying the
insertion I. MuJoCo's ``ten_J`` is dL/dq; the moment arm here is -dl/dtheta, so r = -ten_J.
Only the string is built here: the caller imports mujoco (a test and ``bench`` dependency).
"""

from __future__ import annotations

from ..solver.spatial.surfaces import Sphere


def _v(v) -> str:
    return ' '.join(f'{float(x):.17g}' for x in v)


def tendon_xml(surface, radius: float, drive, side) -> str:
    """Return the MJCF of the tendon O -> wrap geom (side site at ``side``) -> I."""
    if isinstance(surface, Sphere):
        geom = f'type="sphere" size="{radius:.17g}" pos="{_v(surface.centre)}"'
    else:
        geom = (f'type="cylinder" size="{radius:.17g} 1" pos="{_v(surface.centre)}"'
                f' zaxis="{_v(surface.axis)}"')
    return f"""<mujoco><option gravity="0 0 0"/><worldbody>
      <site name="O" pos="{_v(drive.origin)}"/>
      <geom name="w" {geom} contype="0" conaffinity="0"/>
      <site name="side" pos="{_v(side)}"/>
      <body name="humerus" pos="{_v(drive.centre)}">
        <joint name="q" type="hinge" axis="{_v(drive.axis)}"/>
        <geom type="sphere" size="0.001" mass="1" contype="0" conaffinity="0"/>
        <site name="I" pos="{_v(drive.insertion(0.0) - drive.centre)}"/>
      </body></worldbody>
      <tendon><spatial name="t"><site site="O"/><geom geom="w" sidesite="side"/>
      <site site="I"/></spatial></tendon></mujoco>"""
