"""The commands' own settings (the config's root keys and its demo / eval / bench nodes) as frozen
dataclasses with their ranges, and one checked entry per command: every key a command reads is
typed and range-checked up front, before any work starts (objdis.config.build does the typing).

| node    | dataclass                          | read by                              |
|---------|------------------------------------|--------------------------------------|
| (root)  | RunSettings                        | every command                        |
| paths   | PathsSettings                      | (the other nodes refer to it)        |
| demo    | DemoSettings                       | `objdis demo`                        |
| eval    | EvalSettings                       | `objdis eval`                        |
| bench   | BenchSettings (objdis.cli.bench_settings) | `objdis bench env / perception / train` |
| env     | EnvConfig (+ reward: RewardConfig) | objdis.task.make.env_config          |
| dataset | TasksJob / QueriesJob / SegJob + settings | `objdis gen-dataset` (objdis.data.jobs) |
| train_seg | SegTrainSettings (objdis.train.seg_trainer) | `objdis train-seg`                |
| perception | PerceptionSettings (objdis.perception.settings) | demo, the estimator's users |
| segmenter | SegmenterSettings                | the predicted-mask input, `objdis eval-seg` |
| eval_seg  | EvalSegSettings                  | `objdis eval-seg`                    |
| model     | ModelSpec (objdis.policy.models) | train-policy (eval reads the checkpoint's) |
| policy    | PolicySettings                   | train-policy, eval of trained policies |
| train_policy | TrainPolicySettings (objdis.train.policy_trainer) | `objdis train-policy`     |

The dataclasses are the config's schema: their defaults are the config's (objdis.cli.schema puts them first in
the composition, conf/ overrides them), and their field comments say what each key means.
"""

from __future__ import annotations

from dataclasses import dataclass

from omegaconf import DictConfig

from objdis.cli.bench_settings import BenchSettings
from objdis.config import build
from objdis.errors import FieldError, UserError, at_least, between, one_of
from objdis.sim import scenes
from objdis.sim.objects import CATEGORIES
from objdis.task.env import EnvConfig
from objdis.task.make import MAX_IMAGE_SIDE, check_task_dataset, env_config
from objdis.task.policies import POLICIES

ROOT_KEYS = ("seed", "scene", "source", "destination", "out_dir", "profile_name")
NODES = ("paths", "env", "reward", "dataset", "perception", "demo", "eval", "bench", "train_seg", "segmenter",
         "eval_seg", "model", "policy", "train_policy", "curves", "agents", "report")  # each read by its own builder


@dataclass(frozen=True)
class PathsSettings:
    """Every data folder, defined once (conf/config.yaml's ``paths``, so no defaults here); the other
    nodes refer to them."""

    data: str
    tasks: str
    queries: str
    seg: str


@dataclass(frozen=True)
class RunSettings:
    seed: int = 0  # seeds env sampling and rollouts (numpy needs >= 0)
    scene: int | None = None  # demo's kitchen id: 1-30 task kitchens (train 1-20, val 21-25, test 26-30),
    # 1001-1120 segmentation kitchens (None: sampled)
    source: str | None = None  # demo's source category, e.g. Apple (None: sampled)
    destination: str | None = None  # demo's destination category, e.g. Pot (None: sampled)
    out_dir: str = "outputs"  # run folders go here: <out_dir>/<command>/<time>/, and <command>/latest
    profile_name: str = "default"  # set by the profile (conf/profile/<name>.yaml); names its run folders

    def __post_init__(self):
        at_least(self, 0, "seed")
        if self.scene is not None:
            try:
                scenes.check_scene_id(self.scene)
            except ValueError as e:
                raise FieldError("scene", str(e)) from None
        for role in ("source", "destination"):
            v = getattr(self, role)
            if v is not None and v not in CATEGORIES:
                raise FieldError(role, f"unknown category {v!r}; valid categories: {', '.join(CATEGORIES)}")
        if self.source is not None and self.source == self.destination:
            raise FieldError("destination", f"must differ from the source (both are {self.source!r})")


