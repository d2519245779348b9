# ThickWrap thesis preset: the planar deltoid of the thesis, section 6.6, in the model-file
# schema (thickwrap_ros/model_file.py; README "Parameters"). It is the preset of `validate`
# and of the thesis figures; config/shoulder.yaml, the anatomical one, is the default of the
# node, the launch file, the demo and the commands.
#
# The thesis gives the deltoid without units. They are read as centimetres and converted
# here to metres (x 0.01), which fits the anatomy: a 4.2 x 3.0 cm humeral-head ellipse and
# a 16 cm deltoid. All values are SI (REP 103): metres, radians, seconds, newtons.
#
# Frame (the thesis frame): the ellipse is centred at the origin, O is at the top right,
# the joint centre J lies left of centre. theta is the angle of the humeral axis from the
# downward vertical, positive toward -x (abduction); the insertion lies on the axis
# (insertion_offset 0), as in the thesis.
#
# The node's own settings (frame_id, rrd_path, ...; README "Parameters") may stand beside the
# model; their defaults are those of the parameter table. The file is keyed "/**:" so that it
# applies under any node name and namespace (a file keyed "thickwrap_node:" is ignored by a
# node renamed with -r __node:=...).
/**:
  ros__parameters:
    joint:
      name: shoulder_abduction    # JointState entry that drives the humerus
      centre: [-0.02, 0.0]        # J [m]                                    (thesis (-2.0, 0.0))
      min_angle: -0.2             # valid humerus angle range [rad]
      max_angle: 1.75
      rhythm: 1.0                 # the humerus turns by rhythm * theta about J (thesis: 1)
    surfaces: [humeral_head]
    humeral_head:
      shape: ellipse
      a1: 0.042                   # semi-axis along x [m]                    (thesis 4.2)
      a2: 0.030                   # semi-axis along y [m]                    (thesis 3.0)
    muscles: [deltoid]
    deltoid:
      surface: humeral_head
      origin: [0.0122, 0.0304]    # O on the clavicle [m]                    (thesis (1.22, 3.04))
      insertion_distance: 0.1125  # |JI| along the humeral axis [m]          (thesis 11.25)
      insertion_offset: 0.0       # on the axis, as in the thesis [m]
      profile: deltoid_parabola   # Eq. (6.52), Poisson contraction Eq. (6.54)-(6.55)
      l0: 0.16                    # unstretched centerline length [m]        (thesis 16.0)
      b0: 0.0                     # half-thickness at both ends [m]          (thesis 0.0)
      bmax: 0.03                  # half-thickness at mid-length [m]         (thesis 3.0)
      nu: 0.5                     # Poisson ratio, Eq. (6.54)
      # Hill-type force model (thickwrap_ros/solver/muscle.py): the middle deltoid (DELT2) of
      # Holzbaur, Murray, Delp (2005), Ann Biomed Eng 33:829-840, F_max 1142.6 N, l_opt 0.1078 m,
      # l_TS 0.1095 m, pennation 15 deg, with both lengths scaled by 0.8836 to this planar
      # muscle's length range, as in config/deltoid.yaml.
      max_isometric_force: 1142.6         # [N]
      optimal_fiber_length: 0.09525       # 0.1078 x 0.8836 [m]
      tendon_slack_length: 0.09675        # 0.1095 x 0.8836 [m]
      pennation_angle: 0.2618             # 15 deg [rad]
      max_contraction_velocity: 10.0      # [optimal fibre lengths / s]
      activation_time_constant: 0.015     # [s], De Groote et al. (2016)
      deactivation_time_constant: 0.060   # [s], De Groote et al. (2016)
