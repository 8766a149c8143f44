# @package _global_
# The paper's missing-masks figure: m-VOLE and MDM (GT masks) when each frame's mask is kept with probability
# p (mask_corruption=missing), evaluated on the agents' fixed test subset (objdis ablate sweep=mask_dropout).
sweep:
  name: mask_dropout
  title: missing masks
  x: perception.corruption.p
  series: eval.agent
  metrics: [SR, PU, SRwD]
  eval: [mask_corruption=missing]  # + the agents' profile and test tasks (agents.eval)
  identity: {perception.corruption.p: 1.0}  # every mask kept: the agent's own test evaluation (its record reused)
hydra:
  sweeper:
    params:
      eval.agent: mvole-gt,mdm-gt
      perception.corruption.p: 0.0,0.1,0.3,0.6,0.9,1.0