@dataclass(frozen=True)
class DemoSettings:
    steps: int = 200  # episode steps to roll out (the episode ends earlier on success)
    policy: str = "expert"  # expert (the privileged planner) | random
    fps: int = 5  # video frame rate
    strip_frames: int = 6  # frames in the PNG strip
    view_height: int = 224  # px of each panel in the video / strip (the top-down view renders at this size)
    render: int = 224  # px of the robot's camera in the demo (env.width/height are set to it)
    estimate: bool = True  # draw m-VOLE's location estimate of the current target (yellow cross); its masks are
    # perception.masks (predicted: the segmenter's mask is drawn in its own panel)

    def __post_init__(self):
        one_of(self, "policy", tuple(POLICIES))
        at_least(self, 1, "steps", "fps", "strip_frames")
        between(self, 16, MAX_IMAGE_SIDE, "render", unit=" px")
        between(self, 32, MAX_IMAGE_SIDE, "view_height", unit=" px")


@dataclass(frozen=True)
class EvalSettings:
    dataset_dir: str  # the task dataset whose fixed sets are run (conf: ${paths.tasks})
    policy: str = "random"  # random | expert; a trained policy: checkpoint or agent (below), which replace it
    split: str = "val"  # val | test: the fixed task sets of the dataset
    episodes: int | None = None  # None = the whole split (~1,100); N = the first N tasks (or N drawn by subset_seed)
    subset_seed: int | None = None  # with episodes: N tasks drawn by this seed, in split order (None: the first N;
    # the test set is stored kitchen by kitchen: its first 300 hold two of the five test kitchens); curves uses it too
    workers: int = 2  # processes, one env each
    random_prefix: int = 0  # K uniform random actions first, then the policy takes over (K more steps allowed):
    # how well the expert recovers from states a learner leaves
    expert_noise: float = 0.0  # policy=expert: each action uniformly random with this probability, the expert
    # re-planning after each: how well its DAgger labels lead back (docs/training.md)
    checkpoint: str | None = None  # a trained policy (train-policy's policy.pt / checkpoint.pt): replaces policy;
    # its perception settings and render size, except those this command overrides (noise, corruption, masks)
    agent: str | None = None  # a row of the agents config (objdis agents, agents.rows): its shipped policy
    # (agents.ship_dir/<row>.pt) or random / expert; replaces policy and checkpoint
    categories: tuple[str, ...] | None = None  # only the tasks whose source and destination are both of these
    # (the zero-shot table: object_set=seen|novel)
    sample: bool = True  # a trained policy samples its actions (seeded); false: the most likely action
    videos: int = 0  # the first K tasks also as videos (re-run and drawn: episode_<k>.mp4 with the views, the
    # mask, the estimate and the top-down map)
    paths: int = 0  # the first K tasks' true and believed paths (re-run): paths.csv, paths_<k>.png

    def __post_init__(self):
        one_of(self, "policy", tuple(POLICIES))
        one_of(self, "split", ("val", "test"))
        at_least(self, 1, "episodes", "workers")
        at_least(self, 0, "random_prefix", "subset_seed", "videos", "paths")
        between(self, 0.0, 1.0, "expert_noise")
        if self.categories is not None and (len(set(self.categories)) < 2 or set(self.categories) - set(CATEGORIES)):
            raise FieldError("categories", f"must name >= 2 of {', '.join(CATEGORIES)}, got {list(self.categories)}")


@dataclass(frozen=True)
class SegmenterSettings:
    checkpoint: str  # model.pt of a train-seg run (conf: the segmenter_model group's)
    device: str = "cpu"  # cpu | cuda
    source_thresholds: tuple[float | None, float] | None = None  # [presence, pixel] for the source's masks (None:
    # the file's pair, chosen on val by mask-operating-point record=true; presence null: the model's own rule)
    destination_thresholds: tuple[float | None, float] | None = None  # the same for the destination's

    def __post_init__(self):
        one_of(self, "device", ("cpu", "cuda"))
        for name in ("source_thresholds", "destination_thresholds"):
            pair = getattr(self, name)
            if pair is None:
                continue
            if len(pair) != 2 or pair[1] is None or not all(v is None or 0 < v < 1 for v in pair):
                raise FieldError(name, f"give [presence, pixel], each in (0, 1) (presence may be null), got "
                                       f"{list(pair)}")

    def role_thresholds(self) -> tuple[tuple[str, float | None, float], ...]:
        """The roles whose (presence, pixel) thresholds this overrides, as (role, presence, pixel)."""
        return tuple((role, None if p[0] is None else float(p[0]), float(p[1]))
                     for role, p in (("source", self.source_thresholds), ("destination", self.destination_thresholds))
                     if p is not None)


