# @package _global_
# Tiny: everything runs in seconds (tests, quickstart). Small kitchens, 64x64 images, short rollouts.
profile_name: tiny
env:
  width: 64
  height: 64
  kitchen_size: tiny
demo:
  steps: 12
  strip_frames: 4
  view_height: 128
bench:
  steps: 20
  processes: 2
  resolutions: [64]
  physics_steps: 200
