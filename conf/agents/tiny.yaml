# @package agents
# The agents pipeline in seconds (tests, make reproduce-tiny): two tiny policies, random and the expert.
profile: tiny
ship_dir: ${out_dir}/agents/tiny/ship
out: ${out_dir}/agents/tiny
only: null
train: true
eval:
  split: test
  episodes: 2
  subset_seed: 0
  workers: 1
rows:
  mvole-gt:
    paper_row: 8
    train: [model=mvole, mask=gt, trainer=bc, train_policy.frames=32]
  mdm-gt:
    paper_row: 5
    train: [model=mdm, mask=gt, trainer=bc, train_policy.frames=32]
  locmdm-gt:
    paper_row: 6
    train: [model=locmdm, mask=gt, trainer=bc, train_policy.frames=32]
  nomask:
    paper_row: 1
    train: [model=nomask, mask=gt, trainer=bc, train_policy.frames=32]
  armpointnav-gt:
    paper_row: 7
    train: [model=armpointnav, mask=gt, trainer=bc, train_policy.frames=32]
  random:
    policy: random
  expert:
    policy: expert
