# objdis root config. Every command composes this file with its overrides (objdis <command> key=value ...).
defaults:
  - _self_              # this file first: the groups below, and the profile last of all, override it
  - env: default
  - reward: original
  - dataset: tasks
  - motion_noise: none  # presets: none | locobot (composable with the two below)
  - depth_noise: none   # none | redwood
  - mask_corruption: none  # none | missing | partial | confusion
  - agents: cpu         # objdis agents: the trained rows of the main table (conf/agents/: cpu | tiny | paper)
  - segmenter_model: conditional  # the predicted masks' model: conditional | category (conf/segmenter_model/)
  - object_set: all     # eval's task filter: all | seen | novel (the zero-shot table's objects, conf/object_set/)
  - model: mvole        # the policy: nomask | mdm | locmdm | mvole | armpointnav (conf/model/); mask=gt|pred picks its masks
  - profile: default
  - optional dataset_profile: ${dataset}_${profile}  # e.g. dataset_profile/tasks_tiny.yaml: a profile's dataset sizes

seed: 0                 # seeds env sampling and rollouts
scene: null             # kitchen id: 1-30 task kitchens (train 1-20, val 21-25, test 26-30), 1001-1120 segmentation kitchens
source: null            # source category for demo (null = sampled), e.g. Apple
destination: null       # destination category for demo (null = sampled), e.g. Pot
out_dir: outputs        # run folders go here: <out_dir>/<command>/<time>/, and <command>/latest

paths:                  # every data folder, defined once; the rest of the config refers to ${paths.<name>}
  data: data            # (git-ignored)
  tasks: ${paths.data}/tasks      # the task dataset: gen-dataset dataset=tasks writes it; eval reads it
  queries: ${paths.data}/queries  # the query images: gen-dataset dataset=queries writes them
  seg: ${paths.data}/seg          # the segmentation frames: gen-dataset dataset=seg writes them; train-seg reads them

perception:             # m-VOLE's perception stage (objdis.perception.settings): masks, gate, estimator, corruption
  masks: gt             # gt: the env's instance masks through the gate | predicted: the trained segmenter's
                        # (segmenter.checkpoint) on the gripper-free frame with the episode's query images
  gate:                 # the original's gate on GT masks
    enabled: true
    max_distance: 1.5   # m, horizontal agent-object distance beyond which the mask is zeroed
    min_pixels: 20      # at 224 x 224 (scaled with the image area)
    predicted: false    # true: predicted masks gated too, by their own pixels and depth (beyond the paper)
    corrupted: false    # true: the corrupted masks (perception.corruption) gated so too, after it (beyond the paper)
  locator:              # the object location estimator
    weighting: count    # count: point-count-weighted mean (the original) | recency: (i+1)-weighted (its choice under noise)
                        # | mode: the place marked most (beyond the paper: for predicted masks' false alarms)
    mode_radius_m: 0.3  # weighting=mode: frame means this close (m) count as one place
    signed: false       # false: |hand - estimate| per axis (the original) | true: signed + a validity flag
    min_points: 1       # a frame with fewer masked points is no observation
    restart_m: null     # a frame this far (m) from the aggregate restarts it (the object moved); null: never (the original)
    restart_roles: source  # whose estimate restarts: source (what the arm pushes) | both
  corruption: {}        # set by the mask_corruption group (kind, p)
  depth_noise: {}       # set by the depth_noise group (enabled, multiplier)

demo:
  steps: 200            # episode steps to roll out (the episode ends earlier on success)
  policy: expert        # expert (the privileged planner) | random
  fps: 5                # video frame rate
  strip_frames: 6       # frames in the PNG strip
  view_height: 224      # height of each panel in the video / strip
  render: 224           # px of the robot's camera during the demo (env.width/height are set to it)
  estimate: true        # draw m-VOLE's location estimate of the current target (yellow cross); its masks are
                        # perception.masks (predicted: the segmenter's mask is drawn in its own panel)

