# @package env
# Exact odometry (training, and the default evaluation): env.motion_noise's default, 0.
