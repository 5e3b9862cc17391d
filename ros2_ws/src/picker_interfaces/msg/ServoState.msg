# Published by arm_servo every control step.
std_msgs/Header header
string controller
string phase
string fruit_id
# Rotation error u*theta (rad), camera frame.
float64[] e_omega
# Translation error: [e_u, e_v] (px), depth error (m).
float64[] e_v
# Image-plane error norm (px).
float64 pixel_error
# Depth estimate of the target along the optical axis (m); NaN when unknown.
float64 depth_estimate
# Finite-time controllers: bound on the remaining time to converge (s); NaN otherwise.
float64 time_bound
# Joint velocity command, joint order lift, waist, shoulder, elbow, wrist (m/s, rad/s).
float64[] joint_velocity
