# @package env
# LoCoBot motion noise on the odometry at multiplier 1 (the paper's Fig. 5 x axis; env.motion_noise=0.2 for x=0.2):
# the robot moves exactly, its belief pose drifts (objdis.task.motion_noise).
motion_noise: 1.0
