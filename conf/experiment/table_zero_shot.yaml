# @package _global_
# The paper's zero-shot table: Loc-MDM and m-VOLE trained on Apple, Bread, Tomato, Lettuce, Pot, Mug only
# (env.categories; the segmenter and the query features saw every category), evaluated on test tasks of those
# objects (seen) and of the six others (novel) (objdis experiment table_zero_shot).
experiment:
  name: table_zero_shot
  table: zero_shot
  title: "zero-shot: SR (%)"
sweep:
  name: table_zero_shot
  eval: []              # the agents' profile and test tasks (agents.eval), filtered by object_set
hydra:
  sweeper:
    params:
      eval.agent: locmdm-gt-zs,mvole-gt-zs
      object_set: seen,novel
