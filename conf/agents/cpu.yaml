# @package agents
# The paper's main table, rows 1-8, trained, shipped and evaluated on profile=cpu (2 cores).
# Trainer: staged imitation of the privileged expert, two rows a model: <model>-bc, behaviour cloning (the expert
# drives; 160k frames), then <model>, DAgger at a constant beta of 0.5 (the student's own sampled action executed
# half the time, the expert's labels for every state; 40k frames) from the first stage's shipped policy (`after`).
# Measured on m-VOLE (GT): BC alone SR 26.7%, then the DAgger stage 37.0% (docs/training.md); DAgger learns
# from the expert's labels after the student's deviations, which go on from the arm's state (resume_arm_phase).
# `objdis agents run` goes down the rows: train-policy (resume=true; a finished run is skipped), the fp16
# policy.pt copied once to ship_dir/<row>.pt, eval of that shipped file on the fixed test subset (skipped
# when done for the same file and tasks), then the table in ship_dir/README.md. agents.only=[row,...] picks rows.
# The keys and their defaults, this file's (objdis.experiments.agents.AgentsSettings): profile cpu; ship_dir
# docs/results/cpu, the weights behind the reported numbers (in git), results.csv, README.md's table; every row
# trained; the same tasks for every row: 300 of the 1,110 test tasks, drawn by seed 0, 2 workers (agents.eval).
# agents.only=[row,...]: those rows only (null: every row, in this order); agents.train=false: no training (rows
# not trained yet are skipped); agents.evaluate=false: trained and shipped, not evaluated (a stage measured on val).
out: ${out_dir}/agents/cpu    # the eval run folders (<out>/<row>/eval-*/), out of git
query_table: docs/results/cpu/query-features.pt  # every row's query features (96 x 512, fp16): the query trunk
                              # of the cpu recipe's 3-epoch segmenter (sha256 c4f8302322bc..., in git history up to
                              # 2026-12-23) on the query bank, the table 16 of the shipped policies hold
mask_segmenter: docs/results/cpu/segmenter-lite0.pt  # the predicted-mask rows' masks from this shipped file
                              # (their query features stay the table's, as their GT-mask parents learnt them)
mask_segmenter_from: outputs/train-seg/cpu-lite0/best.pt  # the trained file it is shipped from once: the
                              # ImageNet-pretrained Lite0 segmenter (make seg-lite0) at its best val epoch (21 of 30),
                              # its thresholds chosen on val: eval-seg's, then per role by mask_operating_point
                              # record=true (source presence 0.1 / pixel 0.9, destination 0.9 / 0.9; Makefile agents-cpu).
                              # Until 2026-12-24 the rows read segmenter-masks-15ep.pt (the from-scratch ResNet18 at
                              # 15 epochs, sha256 in the rows' old records; in git history)
category_segmenter: docs/results/cpu/segmenter-category.pt  # the segmentation table's category arm reads this
                              # shipped file (written once by objdis experiment table_segmentation)
category_segmenter_from: outputs/train-seg/cpu-category/model.pt  # from this trained one (Makefile reproduce-cpu:
                              # train-seg train_seg.condition=category, eval-seg, mask_operating_point record=true)
recipes:                      # name -> train-policy overrides several rows share (a row's recipe, before its train)
  dagger-mix40k:              # the second stage: DAgger at a constant beta of 0.5, 40k frames
    [trainer=dagger, train_policy.frames=40960, train_policy.imitation.beta_start=0.5,
     train_policy.imitation.forcing_frames=100000000, train_policy.imitation.expert_envs=0]
  ppo-finetune40k:            # the reward ablation: PPO fine-tuning, 40k frames, the first 10k critic only
    [trainer=ppo, train_policy.frames=40000, train_policy.critic_warmup_frames=10000]
  ppo-finetune160k:           # issue 39's imitation-gap protocol, one rule for every row it is applied to:
                              # PPO 160k frames after imitation (4x the ablation's), the first 10k critic only
    [trainer=ppo, train_policy.frames=163840, train_policy.critic_warmup_frames=10000]
