# ThickWrap default configuration: the planar deltoid of the thesis, section 6.6.
#
# The thesis gives the deltoid without units. They are read as centimetres and converted
# here to metres (x 0.01), which fits the anatomy: a 4.2 x 3.0 cm humeral-head ellipse and
# a 16 cm deltoid. All values are SI (REP 103): metres, radians, seconds.
#
# Frame (the thesis frame): the ellipse is centred at the origin, O is at the top right,
# the joint centre J lies left of centre. theta is the angle of J->I from the downward
# vertical, positive toward -x (abduction).
#
# This file is the single source of the defaults; the node reads it too.
thickwrap_node:
  ros__parameters:
    joint_name: shoulder_abduction      # JointState entry that drives the humerus
    frame_id: shoulder                  # frame of the contour and marker
    contour_rate_hz: 30.0               # rate of /<muscle>/contour, /<muscle>/marker and the Rerun contour
    rrd_path: deltoid.rrd               # Rerun recording; empty string disables logging
    integrator: auto                    # inner integration: auto | fast (compiled fixed-step RK8) | reference (scipy)
    muscles: [deltoid]                  # one entry per strand; each has a block below
    deltoid:
      a1: 0.042                 # semi-axis of the humeral-head ellipse along x [m]     (thesis 4.2)
      a2: 0.030                 # semi-axis along y [m]                                 (thesis 3.0)
      l0: 0.16                  # unstretched centerline length [m]                     (thesis 16.0)
      b0: 0.0                   # half-thickness at both ends [m]                       (thesis 0.0)
      bmax: 0.03                # half-thickness at mid-length [m]                      (thesis 3.0)
      nu: 0.5                   # Poisson ratio of the lateral contraction, Eq. (6.54)
      origin: [0.0122, 0.0304]  # O on the clavicle [m]                                 (thesis (1.22, 3.04))
      joint_centre: [-0.02, 0.0]  # J, centre of the shoulder joint [m]                 (thesis (-2.0, 0.0))
      joint_to_insertion: 0.1125  # |JI| on the humerus [m]                             (thesis 11.25)
      min_angle: -0.2           # valid humerus angle range [rad]
      max_angle: 1.75
