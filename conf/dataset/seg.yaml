# Segmentation frames: `objdis gen-dataset dataset=seg` (objdis.data.seg_frames; read by objdis.perception.seg_data):
# gripper-free head-camera frames of the 120 segmentation kitchens (never the task kitchens) with randomised
# placements and looks, and the mask of every task category in view. Paper scale: ~23K images / 116K masks.
name: seg                       # which generator runs (tasks | queries | seg)
out: ${paths.seg}               # output folder: shards/<kitchen>.npz + .json, manifest.json (paths.seg)
kitchen_size: ${env.kitchen_size}
kitchens: null                  # segmentation kitchen ids (train 1001-1080, val 1081-1100, test 1101-1120); null = all
kitchens_per_split: null        # or the first N kitchens of each split
workers: 2                      # processes, one kitchen at a time each
frames_per_kitchen: [240, 50, 50]  # frames per train / val / test kitchen: 19,200 + 1,000 + 1,000 (profile=cpu: fewer)
layouts: 8                      # placement rounds per kitchen (objects moved and settled again each round)
size: 224                       # px of a frame (the estimator's and the segmenter's 224)
horizon: 30.0                   # deg, camera pitch (the env's)
move_share: 0.7                 # share of the objects moved in each round
aimed_share: 0.75               # share of frames looking at a random task object (the rest: random spot and heading)
distance: [0.6, 3.0]            # m, camera distance of an aimed frame to its object
aim_jitter_deg: 25.0            # deg, heading error of an aimed frame
settle_seconds: 1.0             # s of physics after each round's placements (what falls over stays fallen)
seed: 0
