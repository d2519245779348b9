# abduction_source: a JointState motion source for the shoulder (SI units: rad, Hz, s).
#
# A file of its own, because the source and thickwrap_node share key names (joint_name,
# min_angle, ...) and a "/**:" file would hand each the other's keys. Keyed "/**:" so that
# it applies under any node name:
#   abduction_source --ros-args --params-file config/abduction_source.yaml
/**:
  ros__parameters:
    joint_name: shoulder_abduction      # name of the published joint
    min_angle: 0.0                      # lowest angle of the cycle [rad]
    max_angle: 1.3962634015954636       # highest angle of the cycle [rad] (80 deg)
    frequency_hz: 0.5                   # abduction cycles per second [Hz]
    rate_hz: 100.0                      # JointState rate [Hz]
    cycles: 0.0                         # cycles to play; 0 runs until interrupted
    # excitation following the cycle, one topic per muscle of config/shoulder.yaml; [] for none
    excitation_topics: [middle_deltoid/excitation, supraspinatus/excitation]
    csv_path: ''                        # CSV to replay instead of the cycle
    excitation_constant: .nan           # a constant excitation instead; .nan (NaN) is off
    bag: ''                             # rosbag2 folder or .mcap to replay instead of the cycle
    topic: ''                           # JointState topic of the bag; '' takes the only one
    loop: false                         # replay the bag again and again, stamps going forward
    wait_for: thickwrap_node            # start once this node subscribes to joint_states
    wait_for_subscriber_s: 10.0         # longest wait for it; then start anyway [s]
    require_subscriber: false           # true: exit 1 instead of starting without it
