"""
Thick-muscle wrapping in three dimensions over a sphere, a circular and an elliptic cylinder.

The planar method of the thesis (Eq. 6.33-6.51) needs of the wrapping surface only the
contact curve's tangent, normal and curvature. On a convex surface the contact curve of a
frictionless thin strand is a geodesic (Scholz, Sherman, Stavness, Delp, Lee 2015, "A fast
multi-obstacle muscle wrapping method using natural geodesic variations", Multibody System
Dynamics 36:195-219; Simbody's CableSpan and OpenSim's ``Scholz2015GeometryPath`` follow
it). Along a geodesic of arc length u the Darboux frame (tangent t, surface normal n into
the bone, binormal b = t x n) moves by

    t' = kappa_n n,    n' = -kappa_n t + tau_g b,    b' = -tau_g n,

and its osculating plane span{t, n} contains the surface normal, so the strand's thickness
is laid in that plane and the thesis' inner ODE (Eq. 6.47-6.49) runs along the geodesic with
rho = 1/kappa_n and dphi/du = kappa_n (``wrap3d``). The geodesic torsion tau_g tilts the
path of the bead centres Q + r N (r = b/cos(alpha), N the outward normal) off t within the
tangent plane; ``wrap3d`` carries that tilt, which vanishes with tau_g, so that the model is
the thesis' exactly where tau_g = 0 and the inflated obstacle (a thin string on radius R + b)
exactly for constant b on the sphere and the circular cylinder.

Caveat: with b != 0 the exact contact curve is the projection of a geodesic of the offset
surface. It equals a geodesic of the bone where tau_g vanishes or the surface is symmetric:
on the sphere (any great circle), on the circular cylinder (helices project to helices) and
on the elliptic cylinder's cross-section (beta = 0). On an oblique wrap over the elliptic
cylinder the bone geodesic used here is an approximation of that projection; general
ellipsoids are not covered.

Modules, one concept each:

- ``surfaces``: the three surfaces, geodesic shooting, Darboux frame, kappa_n, tau_g, K,
  Jacobi fields, containment, closest point, validated inputs;
- ``drive``: the 3-D joint, insertion I(theta) and dI/dtheta;
- ``geometry``: a surface as the solver sees it, a planar cross-section (the thesis' Frame)
  swept along an axis or a great-circle plane, and its end frames with their derivatives;
- ``wrap3d``: the inner integration along the geodesic (thesis Eq. 6.47-6.49 with the tilt);
- ``constraints3d``: the six end conditions (Eq. 6.33-6.36 and e . b = 0 at both ends) and
  their Jacobian;
- ``solve3d``: the Newton solve, the cold start, the velocity level (Eq. 6.45, 6.51);
- ``free3d``: the free straight strand, its gap, lift-off and touchdown;
- ``tracker3d``: per-angle calls that answer with a status, never an exception;
- ``kernels``: the compiled path (numba through ``solver.jit``), the same algebra as
  ``wrap3d`` and ``constraints3d`` in plain scalars, with the warm step of a wrapped pose;
- ``straight3d``: the free straight strand compiled (``free3d``'s pose, gap and touching
  point), its gap bounded from the last free pose;
- ``loop3d``: the compiled warm update over free strands, lift-off and touchdown, the
  transition located by Brent's method, and the loop over a stream;
- ``fast3d``: a ``Model3D`` as the kernels take it and their results as poses
  (``Tracker3D(model, integrator='fast')``, ``Tracker3D.run``).
"""
