# ThickWrap anatomical preset: middle deltoid and supraspinatus over one humeral head, in the
# model-file schema (thickwrap_ros/model_file.py). SI units (REP 103): m, rad, N, s.
#
# Frame and angle mapping. The plane is the abduction (coronal) plane of MoBL-ARMS 4.1 (Saul et
# al. 2015, after Holzbaur et al. 2005) with elv_angle = 0 and shoulder rotation 0, in the
# scapula: O, J and the humeral head (wrap ellipse, centred at the origin) are fixed in it.
# +y is cranial; with the arm hanging, -x is lateral. theta, the node's joint angle, is
# MoBL's shoulder_elv: the humerothoracic elevation in the abduction plane, positive toward -x.
# shoulder_elv also turns the scapula upward (MoBL couples the clavicle and scapula to it), so
# the humerus turns against the scapula by only rhythm * theta (joint.rhythm, the
# glenohumeral share; about 2/3, the 2:1 scapulohumeral rhythm of Inman et al. 1944): lengths
# follow l(rhythm * theta) and the moment arms about theta carry the factor rhythm.
# The joint is named shoulder_abduction, as in config/deltoid.yaml, so that the same drivers
# (and abduction_source) drive either preset.
#
# Geometry fitted with python -m thickwrap_ros fit to config/targets/mobl41_delt2.csv and
# mobl41_supsp.csv, the 13 tabulated angles 0-120 deg (thickness bounds from ultrasound,
# attachment boxes from anatomy and the rhythm from shoulder kinematics, each with its source
# in thickwrap_ros/fit.py). From the earlier preset (rhythm 1) with rhythm 0.67 and the
# supraspinatus moved clear of the head (origin [0.097, 0.0697], insertion_distance -0.0293,
# insertion_offset -0.0076), with S = origin,insertion_distance,insertion_offset,b0,bmax,l0,nu:
#   1. --muscle supraspinatus --free S
#   2. --muscle middle_deltoid --free S,humeral_head.a1,humeral_head.a2,joint.centre
#   3. step 1 again
#   4. both muscles: --free S,humeral_head.a1,humeral_head.a2,joint.centre,joint.rhythm
#   5. --muscle middle_deltoid --free S, then again from its result
#   6. --muscle supraspinatus --free S
# The last step, from which fit no longer moves: the deltoid with
# origin,insertion_distance,insertion_offset,bmax and the supraspinatus with
# insertion_distance,insertion_offset. The targets do not determine the other keys: a strand
# clear of the head keeps its lengths when O and I turn together about J, and the deltoid's
# l0, nu and thickness trade against each other (test/test_fit.py checks both muscles).
# Hill parameters unscaled from MoBL-ARMS 4.1:
# DELT2 1103.5 N, l_opt 0.1078 m, l_TS 0.1095 m, pennation 15 deg; SUPSP 499.2 N, 0.0682 m,
# 0.0395 m, 7 deg; v_max 10 l_opt/s; activation 15 ms, deactivation 60 ms (De Groote 2016).
#
# Against MoBL-ARMS 4.1 (goal: moment arm RMS <= 1 mm, length RMS <= 2 mm), measured at the
# 13 tabulated angles / at the 12 midpoints (the model's own values, *_5deg.csv):
#   middle_deltoid  -dl/dtheta RMS 1.33 / 0.92 mm (max 3.35 / 1.63), length RMS 0.32 / 0.31 mm,
#                   passive force at rest 0 N (0 % F_max); wrapped over the head at every angle
#   supraspinatus   -dl/dtheta RMS 0.94 / 0.78 mm (max 2.14 / 1.44), length RMS 0.24 / 0.24 mm,
#                   passive force at rest 5.57 N (1.12 % F_max); the moment arm changes sign
#                   at 102.6 deg, where its line passes through J, from the geometry, not a clamp
# The deltoid's arm goal is met at the midpoints but not at the tabulated angles: MoBL's arm
# rises from 23.5 to 29 mm over 0-20 deg (the largest error, +3.4 mm at 0 deg) and has a kink
# near 70-75 deg that a wrap over one ellipse does not follow. The two muscles pull the shared
# head apart: alone, the deltoid fits to 0.66 mm with the rhythm at 1, while the supraspinatus
# needs a rhythm near 2/3. On the shared head the fit reaches its lever with a wide head
# (a1 28.4 mm, near the wide end of its 18-30 mm bound) and J 8.6 mm from the head centre. The
# supraspinatus runs clear of the head at every angle in this plane (its insertion 4.4 mm above
# the head's top, its origin on the cranial bound of the fossa box): a wrapped supraspinatus
# cannot reach MoBL's 21 mm at 0 deg with the rhythm at 2/3 (about 2/3 of head radius plus
# half-thickness, some 19 mm), so its thickness fields do not act here.
/**:
  ros__parameters:
    joint: {name: shoulder_abduction, centre: [0.006977183951513096, -0.005013146164453851], min_angle: 0.0, max_angle: 2.2, rhythm: 0.6689067781944545}
    surfaces: [humeral_head]
    humeral_head: {shape: ellipse, a1: 0.028416024388183508, a2: 0.01947547661162372}
    muscles: [middle_deltoid, supraspinatus]
    middle_deltoid:
      surface: humeral_head
      origin: [-0.013586515374745013, 0.022954129652858486]
      insertion_distance: 0.16015615438039596
      insertion_offset: 0.004004243670388096
      profile: deltoid_parabola
      l0: 0.19997189087569237
      b0: 0.0030052329085375287
      bmax: 0.012370011511598273
      nu: 0.41404235923032956
      max_isometric_force: 1103.5
      optimal_fiber_length: 0.1078
      tendon_slack_length: 0.1095
      pennation_angle: 0.2618
      max_contraction_velocity: 10.0
      activation_time_constant: 0.015
      deactivation_time_constant: 0.06
    supraspinatus:
      surface: humeral_head
      origin: [0.0999674653274514, 0.06999999999632428]
      insertion_distance: -0.028930807690891857
      insertion_offset: -0.009141663817556777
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
