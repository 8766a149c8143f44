# @package agents
# The agents pipeline in seconds (tests, make reproduce-tiny): two tiny policies, random and the expert.
profile: tiny
ship_dir: ${out_dir}/agents/tiny/ship
out: ${out_dir}/agents/tiny
eval:
  episodes: 2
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
  mvole-pred:
    paper_row: 4
    train: [model=mvole, mask=pred, trainer=bc, train_policy.frames=32, "init_from=${agents.ship_dir}/mvole-gt.pt"]
  locmdm-pred:
    paper_row: 3
    train: [model=locmdm, mask=pred, trainer=bc, train_policy.frames=32, "init_from=${agents.ship_dir}/locmdm-gt.pt"]
  mdm-pred:
    paper_row: 2
    train: [model=mdm, mask=pred, trainer=bc, train_policy.frames=32, "init_from=${agents.ship_dir}/mdm-gt.pt"]
  mvole-gt-zs:
    train: [model=mvole, mask=gt, trainer=bc, train_policy.frames=32, "env.categories=[Apple,Bread,Tomato,Lettuce,Pot,Mug]",
            "train_policy.out=${out_dir}/train-policy/tiny/mvole-gt-bc-zs"]
  locmdm-gt-zs:
    train: [model=locmdm, mask=gt, trainer=bc, train_policy.frames=32, "env.categories=[Apple,Bread,Tomato,Lettuce,Pot,Mug]",
            "train_policy.out=${out_dir}/train-policy/tiny/locmdm-gt-bc-zs"]
  mvole-gt-ppo:
    train: [model=mvole, mask=gt, trainer=ppo, train_policy.frames=32, reward=original,
            "train_policy.out=${out_dir}/train-policy/tiny/mvole-gt-ppo-original"]
  mvole-gt-ppo-no-exploration:
    train: [model=mvole, mask=gt, trainer=ppo, train_policy.frames=32, reward=no_exploration,
            "train_policy.out=${out_dir}/train-policy/tiny/mvole-gt-ppo-no_exploration"]
  mvole-gt-ppo-no-arm-control:
    train: [model=mvole, mask=gt, trainer=ppo, train_policy.frames=32, reward=no_arm_control,
            "train_policy.out=${out_dir}/train-policy/tiny/mvole-gt-ppo-no_arm_control"]
  mvole-gt-ppo-no-visibility:
    train: [model=mvole, mask=gt, trainer=ppo, train_policy.frames=32, reward=no_visibility,
            "train_policy.out=${out_dir}/train-policy/tiny/mvole-gt-ppo-no_visibility"]
  random:
    policy: random
  expert:
    policy: expert
