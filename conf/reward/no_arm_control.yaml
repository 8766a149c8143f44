# Reward ablation (paper appendix): the original reward with one group of terms switched off.
use_hand_to_source: false  # row 'arm control: no': no distance shaping
use_source_to_destination: false
