# @package env
# Exact odometry (training, and the default evaluation).
motion_noise: 0.0
