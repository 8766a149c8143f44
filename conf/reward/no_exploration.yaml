# Reward ablation (paper appendix): the original reward with one group of terms switched off.
use_new_state: false  # the paper's reward ablation, row 'exploration: no'