@dataclass(frozen=True)
class EvalSegSettings:
    dataset_dir: str  # the task dataset whose test tasks give the ObjDis frames
    split: str = "test"  # val | test: the segmentation split scored
    frames: int | None = None  # None = every frame of the split
    episodes: int = 40  # ObjDis test tasks run by the expert whose frames are scored (0: skip)
    min_pixels: int = 20  # ObjDis frames count when the target has >= this many px at 224 (the original's gate)
    seed: int = 0
    threshold: float | None = None  # the object probability a pixel needs (None: the model file's, else 0.5 = the
    # argmax)
    choose_threshold: bool = True  # pick it on the val split first (best mean IoU) and record it in the model file
    val_frames: int | None = 400  # val frames the choice is made on

    def __post_init__(self):
        one_of(self, "split", ("val", "test"))
        at_least(self, 1, "frames", "min_pixels", "val_frames")
        if self.threshold is not None and not 0 < self.threshold < 1:
            raise FieldError("threshold", f"must be in (0, 1), got {self.threshold}")
        at_least(self, 0, "episodes", "seed")


@dataclass(frozen=True)
class PolicySettings:
    query_extractor: str = "segmenter"  # the frozen query feature (objdis.policy.query_features): segmenter (the
    # trained segmenter's query trunk) | random (a fixed-seed untrained ResNet18: tests, a control)
    # | table (a table file written before: query_table)
    query_segmenter: str | None = None  # the features' segmenter file (None: segmenter.checkpoint, the masks'); set
    # it when a policy's masks come from another segmenter than its query features (a predicted-mask row fine-tuned
    # from a GT-mask policy: train_policy.init_from must have the same features)
    query_table: str | None = None  # query_extractor=table: the table file (a cached <queries>/features/<tag>.pt,
    # e.g. docs/results/cpu/query-features.pt: the features of a segmenter no longer kept, with its tag)

    def __post_init__(self):
        one_of(self, "query_extractor", ("segmenter", "random", "table"))
        if self.query_extractor == "table" and not self.query_table:
            raise FieldError("query_table", "policy.query_extractor=table reads this file: set it")


def run_settings(cfg: DictConfig) -> RunSettings:
    """The checked root keys (a root key no builder reads is unknown) and ``paths``."""
    unknown = sorted(k for k in cfg if k not in ROOT_KEYS + NODES)
    if unknown:
        raise UserError(f"{unknown[0]}: unknown key; valid keys: {', '.join(sorted(ROOT_KEYS + NODES))}")
    build(PathsSettings, cfg.get("paths"), "paths")
    return build(RunSettings, {k: cfg[k] for k in ROOT_KEYS if k in cfg}, "")


def perception_settings(cfg: DictConfig):
    """The checked perception node (objdis.perception.settings.PerceptionSettings)."""
    from objdis.perception.settings import PerceptionSettings

    return build(PerceptionSettings, cfg.get("perception"), "perception")


def segmenter_for(cfg: DictConfig, threshold: float | None = None):
    """The trained segmenter of ``segmenter.checkpoint`` (UserError saying how to make one)."""
    from objdis.perception.seg_model import open_segmenter

    s = build(SegmenterSettings, cfg.get("segmenter"), "segmenter")
    if s.device == "cuda":
        import torch

        if not torch.cuda.is_available():
            raise UserError("segmenter.device=cuda but torch sees no CUDA device: use segmenter.device=cpu")
    try:
        return open_segmenter(s.checkpoint, s.device, threshold=threshold, role_thresholds=s.role_thresholds())
    except ValueError as e:
        raise UserError(f"segmenter.checkpoint: {e}") from None


def demo_settings(cfg: DictConfig) -> tuple[RunSettings, DemoSettings]:
    """The checked root, demo and perception settings; the env's config and data folders are checked too."""
    run = run_settings(cfg)
    env_config(cfg)
    perception_settings(cfg)
    return run, build(DemoSettings, cfg.get("demo"), "demo")


