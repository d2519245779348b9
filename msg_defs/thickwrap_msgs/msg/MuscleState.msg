# Per-sample state of one thick muscle strand. SI units (REP 103).
uint8 OK=0
uint8 OUT_OF_RANGE=1
uint8 SOLVER_FAILED=2
uint8 BAD_INPUT=3

std_msgs/Header header         # stamp copied from the input JointState
string name                    # muscle name from the config

float64 length                 # centerline length l = l0 (1 + strain) [m]
float64 length_rate            # dl/dt = -moment_arm * joint velocity [m/s]
float64 moment_arm             # -dl/dtheta, power-consistent [m]
float64 line_of_action_moment_arm  # distance from the joint centre to the free line B->I [m]
float64 strain                 # longitudinal strain epsilon [-]
float64 activation             # cached activation input (excitation), 0..1 [-]
float64 activation_state       # activation after first-order dynamics, 0..1 [-]
float64 force                  # Hill muscle force along the tendon [N]
float64 passive_force          # passive part of force [N]
float64 torque                 # joint torque = force * moment_arm, positive abducts [N m]
float64 normalized_fiber_length  # fibre length / optimal fibre length [-]
bool in_contact                # true when the muscle wraps the surface
float64 wrap_angle             # rotation of the surface normal from A to B [rad]

uint8 status                   # one of the constants above
string status_message          # empty when OK
