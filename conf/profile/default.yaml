# @package _global_
# The default profile: the paper's sensor settings, full kitchens. Runs on a laptop-class CPU.
profile_name: default