def eval_settings(cfg: DictConfig) -> tuple[RunSettings, EvalSettings, EnvConfig]:
    """The checked root, eval and env settings; the dataset is checked against the env's kitchens (from its
    manifest, before any episode), and a ``dataset.out`` that differs from what eval reads is refused
    (it would be ignored)."""
    run = run_settings(cfg)
    ec = env_config(cfg)
    ev = build(EvalSettings, cfg.get("eval"), "eval")
    d = cfg.get("dataset")
    if d is not None and d.get("name") == "tasks" and str(d.get("out")) != ev.dataset_dir:
        raise UserError(f"dataset.out is gen-dataset's output; eval reads eval.dataset_dir ({ev.dataset_dir}): "
                        f"set paths.tasks={d.get('out')} for both")
    check_task_dataset(ev.dataset_dir, ec.kitchen_size, "eval.dataset_dir")
    return run, ev, ec


def bench_settings(cfg: DictConfig) -> tuple[RunSettings, BenchSettings]:
    """The checked root and bench settings and the env's config (whose width and height the bench
    replaces by each of its resolutions, checked here too)."""
    run = run_settings(cfg)
    bench = build(BenchSettings, cfg.get("bench"), "bench")
    env_config(cfg)
    return run, bench


def train_seg_settings(cfg: DictConfig):
    """The checked root and train_seg settings."""
    from objdis.train.settings import SegTrainSettings

    run_settings(cfg)
    return build(SegTrainSettings, cfg.get("train_seg"), "train_seg")


def eval_seg_settings(cfg: DictConfig) -> tuple[RunSettings, SegmenterSettings, EvalSegSettings, EnvConfig]:
    """The checked root, segmenter, eval_seg and env settings (the env runs the ObjDis episodes)."""
    run = run_settings(cfg)
    seg = build(SegmenterSettings, cfg.get("segmenter"), "segmenter")
    ev = build(EvalSegSettings, cfg.get("eval_seg"), "eval_seg")
    ec = env_config(cfg)
    if ev.episodes:
        check_task_dataset(ev.dataset_dir, ec.kitchen_size, "eval_seg.dataset_dir")
    return run, seg, ev, ec


def dataset_settings(cfg: DictConfig) -> tuple:
    """The checked ``dataset`` node: (TasksJob, KitchenSettings, TaskSetSettings) for dataset=tasks,
    (QueriesJob, QuerySettings) for dataset=queries, (SegJob, SegSettings) for dataset=seg."""
    from objdis.cli.schema import dataset_classes
    from objdis.config import build_parts

    name = cfg.dataset.get("name") if "dataset" in cfg else None
    classes = dataset_classes()
    if name not in classes:
        raise UserError(f"unknown dataset {name!r}; use dataset=tasks, dataset=queries or dataset=seg")
    return build_parts(cfg.dataset, "dataset", *classes[name])


def model_spec(cfg: DictConfig):
    """The checked model node; its location vector's length follows perception.locator.signed."""
    from dataclasses import replace

    from objdis.policy.models import ModelSpec

    spec = build(ModelSpec, cfg.get("model"), "model")
    signed = bool(perception_settings(cfg).locator.signed)
    return replace(spec, vector_size=4 if signed else 3)


def query_features(cfg: DictConfig) -> dict:
    """The query-feature table of paths.queries for policy.query_extractor (computed once and cached)."""
    from objdis.policy.query_features import load_or_compute

    p = build(PolicySettings, cfg.get("policy"), "policy")
    seg = (p.query_segmenter or cfg.segmenter.checkpoint) if p.query_extractor == "segmenter" else None
    try:
        return load_or_compute(cfg.paths.queries, p.query_extractor, seg, p.query_table)
    except FileNotFoundError as e:
        raise UserError(f"policy.query_extractor={p.query_extractor}: {e}") from None
    except ValueError as e:
        raise UserError(str(e) if p.query_extractor == "table" else f"paths.queries: {e}") from None


def env_stack(cfg: DictConfig, image_size: int, expert_labels: bool, ec: EnvConfig | None = None,
              mask_size: int | None = None):
    """The policy's env recipe (objdis.train.env_stack.EnvStack) from env, perception, segmenter, paths
    (``mask_size``: the policy's mask, ModelSpec.mask_size; None: image_size)."""
    from objdis.perception.seg_model import check_file
    from objdis.train.env_stack import EnvStack, SegmenterRef

    ec = ec or env_config(cfg)
    per = perception_settings(cfg)
    seg = None
    if per.masks == "predicted":
        s = build(SegmenterSettings, cfg.get("segmenter"), "segmenter")
        try:
            check_file(s.checkpoint)
        except ValueError as e:
            raise UserError(f"perception.masks=predicted needs a segmenter: {e}") from None
        seg = SegmenterRef(s.checkpoint, s.device, role_thresholds=s.role_thresholds())
    if mask_size is not None:
        from objdis.policy.observation import check_mask_size

        try:
            check_mask_size(mask_size, ec.width)
        except ValueError as e:
            raise UserError(str(e)) from None
    return EnvStack(ec, str(cfg.paths.queries), per, image_size, expert_labels, seg,
                    None if mask_size == image_size else mask_size)


