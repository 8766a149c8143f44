# Reward ablation (paper appendix): the original reward with one group of terms switched off.
use_object_observed: false  # row 'object visibility: no'
