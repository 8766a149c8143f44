# @package _global_
# CPU: the paper's settings scaled to a 2-core machine (later issues scale training here).
profile_name: cpu
