"""The trainers' settings (no torch: the config schema builds its defaults from them in every command, torch or
not): the original's PPO, staged imitation, train-policy's run and train-seg's recipe. The trainers
(objdis.train.ppo, imitation, policy_trainer, seg_trainer) read them."""

from __future__ import annotations

from dataclasses import dataclass, field

from objdis.errors import FieldError, at_least, between, one_of, positive
from objdis.perception.seg_data import PairSampling
from objdis.perception.seg_options import BACKBONES, CONDITIONS, QUERY_FUSIONS
from objdis.sim.objects import CATEGORIES

TRAINERS = ("ppo", "bc", "dagger")
PACKAGE_WEIGHTS = "package"  # train_seg.imagenet_weights: the ImageNet Lite0 weights inside the installed wheel


NO_LABEL = -1  # a state the expert has no answer for (an info without expert_action; masked out of the loss)

@dataclass(frozen=True)
class PPOConfig:
    lr: float = 3e-4  # Adam, linearly decayed to 0 over the run when linear_lr_decay
    linear_lr_decay: bool = True
    rollout: int = 128  # steps per env per update
    epochs: int = 4  # passes over each rollout
    minibatches: int = 1  # split over envs (recurrent): each minibatch holds whole env sequences
    gamma: float = 0.99  # discount
    gae_lambda: float = 0.95
    clip: float = 0.1  # the ratio's clip range (1 - clip, 1 + clip), also the value clip
    value_coef: float = 0.5
    entropy_coef: float = 0.01
    clipped_value_loss: bool = True
    normalize_advantages: bool = True
    max_grad_norm: float = 0.5  # clip of the gradients' global norm

    def __post_init__(self):
        at_least(self, 1, "rollout", "epochs", "minibatches")
        at_least(self, 0, "value_coef", "entropy_coef")
        positive(self, "lr", "clip", "max_grad_norm")
        if not 0 < self.gamma <= 1:
            raise FieldError("gamma", f"must be in (0, 1], got {self.gamma!r}")
        between(self, 0, 1, "gae_lambda")
        for key in ("linear_lr_decay", "clipped_value_loss", "normalize_advantages"):
            if not isinstance(getattr(self, key), bool):
                raise FieldError(key, f"must be true or false, got {getattr(self, key)!r}")


@dataclass(frozen=True)
class ImitationConfig:
    forcing_frames: int = 50_000  # dagger: stage 1, the expert's actions executed (beta = beta_start)
    anneal_frames: int = 50_000  # dagger: stage 2, beta falls linearly to 0 over these frames
    beta_start: float = 1.0  # the probability of executing the expert's action in stage 1
    lr: float = 1.0e-3  # Adam, constant (measured on tiny: 3e-4 decayed over the run left the accuracy at the
    # action prior, 0.33, after 30k frames; 1e-3 with replay 8 reached 0.75 in 17k)
    epochs: int = 1  # passes over the rollouts kept
    minibatches: int = 1  # split over envs (whole sequences)
    replay: int = 1  # the last N rollouts are kept (1: the current one only, AllenAct's on-policy way;
    # more: DAgger's aggregated dataset, as a window: more gradient steps per frame collected)
    replay_sample: int | None = None  # rollouts of the window trained on per update (None: all of them)
    greedy: bool = False  # dagger: the student executes its most likely action (not a sample of its policy)
    expert_envs: int = 0  # dagger: the first K envs of every rank execute the expert's action the whole run, so
    # demonstrations stay in every rollout once beta is 0 (a window of the student's own rollouts alone forgot
    # them: measured on the cpu profile, docs/training.md); the recent-success metrics count the other envs

    def __post_init__(self):
        at_least(self, 0, "forcing_frames", "anneal_frames", "expert_envs")
        at_least(self, 1, "epochs", "minibatches", "replay", "replay_sample")
        if not self.lr > 0:
            raise FieldError("lr", f"must be > 0, got {self.lr!r}")
        between(self, 0, 1, "beta_start")


