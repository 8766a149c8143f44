# @package _global_
# Paper: the original's settings (224x224, full kitchens); meant for a GPU cluster for training.
profile_name: paper
model:
  image_size: 224       # the policy sees the 224 x 224 frame (the original)
train_policy:
  trainer: ppo          # the paper's: DD-PPO from scratch
  frames: 20000000      # 20M frames
  num_envs: 20          # per rank (the original's 20 per node; 40 for ArmPointNav, MDM-GT, No-Mask)
  device: cuda
  checkpoint_minutes: 10.0
# torchrun --nproc-per-node=<GPUs> --nnodes=<machines> ... objdis train-policy profile=paper model=mvole
