# @package _global_
# The paper's category-confusion figure: with probability p the target's mask is another object's
# (mask_corruption=confusion), m-VOLE and MDM with GT masks (objdis ablate sweep=confusion).
sweep:
  name: confusion
  title: category confusion
  x: perception.corruption.p
  series: eval.agent
  metrics: [SR, PU, SRwD]
  eval: [mask_corruption=confusion]  # + the agents' profile and test tasks (agents.eval)
  identity: {perception.corruption.p: 0.0}  # no mask replaced: the agent's own test evaluation (its record reused)
hydra:
  sweeper:
    params:
      eval.agent: mvole-gt,mdm-gt
      perception.corruption.p: 0.0,0.1,0.2,0.3,0.6,0.9
