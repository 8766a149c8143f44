# @package _global_
# CPU: the paper's settings scaled to a 2-core machine: the segmenter's training and each policy's take about
# an hour.
profile_name: cpu
train_seg:              # sized with gen-dataset dataset=seg (8,000 train frames) to about an hour in all
  epochs: 3             # ~9-14 min an epoch at 10-15 pairs/s on 2 cores; val IoU by epoch measured 0.05, 0.07,
                        # 0.11, 0.08, 0.10: none better after the third (the agents' query features: 3)
  crop: 128             # crops of the 224 frame: objects keep their 224 size, a third of the compute
  query_size: 96
  query_fusion: global  # crops and whole frames then see the same query input
  lr: 3.0e-4            # from scratch (no ImageNet weights here) 1e-4 learned nothing in an epoch (val IoU 0.001)
  min_pixels: 20        # positives of >= 20 px at 224 (the original's gate): at 4 px the mean target was 0.13% of a crop
  object_weight: 20.0   # the plain loss (1.0) predicted no mask at all after an epoch (val miss rate 100%); 10: IoU 0.001
  threads: 2
perception:
  locator:
    signed: true        # beyond the paper, cpu only: the signed hand-to-estimate vector + a validity flag (the
                        # original's |.| per axis: SR 6% vs 37% signed on the tiny learning signal, docs/training.md)
model:                  # the original's network, its image input cut to 64 px (the render stays 224: the
  image_size: 64        # gate, the estimator and the segmenter read 224; RGB/depth area-averaged, masks max-pooled)
train_policy:           # sized with `objdis bench train profile=cpu` (2 cores): ~75 frames/s (trainer=bc) at a
  trainer: dagger       # 224 render, ~22 min per 100k frames (the render passes and the update dominate)
  frames: 160000        # a cpu row's imitation budget
  num_envs: 8
  workers: 2            # one env process per core (4: no faster, the bench's rounds)
  overlap_workers: true  # each worker's envs act as soon as they are back: training 92.7 against 87.7 frames/s
                         # pooled over the bench's 5 rounds (docs/benchmarks.md)
  overlap_update: true   # at beta 1 the next rollout is collected beside the update: training 75.2 against 62.2
                         # frames/s (3 rounds, docs/benchmarks.md); the same rows
  checkpoint_minutes: 5.0
  snapshot_frames: 20000  # snapshots for the learning curves (objdis curves)
  imitation:
    anneal_frames: 40000
    replay: 48          # DAgger's aggregate as a window of 48 rollouts (49k frames), 8 drawn per update
    replay_sample: 8
    expert_envs: 2      # 2 of the 8 envs keep the expert's action after beta is 0: without them the student's own
                        # success on the train kitchens fell from 20% at beta 0 to 0% 20k frames later (m-VOLE GT)
    minibatches: 2