eval:
  policy: random        # random | expert; a trained policy: eval.checkpoint or eval.agent (below), which replace it
  split: val            # val | test: the fixed task sets of the dataset
  episodes: null        # null = the whole split (~1,100); N = the first N tasks (or N drawn by subset_seed)
  subset_seed: null     # with episodes: N tasks drawn by this seed, in split order (the test set is stored kitchen
                        # by kitchen: its first 300 hold two of the five test kitchens); curves uses it too
  workers: 2            # processes, one env each
  random_prefix: 0      # K uniform random actions first, then the policy takes over (K more steps allowed):
                        # how well the expert recovers from states a learner leaves
  expert_noise: 0.0     # policy=expert: each action uniformly random with this probability, the expert re-planning
                        # after each: how well its DAgger labels lead back (docs/training.md)
  dataset_dir: ${paths.tasks}  # the task dataset evaluated (set paths.tasks to move it for gen-dataset too)
  checkpoint: null      # a trained policy (train-policy's policy.pt or checkpoint.pt; replaces eval.policy): its
                        # perception settings and render size, except those this command overrides (noise, corruption)
  agent: null           # a row of the agents config (objdis agents): its shipped policy (agents.ship_dir/<row>.pt)
                        # or random / expert; replaces policy and checkpoint
  categories: null      # a list: only the tasks whose source and destination are both of these (zero-shot table)
  sample: true          # a trained policy samples its actions (seeded); false: the most likely action
  videos: 0             # K: the first K tasks also as videos (episode_<k>.mp4: views, mask, estimate, top-down map)
  paths: 0              # K: the first K tasks' true and believed paths on the map (paths.csv, paths_<k>.png)

train_seg:              # objdis train-seg: the conditional segmenter (objdis.train.seg_trainer)
  out: ${out_dir}/train-seg/${profile_name}  # run folder: checkpoint.pt, model.pt, metrics.csv (resume=true continues it)
  data_dir: ${paths.seg}              # the segmentation frames (gen-dataset dataset=seg)
  queries_dir: ${paths.queries}       # the query bank the query images come from (query instances only)
  epochs: 100           # the paper's 100
  batch_size: 8
  lr: 1.0e-4            # Adam, the paper's
  crop: 192             # px of the random square crop of a 224 frame (null: whole frames); plus a random flip
  target_crop_share: 0.8  # share of crops placed to contain the target
  negative_share: 0.2   # share of pairs whose category is absent from the frame (target: empty mask)
  min_pixels: 4         # a positive pair's object covers at least this many pixels at 224
  query_size: 224       # px of the query image (the original's 224)
  object_weight: 1.0    # cross-entropy weight of the object class (1: the original's plain loss)
  dice_weight: 0.0      # > 0: + this x a soft Dice loss per pair (beyond the paper: overlap whatever the size)
  query_fusion: spatial # spatial: the query's layer4 map beside the scene's (the original) | global: its mean
                        # | gated: its mean, multiplied in at the bottleneck and gating every skip (beyond the paper)
  query_class_weight: 0.0  # > 0: + the query trunk's category cross entropy, this weighted (beyond the paper)
  condition: query      # query: an image of the object (the paper's) | category: its index (the detector stand-in)
  queries_per_scene: 1  # K > 1: each frame with K queries through one scene-trunk pass (beyond the paper: the same
                        # scene must give a different mask for each query; the original draws one pair per frame)
  dropout: 0.5
  backbone: resnet18    # the trunks: resnet18 (the paper's) | lite0 (EfficientNet-Lite0 behind 1x1 adapters)
  imagenet_weights: null  # ImageNet weights for both trunks, nothing downloaded: a local torchvision resnet18
                        # state dict (resnet18), a local Lite0 one, or package: the efficientnet-lite0 wheel's (lite0)
  presence_weight: 0.0  # > 0: a presence output (is the query's object in the frame), this weighted in the loss;
                        # a pair it judges absent gets no mask (beyond the paper)
  hard_negative_share: 0.0  # share of absent-query pairs whose category looks like one in view (Pan beside a Pot)
  init_from: null       # a segmenter file (model.pt or a shipped one) whose weights start a new run: fine-tuning
                        # (beyond the paper), e.g. with a larger negative_share; same condition, query_fusion, dropout
  device: cpu           # cpu | cuda
  threads: null         # torch threads (null: torch's default)
  seed: 0
  checkpoint_minutes: 5.0  # a checkpoint this often inside an epoch (and after each)
  val_frames: 400       # val frames scored after each epoch (null: all)
  resume: false         # continue the run in train_seg.out from its checkpoint

policy:                 # what every trained policy reads besides its model's inputs (objdis.policy)
  query_extractor: segmenter  # the frozen query feature: segmenter (the trained segmenter's query trunk,
                        # segmenter.checkpoint) | random (a fixed-seed untrained ResNet18: tests, a control)
  query_segmenter: null # the segmenter file of those features (null: segmenter.checkpoint); set it when a policy's
                        # masks come from another segmenter than its query features (a predicted-mask row fine-tuned
                        # from a GT-mask policy: train_policy.init_from must have the same features)