@dataclass(frozen=True)
class TrainPolicySettings:
    out: str  # the run folder: checkpoint.pt, policy.pt, metrics.csv, tb/ (conf: ${out_dir}/train-policy/...)
    trainer: str = "ppo"  # ppo (the paper's) | bc | dagger (imitation of the privileged expert: beyond the paper);
    # trainer=<name> (conf/trainer/)
    frames: int = 20_000_000  # env frames over all ranks (the paper's 20M)
    num_envs: int = 20  # envs per rank (the original's 20)
    workers: int | None = None  # env processes per rank (None: one per env; 0: the envs step in this process)
    seed: int = 0
    device: str = "cpu"  # cpu | cuda
    threads: int | None = None  # torch threads of the update (None: torch's default)
    collect_threads: int | None = 1  # torch threads while the env workers run (1: the cores are theirs)
    overlap_workers: bool = False  # each worker's envs act as soon as they are back, while the other workers
    # still step theirs (inference overlaps the envs; same rows, other random draws than without)
    overlap_update: bool = False  # at beta = 1 (bc; dagger while beta_start is 1) the expert's labels drive the
    # envs, so the next rollout is collected (no policy inference) while the update trains on the last: the same
    # rows, its recurrent states computed after it (objdis.train.overlap); one process (not under torchrun)
    checkpoint_minutes: float = 10.0  # a checkpoint this often (and at the end)
    max_minutes: float | None = None  # stop (with a checkpoint) after this much wall time; resume=true goes on
    snapshot_frames: int | None = None  # also keep snapshots/policy_<frames>.pt every this many frames (curves)
    resume: bool = False  # continue out from its checkpoint.pt
    init_from: str | None = None  # start from this policy's weights (e.g. PPO after imitation); with resume=true
    # and a checkpoint in out, the run's own checkpoint is continued (it started from these weights)
    critic_warmup_frames: int = 0  # with init_from: frames during which only the critic learns (PIRLNav)
    progress: bool = True  # a progress bar
    false_masks: float = 0.0  # beyond the paper ("learn to doubt"): in training only, with this probability a
    # frame's masks are replaced by another object's in view (the confusion injector, objdis.perception.corruption;
    # empty when none is): false alarms, also on frames where the target is absent, which the privileged expert's
    # labels do not follow. The run header keeps the clean perception: a trained policy is evaluated without them
    ppo: PPOConfig = field(default_factory=PPOConfig)  # the original's PPO (objdis.train.ppo)
    imitation: ImitationConfig = field(default_factory=ImitationConfig)  # trainer=bc | dagger (objdis.train.imitation)

    def __post_init__(self):
        one_of(self, "trainer", TRAINERS)
        one_of(self, "device", ("cpu", "cuda"))
        at_least(self, 1, "frames", "num_envs", "threads", "collect_threads")
        at_least(self, 0, "seed", "critic_warmup_frames", "workers")
        at_least(self, 1, "snapshot_frames")
        between(self, 0.0, 1.0, "false_masks")
        positive(self, "checkpoint_minutes", "max_minutes")


