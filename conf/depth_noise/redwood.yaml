# @package perception.depth_noise
# Redwood depth noise (Choi et al. 2015) on the policy's depth input: pixel jitter, disparity noise x multiplier
# (perception.depth_noise.multiplier, 1 by default), 1/8 disparity quantisation, no return beyond 10 m
# (objdis.perception.depth_noise). The estimator reads clean depth.
enabled: true
