# @package perception.depth_noise
# No depth noise (training, and the default evaluation).
enabled: false
multiplier: 1.0
