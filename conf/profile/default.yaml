# @package _global_
# The default profile: the paper's sensor settings, full kitchens (the dataclasses' defaults, profile_name default
# included). Runs on a laptop-class CPU.
