# @package agents
# Issue 9: the paper's main table, rows 1-8, trained, shipped and evaluated on profile=cpu (2 cores).
# Trainer: behaviour cloning of the privileged expert (trainer=bc; profile=cpu's replay window). Measured on
# m-VOLE (GT): the DAgger stage (trainer=dagger) made the student worse than its teacher-forced self, with or
# without imitation.expert_envs (docs/training.md).
# `objdis agents run` goes down the rows: train-policy (resume=true; a finished run is skipped), the fp16
# policy.pt copied once to ship_dir/<row>.pt, eval of that shipped file on the fixed test subset (skipped
# when done for the same file and tasks), then the table in ship_dir/README.md. agents.only=[row,...] picks rows.
profile: cpu
ship_dir: docs/results/cpu    # the weights behind the reported numbers (in git), results.csv, README.md's table
out: ${out_dir}/agents/cpu    # the eval run folders (<out>/<row>/eval-*/), out of git
only: null                    # null: every row, in this order; or a list of row names
segmenter: docs/results/cpu/segmenter.pt  # shipped once (fp16, < 50 MB) from the trained segmenter.checkpoint
                              # (train-seg + eval-seg profile=cpu): the query features and predicted masks of every row
train: true                   # false: no training (rows that are not trained yet are skipped)
eval:                         # the same tasks for every row: 300 of the 1,110 test tasks, drawn by seed 0
  split: test
  episodes: 300
  subset_seed: 0
  workers: 2
rows:                         # name -> paper_row (1-8, the paper's main table), train (train-policy overrides)
  mvole-gt:                   # or policy (random | expert: eval only); note: what differs from the paper
    paper_row: 8
    train: [model=mvole, mask=gt, trainer=bc]
    note: "behaviour cloning (not PPO); signed location vector (cpu profile)"
  armpointnav-gt:
    paper_row: 7
    train: [model=armpointnav, mask=gt, trainer=bc]
    note: "behaviour cloning (not PPO); signed GT target vector (cpu profile)"
  locmdm-gt:
    paper_row: 6
    train: [model=locmdm, mask=gt, trainer=bc]
    note: "behaviour cloning (not PPO)"
  mdm-gt:
    paper_row: 5
    train: [model=mdm, mask=gt, trainer=bc]
    note: "behaviour cloning (not PPO)"
  nomask:
    paper_row: 1
    train: [model=nomask, mask=gt, trainer=bc]  # no mask input: the masks setting only feeds the labels' env
    note: "behaviour cloning (not PPO)"
  mvole-pred:
    paper_row: 4
    train: [model=mvole, mask=pred, trainer=bc, train_policy.frames=40000,
            "init_from=${agents.ship_dir}/mvole-gt.pt"]
    note: "fine-tuned from mvole-gt with predicted masks, 40k frames (cpu profile; the paper trains from scratch)"
  locmdm-pred:
    paper_row: 3
    train: [model=locmdm, mask=pred, trainer=bc, train_policy.frames=40000,
            "init_from=${agents.ship_dir}/locmdm-gt.pt"]
    note: "fine-tuned from locmdm-gt with predicted masks, 40k frames (cpu profile; the paper trains from scratch)"
  mdm-pred:
    paper_row: 2
    train: [model=mdm, mask=pred, trainer=bc, train_policy.frames=40000,
            "init_from=${agents.ship_dir}/mdm-gt.pt"]
    note: "fine-tuned from mdm-gt with predicted masks, 40k frames (cpu profile; the paper trains from scratch)"
  mvole-gt-zs:                # the zero-shot table: trained on 6 categories only (env.categories), its own run folder
    train: [model=mvole, mask=gt, trainer=bc, "env.categories=[Apple,Bread,Tomato,Lettuce,Pot,Mug]",
            "train_policy.out=${out_dir}/train-policy/cpu/mvole-gt-bc-zs"]
    note: "zero-shot: trained on Apple, Bread, Tomato, Lettuce, Pot, Mug; GT masks (the paper: predicted)"
  locmdm-gt-zs:
    train: [model=locmdm, mask=gt, trainer=bc, "env.categories=[Apple,Bread,Tomato,Lettuce,Pot,Mug]",
            "train_policy.out=${out_dir}/train-policy/cpu/locmdm-gt-bc-zs"]
    note: "zero-shot: trained on Apple, Bread, Tomato, Lettuce, Pot, Mug; GT masks (the paper: predicted)"
  mvole-gt-ppo:               # the reward ablation: PPO fine-tuning of mvole-gt with each reward (the control: original)
    train: [model=mvole, mask=gt, trainer=ppo, train_policy.frames=40000, "init_from=${agents.ship_dir}/mvole-gt.pt",
            train_policy.critic_warmup_frames=10000, reward=original, "train_policy.out=${out_dir}/train-policy/cpu/mvole-gt-ppo-original"]
    note: "reward ablation control: PPO 40k frames from mvole-gt (10k critic only), the full reward"
  mvole-gt-ppo-no-exploration:
    train: [model=mvole, mask=gt, trainer=ppo, train_policy.frames=40000, "init_from=${agents.ship_dir}/mvole-gt.pt",
            train_policy.critic_warmup_frames=10000, reward=no_exploration,
            "train_policy.out=${out_dir}/train-policy/cpu/mvole-gt-ppo-no_exploration"]
    note: "reward ablation: PPO 40k frames from mvole-gt, no exploration reward"
  mvole-gt-ppo-no-arm-control:
    train: [model=mvole, mask=gt, trainer=ppo, train_policy.frames=40000, "init_from=${agents.ship_dir}/mvole-gt.pt",
            train_policy.critic_warmup_frames=10000, reward=no_arm_control,
            "train_policy.out=${out_dir}/train-policy/cpu/mvole-gt-ppo-no_arm_control"]
    note: "reward ablation: PPO 40k frames from mvole-gt, no arm-control reward"
  mvole-gt-ppo-no-visibility:
    train: [model=mvole, mask=gt, trainer=ppo, train_policy.frames=40000, "init_from=${agents.ship_dir}/mvole-gt.pt",
            train_policy.critic_warmup_frames=10000, reward=no_visibility,
            "train_policy.out=${out_dir}/train-policy/cpu/mvole-gt-ppo-no_visibility"]
    note: "reward ablation: PPO 40k frames from mvole-gt, no object-visibility reward"
  random:
    policy: random
  expert:
    policy: expert
    note: "privileged: knows where every object is"
