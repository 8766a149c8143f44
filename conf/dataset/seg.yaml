# Segmentation frames: `objdis gen-dataset dataset=seg` (objdis.data.seg_frames; read by objdis.perception.seg_data):
# gripper-free head-camera frames of the 120 segmentation kitchens (never the task kitchens) with randomised
# placements and looks, and the mask of every task category in view. Paper scale: ~23K images / 116K masks.
# Its keys and their defaults: objdis.data.jobs.SegJob, objdis.data.seg_frames.SegSettings.
defaults:
  - /schema/dataset/seg@_here_  # those defaults (objdis.cli.schema), then this file
  - _self_

out: ${paths.seg}               # output folder: shards/<kitchen>.npz + .json, manifest.json (paths.seg)
kitchen_size: ${env.kitchen_size}
frames_per_kitchen: [240, 50, 50]  # frames per train / val / test kitchen: 19,200 + 1,000 + 1,000 (profile=cpu: fewer)
layouts: 8                      # placement rounds per kitchen (objects moved and settled again each round)