train_policy:           # objdis train-policy (objdis.train.policy_trainer); model=..., mask=gt|pred, trainer=...
  out: ${out_dir}/train-policy/${profile_name}/${model.name}-${perception.masks}-${train_policy.trainer}
  trainer: ppo          # ppo (the paper's) | bc | dagger (imitation of the privileged expert: beyond the paper)
  frames: 20000000      # env frames (the paper's 20M)
  num_envs: 20          # envs per rank (the original's 20)
  workers: null         # env processes per rank (null: one per env; 0: in this process, no spawn start-up)
  device: cpu           # cpu | cuda
  threads: null         # the update's torch threads (null: torch's default)
  collect_threads: 1    # torch threads while the env workers step (1: leave the cores to them)
  overlap_workers: false  # true: each worker's envs act as soon as they are back, while the others step (inference
                          # overlaps the envs: objdis bench train bench.train_overlap=true times both)
  seed: ${seed}
  checkpoint_minutes: 10.0
  max_minutes: null     # stop with a checkpoint after this much wall time (resume=true goes on)
  snapshot_frames: null # also keep snapshots/policy_<frames>.pt every N frames (for learning curves: objdis curves)
  resume: false         # continue train_policy.out from its checkpoint.pt
  init_from: null       # a policy.pt / checkpoint.pt whose weights start the run (e.g. PPO after dagger)
  critic_warmup_frames: 0  # with init_from and trainer=ppo: frames in which only the critic learns (PIRLNav)
  progress: true
  ppo:                  # the original's PPO
    lr: 3.0e-4
    linear_lr_decay: true
    rollout: 128
    epochs: 4
    minibatches: 1
    gamma: 0.99
    gae_lambda: 0.95
    clip: 0.1
    value_coef: 0.5
    entropy_coef: 0.01
    clipped_value_loss: true
    normalize_advantages: true
    max_grad_norm: 0.5
  imitation:            # trainer=bc | dagger (objdis.train.imitation)
    forcing_frames: 50000  # dagger stage 1: the expert's actions executed (beta = beta_start)
    anneal_frames: 50000  # dagger stage 2: beta falls linearly from beta_start to 0 over these frames
    beta_start: 1.0
    lr: 1.0e-3          # Adam, constant (imitation is not the paper's; measured on tiny, see objdis.train.imitation)
    epochs: 1           # passes over the rollouts kept
    minibatches: 1      # split over envs
    replay: 1           # the last N rollouts kept (1: on-policy, AllenAct's; >1: DAgger's aggregate, as a window)
    replay_sample: null # rollouts of the window trained on per update (null: all)
    greedy: false       # dagger: the student executes its most likely action (false: a sample of its policy)
    expert_envs: 0      # dagger: the first K envs of a rank execute the expert's action the whole run (demonstrations
                        # stay in every rollout after beta is 0); the recent-success metrics count the other envs

curves:                 # objdis curves: the snapshots of train-policy runs evaluated (eval.* sets workers, dataset)
  runs: []              # run folders (train_policy.out of each)
  labels: null          # one per run (null: the folder names)
  split: test
  episodes: 50          # the first N tasks of the split (N drawn by eval.subset_seed when set), the same for every snapshot
  title: learning curves

report:                 # objdis report: the experiments' and sweeps' results in out_dir as one Markdown report
  dir: ${out_dir}/report  # report.md and each result's folder (results.csv, pictures) copied beside it
  title: objdis results
  names: []             # experiments / sweeps in this order (empty: every folder of out_dir with a results.csv,
                        # in the paper's order)
  readings: null        # a Markdown file of readings: an introduction, then "## <name>" sections under each table
  earlier: null         # an earlier report's folder (e.g. docs/results/cpu/report): names with no results in
                        # out_dir are taken from it, and their sections say so

segmenter:              # the trained segmenter that predicted masks and eval-seg use
  checkpoint: ${train_seg.out}/model.pt
  device: cpu           # cpu | cuda

eval_seg:               # objdis eval-seg: the segmenter on the seg test split and on ObjDis test-episode frames
  split: test           # val | test: the segmentation split scored
  frames: null          # null = every frame of the split
  episodes: 40          # ObjDis test tasks run by the expert whose frames are scored (0: skip)
  dataset_dir: ${paths.tasks}
  min_pixels: 20        # ObjDis frames count when the target has >= this many px at 224 (the original's gate)
  seed: 0
  threshold: null       # the object probability a pixel needs (null: the model file's, else 0.5 = the argmax)
  choose_threshold: true  # first pick it on the val split (best mean IoU) and record it in the model file
  val_frames: 400       # val frames the choice is made on

bench:
  steps: 200            # env steps timed per measurement
  processes: 2          # N for the multi-process measurement (one renderer per process)
  resolutions: [224, 128]
  physics_steps: 2000   # raw mj_step calls timed
  train_updates: 1      # bench train: updates timed after the first, each round (env-only: as many rollouts)
  train_rounds: 3       # bench train: rounds of env only then training, alternating (the ratio: their median;
                        # this machine's speed drifts over minutes, so each ratio compares neighbours)
  train_overlap: false  # bench train: also time train_policy.overlap_workers=true in each round
