# @package _global_
# The paper's depth-noise table: MDM, Loc-MDM and m-VOLE (GT masks, trained without noise) evaluated without and
# with Redwood depth noise on the policy's depth, and the relative drop (objdis experiment table_depth_noise).
experiment:
  name: table_depth_noise
  table: depth_noise
  title: "depth noise: relative SR drop (%)"
sweep:
  name: table_depth_noise
  eval: []              # the agents' profile and test tasks (agents.eval)
  identity: {depth_noise: none}  # no noise: the agent's own test evaluation (its record reused)
hydra:
  sweeper:
    params:
      eval.agent: mdm-gt,locmdm-gt,mvole-gt
      depth_noise: none,redwood
