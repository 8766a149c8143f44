# @package _global_
# Tiny: everything runs in seconds (tests, quickstart). Small kitchens, 64x64 images, short rollouts.
profile_name: tiny
env:
  width: 64
  height: 64
  kitchen_size: tiny
demo:
  steps: 200
  strip_frames: 4
  view_height: 128
eval:
  episodes: 4
  workers: 1
bench:
  steps: 20
  processes: 2
  resolutions: [64]
  physics_steps: 200
dataset:
  out: data/${dataset.name}-tiny  # never overwrites the full datasets
  kitchens_per_split: 1         # tasks: kitchens 1, 21, 26; queries: the first segmentation kitchen
  placements_per_category: 6    # tasks: pool size
  start_poses: 20               # tasks: start poses per kitchen
  per_category: 2               # queries: crops per category
  render: 256                   # queries: px of the render a crop is cut from
  workers: 1                    # in-process: no spawn start-up
