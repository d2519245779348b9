# ThickWrap anatomical preset: middle deltoid and supraspinatus over one humeral head, in the
# model-file schema (thickwrap_ros/model_file.py). SI units (REP 103): m, rad, N, s.
#
# Frame and angle mapping. The plane is the abduction (coronal) plane of MoBL-ARMS 4.1 (Saul et
# al. 2015, after Holzbaur et al. 2005) with elv_angle = 0 and shoulder rotation 0. The humeral
# head (wrap ellipse) is centred at the origin; +y is cranial; with the arm hanging, -x is
# lateral. theta, the node's joint angle, is MoBL's shoulder_elv: the angle of the humeral
# axis from the downward vertical, positive toward -x (elevation in the abduction plane).
# The joint is named shoulder_abduction, as in config/deltoid.yaml, so that the same drivers
# (and abduction_source) drive either preset.
# MoBL's shoulder_elv also moves the clavicle and scapula (scapulohumeral rhythm); here O, J
# and the head are fixed, so the geometry below is the planar model that best reproduces
# MoBL's lengths and moment arms, not a measured anatomy.
#
# Geometry fitted with python -m thickwrap_ros fit to config/targets/mobl41_delt2.csv and
# mobl41_supsp.csv, the 13 tabulated angles 0-120 deg (thickness bounds from ultrasound and
# attachment boxes from anatomy, each with its source in thickwrap_ros/fit.py). The head and
# J were fitted once for both muscles; then each muscle alone on that head with
#   --free origin,insertion_distance,insertion_offset,b0,bmax,l0,nu
# The deltoid's fit ends on four anatomical bounds (insertion_offset at the humeral axis, b0,
# l0, nu) and fit returns to it from a nudged start (test/test_fit.py). The supraspinatus lies
# on the edge where its free segment B -> I vanishes with the arm hanging (its tendon on the
# head up to the greater tubercle): the model has no pose past it, and fit stays where it
# starts. A joint fit of both muscles at once does not move them either.
# Hill parameters unscaled from MoBL-ARMS 4.1:
# DELT2 1103.5 N, l_opt 0.1078 m, l_TS 0.1095 m, pennation 15 deg; SUPSP 499.2 N, 0.0682 m,
# 0.0395 m, 7 deg; v_max 10 l_opt/s; activation 15 ms, deactivation 60 ms (De Groote 2016).
#
# Against MoBL-ARMS 4.1 (goal: moment arm RMS <= 1 mm, length RMS <= 2 mm), measured at the
# 13 tabulated angles / at the 12 midpoints (the model's own values, *_5deg.csv):
#   middle_deltoid  -dl/dtheta RMS 1.88 / 1.52 mm (max 5.06 / 2.99), length RMS 0.50 / 0.52 mm,
#                   passive force at rest 0 N (0 % F_max)
#   supraspinatus   -dl/dtheta RMS 4.79 / 4.75 mm (max 6.88 / 6.88), length RMS 9.49 / 9.56 mm,
#                   passive force at rest 0.64 N (0.13 % F_max); the moment arm changes sign
#                   at 102.3 deg, where the free strand's line passes through J (lift-off
#                   from the head near 25 deg), from the geometry, not a clamp.
# The arm goal is not met. MoBL's arm rises from 23 to 30 mm over 0-35 deg, which a strand
# wrapped over a head fixed about J cannot do (its arm stays near the head's radius): in
# MoBL, shoulder_elv also turns the scapula, which carries O, J and the head (see fit.py).
/**:
  ros__parameters:
    joint: {name: shoulder_abduction, centre: [-2.3825627948853356e-05, 5.208678148337378e-05], min_angle: 0.0, max_angle: 2.2}
    surfaces: [humeral_head]
    humeral_head: {shape: ellipse, a1: 0.021046064369765836, a2: 0.018999896319851804}
    muscles: [middle_deltoid, supraspinatus]
    middle_deltoid:
      surface: humeral_head
      origin: [-0.011038825905500205, 0.026426381743177397]
      insertion_distance: 0.16989343240453228
      insertion_offset: 0.004999999999999999
      profile: deltoid_parabola
      l0: 0.18567000000000003
      b0: 0.003999999999999999
      bmax: 0.012314015979399896
      nu: 0.49999999999999994
      max_isometric_force: 1103.5
      optimal_fiber_length: 0.1078
      tendon_slack_length: 0.1095
      pennation_angle: 0.2618
      max_contraction_velocity: 10.0
      activation_time_constant: 0.015
      deactivation_time_constant: 0.06
    supraspinatus:
      surface: humeral_head
      origin: [0.08993888427096146, 0.04331849028248174]
      insertion_distance: -0.018089982409162767
      insertion_offset: -0.014139554877119317
      profile: deltoid_parabola
      l0: 0.10393412139005535
      b0: 0.0034135627629269553
      bmax: 0.009521404030117085
      nu: 0.3328310933966644
      max_isometric_force: 499.2
      optimal_fiber_length: 0.0682
      tendon_slack_length: 0.0395
      pennation_angle: 0.1222
      max_contraction_velocity: 10.0
      activation_time_constant: 0.015
      deactivation_time_constant: 0.06
