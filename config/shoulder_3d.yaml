# ThickWrap 3-D preset: the middle deltoid over the humeral head as a sphere, out of the plane,
# with the origin and insertion of MoBL-ARMS 4.1's DELT2, in the 3-D model-file schema
# (thickwrap_ros/model/spatial_file.py). SI units (REP 103): m, rad, N, s.
#
# Source: MOBL_ARMS_41.osim (MoBL-ARMS 4.1, Saul et al. 2015) of the repository
# CEINMS-RT/UpperLimbModel at commit 459e2ebbf47acb72b0ecbc59950a2d0a983d28db (file sha256
# 58bacbc1c61d1d42cff9a48b0a9dced9c648893f44adc7d9817cca56441a9fcf), the model of
# config/targets/mobl41_delt2.csv. DELT2's path points, each in its body's frame [m]:
#   DELT2-P1  body humerus   [0.00461, -0.13611, 0.0056]            (the deltoid tuberosity)
#   default   body humerus   [0.006916, -0.060444, 0.027134]        (moves with shoulder_rot
#                                                                     only; here at 0)
#   DELT2-P3  body scapula   [0.00005, 0.00294, 0.02233]
#   DELT2-P4  body scapula   [-0.01078, -0.00034, 0.0062]           (the acromion)
# P1-default (78.7 mm) and P3-P4 (19.7 mm) are rigid segments: only the path from default to
# P3 changes with the joint. So the origin O here is P3 and the insertion I is default: the
# moment arm is MoBL's path's, and MoBL's length is ours plus 98.4 mm of rigid segments.
# (With P4 and P1 as the ends the straight line passes the head on its medial side and the
# strand wraps there at small angles, with a negative arm.)
#   glenohumeral centre J, the humerus frame's origin, in the scapula frame:
#             [-0.00955, -0.034, 0.009] (constant over shoulder_elv, to 5e-17 m)
#   humeral head: WrapSphere DELT_TMAJ_LAT_PEC_CORBhh, body humerus, humerus frame:
#             centre [0.0007, 0, 0.006], radius 0.03 (fixed here at its place at theta = 0;
#             it turns with the humerus in MoBL, 6 mm from J)
# (DELT2 itself wraps over the scapula's ellipsoid Deltoid2 and the humerus' cylinder
# delt2hum; here the head sphere alone carries the wrap, as in config/shoulder.yaml.)
#
# Frame. The model frame has its origin at J and is fixed in the scapula, with the axes of
# the planar presets: +x medial, +y cranial, +z anterior. At shoulder_elv = 0 (elv_angle = 0,
# shoulder_rot = 0, the model assembled) MoBL's scapula and humerus frames are aligned with
# its thorax frame (X anterior, Y up, Z lateral), so a point p of either frame maps to
#   x = -(p_Z - J_Z),  y = p_Y - J_Y,  z = p_X - J_X
# with J as above for a scapula point and J = 0 for a humerus point (its frame's origin is
# J). So O = [-0.01333, 0.03694, 0.0096], I at theta = 0 is [-0.027134, -0.060444, 0.006916]
# and the head centre [-0.006, 0, 0.0007].
#
# Joint. theta is MoBL's shoulder_elv (the humerothoracic elevation in the abduction plane).
# MoBL turns the scapula with it, and the humerus against the scapula is a 3-DOF rotation
# about J; the model file's humerus turns by rhythm * theta about one fixed axis. Axis and
# rhythm are the least-squares fit of that rotation against the humerus' own over
# shoulder_elv = 0, 5, ..., 120 deg (the insertion then lies 4.4 mm RMS from its MoBL path).
# The reference is the humerus' long axis (its frame's -Y) at theta = 0 made perpendicular
# to the axis; I(0) - J is decomposed along reference (insertion_distance),
# reference x axis (insertion_offset) and axis (insertion_axial).
# scripts/mobl_delt2_3d.py computes all of it from the .osim file (opensim 4.6).
#
# Muscle: the thickness profile, nu and the Hill parameters are config/shoulder.yaml's
# middle deltoid (MoBL's DELT2), but for two: l0 is set so that the strain at theta = 0
# equals that preset's (0.0300), and tendon_slack_length is MoBL's 0.1095 m less the
# 0.098408 m of rigid segments that this path leaves out, so that the Hill model sees MoBL's
# fibre length. The strand is shorter than the planar preset's (0.116 m against 0.206 m at
# theta = 0) for the same shortening, so its strain runs down to -0.58 at 120 deg.
/**:
  ros__parameters:
    joint:
      name: shoulder_abduction
      centre: [0.0, 0.0, 0.0]
      axis: [0.3712819825192601, 0.17379927956825986, -0.912109368375373]
      reference: [0.06552574969470973, -0.9847810977174335, -0.16097380440740333]
      min_angle: 0.0
      max_angle: 2.2
      rhythm: 0.841554
    surfaces: [humeral_head]
    humeral_head: {shape: sphere, centre: [-0.006, 0.0, 0.0007], radius: 0.03}
    muscles: [middle_deltoid]
    middle_deltoid:
      surface: humeral_head
      origin: [-0.01333, 0.03694, 0.0096]
      insertion_distance: 0.056632449745080964
      insertion_offset: -0.022523656800006366
      insertion_axial: -0.026887738889872653
      profile: deltoid_parabola
      l0: 0.112167
      b0: 0.0030052329085375287
      bmax: 0.012370011511598273
      nu: 0.41404235923032956
      max_isometric_force: 1103.5
      optimal_fiber_length: 0.1078
      tendon_slack_length: 0.011092
      pennation_angle: 0.2618
      max_contraction_velocity: 10.0
      activation_time_constant: 0.015
      deactivation_time_constant: 0.06
