# @package perception.depth_noise
# No depth noise (training, and the default evaluation): DepthNoiseSettings' defaults (objdis.perception.settings).
