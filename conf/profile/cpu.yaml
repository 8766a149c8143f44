# @package _global_
# CPU: the paper's settings scaled to a 2-core machine (later issues scale training here).
profile_name: cpu
train_seg:              # sized with gen-dataset dataset=seg (8,000 train frames) to about an hour in all
  epochs: 5             # ~9 min an epoch at 15 pairs/s on 2 cores
  crop: 128             # crops of the 224 frame: objects keep their 224 size, a third of the compute
  query_size: 96
  query_fusion: global  # crops and whole frames then see the same query input
  threads: 2
