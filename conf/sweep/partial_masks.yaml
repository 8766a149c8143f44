# @package _global_
# The paper's partial-masks figure: each mask pixel kept with probability p (mask_corruption=partial), m-VOLE and
# MDM with GT masks (objdis ablate sweep=partial_masks).
sweep:
  name: partial_masks
  title: partial masks
  x: perception.corruption.p
  series: eval.agent
  metrics: [SR, PU, SRwD]
  eval: [mask_corruption=partial]  # + the agents' profile and test tasks (agents.eval)
  identity: {perception.corruption.p: 1.0}  # every pixel kept: the agent's own test evaluation (its record reused)
hydra:
  sweeper:
    params:
      eval.agent: mvole-gt,mdm-gt
      perception.corruption.p: 0.1,0.3,0.6,0.9,1.0
