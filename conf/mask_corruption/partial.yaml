# @package perception.corruption
# Partial masks: each mask pixel is kept with probability p (the paper's p in {.1, .3, .6, .9, 1}).
kind: partial
p: 0.6