rows:                         # name -> paper_row (1-8, the paper's main table), train (train-policy overrides)
  mvole-gt-bc:                # or policy (random | expert: eval only); after: the row it goes on from;
                              # recipe: a recipe's overrides, put before the row's train
    train: [model=mvole, mask=gt, trainer=bc]
    note: "behaviour cloning alone, 160k frames; signed location vector (cpu profile)"
  mvole-gt:
    paper_row: 8
    after: mvole-gt-bc
    recipe: dagger-mix40k
    train: [model=mvole, mask=gt, "train_policy.out=${out_dir}/train-policy/cpu/mvole-gt-bc-mix40k"]
    note: "imitation (BC 160k, then DAgger at beta 0.5, 40k), not PPO; signed location vector (cpu profile)"
  armpointnav-gt-bc:
    train: [model=armpointnav, mask=gt, trainer=bc]
    note: "behaviour cloning alone, 160k frames; signed GT target vector (cpu profile)"
  armpointnav-gt:
    paper_row: 7
    after: armpointnav-gt-bc
    recipe: dagger-mix40k
    train: [model=armpointnav, mask=gt, "train_policy.out=${out_dir}/train-policy/cpu/armpointnav-gt-bc-mix40k"]
    note: "imitation (BC 160k, then DAgger at beta 0.5, 40k), not PPO; signed GT target vector (cpu profile)"
  locmdm-gt-bc:
    train: [model=locmdm, mask=gt, trainer=bc]
    note: "behaviour cloning alone, 160k frames"
  locmdm-gt:
    paper_row: 6
    after: locmdm-gt-bc
    recipe: dagger-mix40k
    train: [model=locmdm, mask=gt, "train_policy.out=${out_dir}/train-policy/cpu/locmdm-gt-bc-mix40k"]
    note: "imitation (BC 160k, then DAgger at beta 0.5, 40k), not PPO"
  mdm-gt-bc:
    train: [model=mdm, mask=gt, trainer=bc]
    note: "behaviour cloning alone, 160k frames"
  mdm-gt:
    paper_row: 5
    after: mdm-gt-bc
    recipe: dagger-mix40k
    train: [model=mdm, mask=gt, "train_policy.out=${out_dir}/train-policy/cpu/mdm-gt-bc-mix40k"]
    note: "imitation (BC 160k, then DAgger at beta 0.5, 40k), not PPO"
  nomask-bc:
    train: [model=nomask, mask=gt, trainer=bc]  # no mask input: the masks setting only feeds the labels' env
    note: "behaviour cloning alone, 160k frames"
  nomask:
    paper_row: 1
    after: nomask-bc
    recipe: dagger-mix40k
    train: [model=nomask, mask=gt, "train_policy.out=${out_dir}/train-policy/cpu/nomask-bc-mix40k"]
    note: "imitation (BC 160k, then DAgger at beta 0.5, 40k), not PPO"
  mvole-pred:                 # the three predicted rows: their masks cut behind the arm (perception.arm_occlusion, on
                              # by default from 2026-12-25; the rows before read the arm's depth there, their
                              # records in git history)
    paper_row: 4
    after: mvole-gt
    recipe: dagger-mix40k
    train: [model=mvole, mask=pred, "train_policy.out=${out_dir}/train-policy/cpu/mvole-pred-lite0-armcut-mix40k"]
    note: "fine-tuned from mvole-gt with the Lite0 segmenter's masks, cut where the arm hides the object: DAgger at beta 0.5, 40k frames (cpu profile; the paper trains from scratch)"
  locmdm-pred:
    paper_row: 3
    after: locmdm-gt
    recipe: dagger-mix40k
    train: [model=locmdm, mask=pred, "train_policy.out=${out_dir}/train-policy/cpu/locmdm-pred-lite0-armcut-mix40k"]
    note: "fine-tuned from locmdm-gt with the Lite0 segmenter's masks, cut where the arm hides the object: DAgger at beta 0.5, 40k frames (cpu profile; the paper trains from scratch)"
  mdm-pred:
    paper_row: 2
    after: mdm-gt
    recipe: dagger-mix40k
    train: [model=mdm, mask=pred, "train_policy.out=${out_dir}/train-policy/cpu/mdm-pred-lite0-armcut-mix40k"]
    note: "fine-tuned from mdm-gt with the Lite0 segmenter's masks, cut where the arm hides the object: DAgger at beta 0.5, 40k frames (cpu profile; the paper trains from scratch)"
  mvole-pred-gated:           # beyond the paper: mvole-pred with its predicted masks through the gate (their own depth)
    after: mvole-gt
    recipe: dagger-mix40k
    train: [model=mvole, mask=pred, perception.gate.predicted=true,
            "train_policy.out=${out_dir}/train-policy/cpu/mvole-pred-lite0-mix40k-gated"]
    label: "m-VOLE (predicted mask, gated)"
    note: "beyond the paper: fine-tuned from mvole-gt as mvole-pred is, with the predicted masks through the GT gate's thresholds judged by their own pixels and depth (perception.gate.predicted), in training and in its evaluation"
  mvole-pred-doubt:           # beyond the paper: mvole-pred taught to doubt its masks (issue "m-VOLE with its own eyes")
                              # (trained 2026-12-24: on 150 val tasks PU 11.3, SR 0.0, worse than mvole-pred; not shipped)
    after: mvole-gt
    recipe: dagger-mix40k
    train: [model=mvole, mask=pred, train_policy.false_masks=0.15,
            "train_policy.out=${out_dir}/train-policy/cpu/mvole-pred-lite0-mix40k-doubt"]
    label: "m-VOLE (predicted mask, false masks in training)"
    note: "beyond the paper: fine-tuned from mvole-gt as mvole-pred is, 15% of its training frames' masks another object's in view (train_policy.false_masks); evaluated on clean predicted masks"
  mvole-pred-strict:          # beyond the paper: mvole-pred with the source's masks at a strict operating point
                              # (presence 0.9, pixel 0.95: on 24 val tasks, expert driving, 23% of visible frames
                              # detected and no absent frame marked, against 81% and 9.7% at the file's 0.1 / 0.9):
                              # a wrong mask costs m-VOLE far more than a missing one (the confusion and missing-masks
                              # sweeps), and with the agent driving 54% of the unpicked episodes end on a false lead.
                              # Trained 2026-12-25: on 150 val tasks PU 14.0, SR 0.7 (mvole-pred 25.3 / 1.3): fewer
                              # false leads, far fewer estimates; not shipped (docs/benchmarks.md)
    after: mvole-gt
    recipe: dagger-mix40k
    train: [model=mvole, mask=pred, "segmenter.source_thresholds=[0.9,0.95]",
            "train_policy.out=${out_dir}/train-policy/cpu/mvole-pred-lite0-armcut-mix40k-strict"]
    label: "m-VOLE (predicted mask, strict source masks)"
    note: "beyond the paper: fine-tuned from mvole-gt as mvole-pred is, the source's masks at presence 0.9 / pixel 0.95 (segmenter.source_thresholds) instead of the file's 0.1 / 0.9, in training and in its evaluation"
  mvole-pred-mode:            # beyond the paper: mvole-pred with the estimator's mode aggregate, in training and evaluation
                              # (trained 2026-12-24 on the uncut masks: on 150 val tasks no better than mvole-pred, so not
                              # shipped; docs/benchmarks.md; again on the masks cut behind the arm from 2026-12-25)
    after: mvole-gt
    recipe: dagger-mix40k
    train: [model=mvole, mask=pred, perception.locator.weighting=mode,
            "train_policy.out=${out_dir}/train-policy/cpu/mvole-pred-lite0-armcut-mix40k-mode"]
    label: "m-VOLE (predicted mask, mode aggregate)"
    note: "beyond the paper: fine-tuned from mvole-gt as mvole-pred is, the estimate the densest 0.3 m cluster of the masked points (perception.locator.weighting=mode) instead of their count-weighted mean, in training and in its evaluation"
  mvole-pred-forget:          # beyond the paper: mvole-pred with the estimator's negative evidence, in training and
                              # evaluation (at evaluation only, 2026-12-25: on 150 val tasks PU 27.3, SR 1.3, no gain).
                              # Trained 2026-12-25: on 150 val tasks PU 26.0, SR 1.3: the false leads go (61% of the
                              # unpicked end with the estimate right), the pickups do not come; not shipped
    after: mvole-gt
    recipe: dagger-mix40k
    train: [model=mvole, mask=pred, perception.locator.forget_after=3,
            "train_policy.out=${out_dir}/train-policy/cpu/mvole-pred-lite0-armcut-mix40k-forget"]
    label: "m-VOLE (predicted mask, forgetting unfound estimates)"
    note: "beyond the paper: fine-tuned from mvole-gt as mvole-pred is, an estimate whose place is in clear view within 1 m and unmarked for 3 steps in a row forgotten (perception.locator.forget_after=3), in training and in its evaluation"
  mvole-pred-confirm:         # beyond the paper: mvole-pred with an estimate born only on two agreeing frames, in
                              # training and evaluation (at evaluation only, 2026-12-25: on 150 val tasks PU 26.0,
                              # SR 4.0 [1.8, 8.5] against 1.3 [0.4, 4.7]); not trained yet
    after: mvole-gt
    recipe: dagger-mix40k
    train: [model=mvole, mask=pred, perception.locator.confirm_frames=2,
            "train_policy.out=${out_dir}/train-policy/cpu/mvole-pred-lite0-armcut-mix40k-confirm"]
    label: "m-VOLE (predicted mask, estimates confirmed)"
    note: "beyond the paper: fine-tuned from mvole-gt as mvole-pred is, an estimate born only once two masked frames agree within 0.3 m (perception.locator.confirm_frames=2), in training and in its evaluation"
  mdm-gt-ppo160k:             # issue 39, suspect 1 (the imitation gap): PPO after imitation, 4x the reward ablation's
    after: mdm-gt             # 40k, so the student may leave the expert's strategy for its own (the original's reward)
    recipe: ppo-finetune160k
    train: [model=mdm, mask=gt, "train_policy.out=${out_dir}/train-policy/cpu/mdm-gt-ppo160k"]
    label: "MDM (GT mask, + PPO 160k)"
    note: "issue 39's imitation-gap suspect: PPO 160k frames from mdm-gt (10k critic only), the full reward"
  locmdm-gt-ppo160k:          # issue 39, suspect 1 on Loc-MDM: the protocol of mdm-gt-ppo160k (one rule for both)
    after: locmdm-gt
    recipe: ppo-finetune160k
    train: [model=locmdm, mask=gt, "train_policy.out=${out_dir}/train-policy/cpu/locmdm-gt-ppo160k"]
    label: "Loc-MDM (GT mask, + PPO 160k)"
    note: "issue 39's imitation-gap suspect on Loc-MDM: PPO 160k frames from locmdm-gt (10k critic only), the full reward"
  mvole-gt-ppo160k:           # issue 39's one rule for all rows: m-VOLE (GT) under the baselines' PPO 160k protocol
    after: mvole-gt
    recipe: ppo-finetune160k
    train: [model=mvole, mask=gt, "train_policy.out=${out_dir}/train-policy/cpu/mvole-gt-ppo160k"]
    label: "m-VOLE (GT mask, + PPO 160k)"
    note: "issue 39's one rule: PPO 160k frames from mvole-gt (10k critic only), the full reward, as the baselines' rows"
  mdm-gt-mask3-bc:            # issue 39, suspect 2 (the input): the mask channel at 192 px (model.mask_scale=3)
    train: [model=mdm, mask=gt, trainer=bc, model.mask_scale=3,
            "train_policy.out=${out_dir}/train-policy/cpu/mdm-gt-mask3-bc"]
    label: "MDM (GT mask at 192 px, BC)"
    note: "issue 39's input suspect: behaviour cloning 160k frames, the mask at 3x the image's 64 px as 9 channels"
  mdm-gt-mask3:
    after: mdm-gt-mask3-bc
    recipe: dagger-mix40k
    train: [model=mdm, mask=gt, model.mask_scale=3,
            "train_policy.out=${out_dir}/train-policy/cpu/mdm-gt-mask3-bc-mix40k"]
    label: "MDM (GT mask at 192 px)"
    note: "issue 39's input suspect: mdm-gt's protocol (BC 160k, DAgger at beta 0.5, 40k) with the mask at 192 px"
  mvole-pred-bc:              # the original's route: predicted masks from the start of imitation (160k frames of BC)
                              # (trained 2026-12-24 with mvole-pred-own: on 150 val tasks PU 28.0, SR 3.3, against
                              # mvole-pred's 27.3 / 4.0: no gain, so not shipped; docs/benchmarks.md)
    train: [model=mvole, mask=pred, trainer=bc, "train_policy.out=${out_dir}/train-policy/cpu/mvole-pred-lite0-bc"]
    note: "the original's route: behaviour cloning on the Lite0 segmenter's masks from the start, 160k frames"
  mvole-pred-own:
    after: mvole-pred-bc
    recipe: dagger-mix40k
    train: [model=mvole, mask=pred, "train_policy.out=${out_dir}/train-policy/cpu/mvole-pred-lite0-bc-mix40k"]
    label: "m-VOLE (predicted mask, trained on them from the start)"
    note: "the original's route: BC 160k then DAgger at beta 0.5, 40k, on predicted masks throughout (mvole-pred: on GT masks first)"
  mvole-gt-nogate:            # beyond the paper (an improvement behind config, not a paper row): the GT-mask gate off
    after: mvole-gt-bc
    recipe: dagger-mix40k
    train: [model=mvole, mask=gt, perception.gate.enabled=false,
            "train_policy.out=${out_dir}/train-policy/cpu/mvole-gt-bc-mix40k-nogate"]
    label: "m-VOLE (GT mask, no gate)"
    note: "beyond the paper: BC 160k (gated), then DAgger 40k at beta 0.5 with the GT-mask gate off (the mask not zeroed beyond 1.5 m or under 20 px), in training and in its evaluation"
  mvole-gt-zs:                # the zero-shot table: trained on 6 categories only (env.categories), its own run folder
    train: [model=mvole, mask=gt, trainer=bc, "env.categories=[Apple,Bread,Tomato,Lettuce,Pot,Mug]",
            "train_policy.out=${out_dir}/train-policy/cpu/mvole-gt-bc-zs"]
    note: "zero-shot: trained on Apple, Bread, Tomato, Lettuce, Pot, Mug; GT masks (the paper: predicted)"
  locmdm-gt-zs:
    train: [model=locmdm, mask=gt, trainer=bc, "env.categories=[Apple,Bread,Tomato,Lettuce,Pot,Mug]",
            "train_policy.out=${out_dir}/train-policy/cpu/locmdm-gt-bc-zs"]
    note: "zero-shot: trained on Apple, Bread, Tomato, Lettuce, Pot, Mug; GT masks (the paper: predicted)"
  mvole-gt-ppo:               # the reward ablation: PPO fine-tuning of mvole-gt with each reward (the control: original)
    after: mvole-gt
    recipe: ppo-finetune40k
    train: [model=mvole, mask=gt, reward=original, "train_policy.out=${out_dir}/train-policy/cpu/mvole-gt-ppo-original"]
    note: "reward ablation control: PPO 40k frames from mvole-gt (10k critic only), the full reward"
  mvole-gt-ppo-no-exploration:
    after: mvole-gt
    recipe: ppo-finetune40k
    train: [model=mvole, mask=gt, reward=no_exploration, "train_policy.out=${out_dir}/train-policy/cpu/mvole-gt-ppo-no_exploration"]
    note: "reward ablation: PPO 40k frames from mvole-gt, no exploration reward"
  mvole-gt-ppo-no-arm-control:
    after: mvole-gt
    recipe: ppo-finetune40k
    train: [model=mvole, mask=gt, reward=no_arm_control, "train_policy.out=${out_dir}/train-policy/cpu/mvole-gt-ppo-no_arm_control"]
    note: "reward ablation: PPO 40k frames from mvole-gt, no arm-control reward"
  mvole-gt-ppo-no-visibility:
    after: mvole-gt
    recipe: ppo-finetune40k
    train: [model=mvole, mask=gt, reward=no_visibility, "train_policy.out=${out_dir}/train-policy/cpu/mvole-gt-ppo-no_visibility"]
    note: "reward ablation: PPO 40k frames from mvole-gt, no object-visibility reward"
  random:
    policy: random
  expert:
    policy: expert
    note: "privileged: knows where every object is"