@dataclass(frozen=True)
class SegTrainSettings:
    out: str  # run folder: checkpoint.pt, model.pt, metrics.csv
    data_dir: str  # the segmentation frames (paths.seg)
    queries_dir: str  # the query bank (paths.queries)
    epochs: int = 100  # the paper's 100
    batch_size: int = 8
    lr: float = 1e-4  # Adam, the paper's
    crop: int | None = None  # px of the random square crop of a 224 frame (None: whole frames); plus a random flip
    target_crop_share: float = 0.8  # share of crops placed to contain the target
    negative_share: float = 0.2  # share of pairs whose category is absent from the frame (target: empty mask)
    min_pixels: int = 4  # a positive pair's object covers at least this many pixels at 224
    query_size: int = 224  # px of the query image (the original's 224)
    object_weight: float = 1.0  # cross-entropy weight of the object class (1: the original's plain loss)
    dice_weight: float = 0.0  # > 0: + this x the soft Dice loss of each pair's object probability (not the
    # original's: it scores the overlap whatever the object's size, so small objects count without the object
    # weight's push to mark a blob around them; an absent category's pair asks for no object pixel)
    query_fusion: str = "spatial"  # spatial: the query's layer4 map beside the scene's (the original) | global: its
    # mean | gated: its mean, multiplied in at the bottleneck and gating every skip (beyond the paper)
    condition: str = "query"  # query (an image of the object: the paper's) | category (its index: the detector
    # stand-in of the segmentation ablation, objdis.perception.segmenter)
    query_class_weight: float = 0.0  # > 0: + this x the cross entropy of the query's category from the query
    # trunk's pooled map (a training-only linear head; not the original's: it makes the query trunk tell the
    # 12 categories apart early, which the mask loss alone teaches slowly from scratch)
    queries_per_scene: int = 1  # K > 1: each frame with K queries (its positives, then absent categories) through one
    # scene-trunk pass (not the original's one pair per frame: the same scene must give a different mask for each
    # query, and K pairs cost one scene pass: seg_data.draw_pairs)
    dropout: float = 0.5
    # the trunks: resnet18 (the paper's) | lite0 (EfficientNet-Lite0: objdis.perception.backbone)
    backbone: str = "resnet18"
    imagenet_weights: str | None = None  # ImageNet weights for both trunks: a local torchvision resnet18 state dict
    # (backbone=resnet18), a Lite0 state dict, or "package": the one inside the efficientnet-lite0 wheel (lite0)
    presence_weight: float = 0.0  # > 0: a presence output (the query's object is in the frame or not), trained
    # with this weight x its binary cross entropy; a pair it judges absent gets no mask (beyond the paper)
    hard_negative_share: float = 0.0  # share of negatives that are a category confusable with one in view
    query_similarity: bool = False  # the query compared with the scene in the trunks' pretrained feature spaces
    # (cosine similarity maps into the bottleneck and the presence output: objdis.perception.segmenter; beyond
    # the paper): with frozen ImageNet trunks the matching is there from the first step
    # fine-tuning pretrained trunks (beyond the paper; train_seg.imagenet_weights): with the whole query trunk
    # trained, Lite0's pooled query feature lost its category information within two epochs (the feature probe:
    # 46% -> 10%, chance 8%) and the presence output told present from absent at an AUC of 0.57
    freeze_query_trunk: bool = False  # the query trunk's pretrained network fixed (its 1x1 adapters still learn)
    frozen_bn: bool = False  # the trunks' BatchNorm layers keep their running statistics (eval mode) in training:
    # batches of 8 frames give noisy batch statistics
    trunk_lr_scale: float = 1.0  # the trained trunks' learning rate as a share of lr (the decoder's)
    lr_drop_epoch: int = 0  # > 0: every learning rate x lr_drop_factor from this many epochs on (a step schedule;
    # 0: constant, the paper's Adam)
    lr_drop_factor: float = 0.1
    init_from: str | None = None  # a segmenter file (model.pt, or a shipped one) whose weights start a new run:
    # fine-tuning, e.g. with a larger negative_share (not the original's: it trains from ImageNet weights). Its
    # architecture (condition, query_fusion, dropout) must be this run's; the optimiser and epochs start afresh.
    # A file without a depth input may start a run with one (its depth convolution then starts at zero)
    depth_input: bool = False  # the scene trunk also reads the frame's depth (beyond the paper; a seg dataset made
    # with dataset.depth=true): a zero-initialised stem convolution of the depth (objdis.perception.backbone)
    depth_lr_scale: float = 1.0  # the depth convolution's learning rate as a multiple of lr: a new layer in a
    # fine-tune (init_from) at a dropped rate may learn at the recipe's rate before its drop (e.g. 10 for 3e-5)
    device: str = "cpu"  # cpu | cuda
    threads: int | None = None  # torch threads (None: torch's default)
    seed: int = 0
    checkpoint_minutes: float = 5.0  # a checkpoint this often inside an epoch (and after each)
    val_frames: int | None = 400  # val frames scored after each epoch (None: all)
    resume: bool = False  # continue the run in out from its checkpoint

    def __post_init__(self):
        at_least(self, 1, "epochs", "batch_size", "min_pixels", "threads", "val_frames", "queries_per_scene")
        if self.queries_per_scene > len(CATEGORIES):
            raise FieldError("queries_per_scene", f"must be at most {len(CATEGORIES)} (the categories), "
                                                  f"got {self.queries_per_scene}")
        at_least(self, 0, "seed")
        positive(self, "lr", "object_weight", "checkpoint_minutes")
        at_least(self, 0, "query_class_weight", "dice_weight")
        one_of(self, "query_fusion", QUERY_FUSIONS)
        one_of(self, "condition", CONDITIONS)
        one_of(self, "backbone", BACKBONES)
        at_least(self, 0, "presence_weight")
        between(self, 0, 1, "hard_negative_share")
        positive(self, "trunk_lr_scale", "depth_lr_scale", "lr_drop_factor")
        if self.depth_lr_scale != 1.0 and not self.depth_input:
            raise FieldError("depth_lr_scale", "is the depth convolution's: set train_seg.depth_input=true")
        at_least(self, 0, "lr_drop_epoch")
        if self.freeze_query_trunk and self.condition != "query":
            raise FieldError("freeze_query_trunk", "is for the query trunk; the category model has none")
        if self.imagenet_weights == PACKAGE_WEIGHTS and self.backbone != "lite0":
            raise FieldError("imagenet_weights", f"{PACKAGE_WEIGHTS!r} is the EfficientNet-Lite0 wheel's weights: "
                                                 "set train_seg.backbone=lite0, or give a torchvision resnet18 file")
        if self.condition == "category" and self.query_similarity:
            raise FieldError("query_similarity", "compares a query image with the scene; the category model has none")
        if self.condition == "category" and self.query_class_weight:
            raise FieldError("query_class_weight", "is for the query trunk; the category model has none")
        one_of(self, "device", ("cpu", "cuda"))
        for key in ("crop", "query_size"):
            v = getattr(self, key)
            if v is not None and (v < 32 or v % 32):
                raise FieldError(key, f"must be a multiple of 32 px (the trunk's stride), got {v}")
        between(self, 0, 1, "target_crop_share", "negative_share", "dropout")

    def sampling(self) -> PairSampling:
        return PairSampling(self.crop, self.target_crop_share, self.negative_share, self.min_pixels, self.query_size,
                            self.hard_negative_share)

    def model_keys(self) -> dict:
        """What a checkpoint of these settings must share with them to be resumed."""
        keys = {k: getattr(self, k) for k in ("query_size", "query_fusion", "dropout", "crop", "batch_size",
                                              "seed", "negative_share", "min_pixels", "object_weight")}
        if self.query_class_weight:  # (absent when 0: checkpoints from before the option resume)
            keys["query_class_weight"] = self.query_class_weight
        if self.condition != "query":
            keys["condition"] = self.condition
        if self.queries_per_scene != 1:
            keys["queries_per_scene"] = self.queries_per_scene
        if self.dice_weight:
            keys["dice_weight"] = self.dice_weight
        if self.init_from:
            keys["init_from"] = self.init_from
        for key, default in (("backbone", "resnet18"), ("imagenet_weights", None), ("presence_weight", 0.0),
                             ("query_similarity", False),
                             ("hard_negative_share", 0.0), ("freeze_query_trunk", False), ("frozen_bn", False),
                             ("trunk_lr_scale", 1.0), ("depth_lr_scale", 1.0)):
            if getattr(self, key) != default:
                keys[key] = getattr(self, key)
        return keys