PERCEPTION_GROUPS = {"depth_noise": "depth_noise", "mask_corruption": "corruption", "mask": "masks",
                     "motion_noise": None}  # group -> the perception key it sets


def trained_policy_stack(cfg: DictConfig, overrides: list[str], header: dict, ec: EnvConfig):
    """The env a trained policy is evaluated in: its checkpoint's perception settings, render size and
    segmenter thresholds (``segmenter.<role>_thresholds`` of its training), except what this command's overrides
    set (``perception.<key>=...``, ``depth_noise=``, ``mask_corruption=``, ``mask=``, ``env.width`` /
    ``env.height``, ``segmenter.<role>_thresholds``): evaluation-time noise and corruption on a policy trained
    without them."""
    from dataclasses import replace

    from omegaconf import OmegaConf

    touched = set()
    for o in overrides:
        key = o.split("=", 1)[0].lstrip("+~")
        if key.startswith("perception."):
            touched.add(key.split(".")[1])
        elif key in PERCEPTION_GROUPS and PERCEPTION_GROUPS[key]:
            touched.add(PERCEPTION_GROUPS[key])
    merged = OmegaConf.create(header["perception"])
    for k in touched:
        merged[k] = cfg.perception[k]
    cfg = cfg.copy()
    OmegaConf.set_struct(cfg, False)
    cfg.perception = merged
    keys = {o.split("=", 1)[0].lstrip("+~") for o in overrides}
    trained = (header.get("masks_segmenter") or {}).get("role_thresholds") or []
    for role, presence, pixel in trained:  # the thresholds the policy's masks were trained at, unless set here
        if f"segmenter.{role}_thresholds" not in keys and "segmenter" in cfg:
            cfg.segmenter[f"{role}_thresholds"] = [presence, pixel]
    w, h = header["render"]
    ec = replace(ec, width=ec.width if "env.width" in keys else w, height=ec.height if "env.height" in keys else h)
    if bool(perception_settings(cfg).locator.signed) != (header["spec"]["vector_size"] == 4) and \
            header["spec"]["name"] in ("mvole", "armpointnav"):
        raise UserError("perception.locator.signed differs from the policy's training (its location or GT "
                        "target vector)")
    size = int(header["image_size"])
    return env_stack(cfg, size, False, ec, size * int(header["spec"].get("mask_scale", 1)))


def train_policy_settings(cfg: DictConfig):
    """(run settings, TrainPolicySettings, ModelSpec, EnvStack): every key checked, the datasets too."""
    from dataclasses import replace

    from objdis.train.settings import TrainPolicySettings

    run = run_settings(cfg)
    s = build(TrainPolicySettings, cfg.get("train_policy"), "train_policy")
    spec = model_spec(cfg)
    build(PolicySettings, cfg.get("policy"), "policy")
    ec = env_config(cfg)
    if ec.dataset_dir is None:  # training tasks come from the dataset's placement pools (the original's way)
        ec = replace(ec, dataset_dir=str(cfg.paths.tasks))
    check_task_dataset(ec.dataset_dir, ec.kitchen_size, "paths.tasks")
    if s.device == "cuda":
        import torch

        if not torch.cuda.is_available():
            raise UserError("train_policy.device=cuda but torch sees no CUDA device: use train_policy.device=cpu")
    needs_labels = s.trainer in ("bc", "dagger")
    return run, s, spec, env_stack(cfg, spec.image_size, needs_labels, ec, spec.mask_size)


def check_config(cfg: DictConfig) -> DictConfig:
    """Every node of the composed config through its builder (what `objdis config` prints is valid)."""
    from objdis.cli.schema import node_classes

    run_settings(cfg)
    env_config(cfg)  # env and reward
    dataset_settings(cfg)
    perception_settings(cfg)
    model_spec(cfg)
    for node, cls in node_classes().items():
        if node not in ("", "env", "reward", "perception", "model"):
            build(cls, cfg.get(node), node)
    return cfg
