# @package _global_
# Paper: the original's settings (224x224, full kitchens); meant for a GPU cluster for training. The policy's
# network and training are the dataclasses' defaults, the paper's: the 224 x 224 image input, DD-PPO from scratch
# for 20M frames, 20 envs per rank (the original's 20 per node; 40 for ArmPointNav, MDM-GT, No-Mask), a checkpoint
# every 10 minutes.
profile_name: paper
train_policy:
  device: cuda
# torchrun --nproc-per-node=<GPUs> --nnodes=<machines> ... objdis train-policy profile=paper model=mvole
