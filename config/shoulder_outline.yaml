# The shoulder preset (config/shoulder.yaml) with its humeral head given as a measured
# outline instead of the fitted ellipse: config/humeral_head_outline.csv, 90 points of that
# ellipse each moved along its normal by 1 mm RMS, as a segmentation would give them. The
# fit (solver/outline.py) smooths them with the default smoothing (the noise RMS, 1 mm); a
# relative points_file is read from the folder of this file (sweep, fit, process) or the
# package's share directory (the node). Everything else is config/shoulder.yaml's.
/**:
  ros__parameters:
    joint: {name: shoulder_abduction, centre: [0.006977183951513096, -0.005013146164453851], min_angle: 0.0, max_angle: 2.2, rhythm: 0.6689067781944545}
    surfaces: [humeral_head]
    humeral_head: {shape: outline, points_file: humeral_head_outline.csv, smoothing: 0.001}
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
