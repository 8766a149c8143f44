"""Layer 0: every config composes, profiles apply, and bad overrides are one clear UserError."""

from __future__ import annotations

from pathlib import Path

import pytest

from objdis import config
from objdis.config import conf_dir, load_config
from objdis.errors import UserError
from objdis.task.make import env_config

PROFILES = sorted(p.stem for p in (Path(conf_dir()) / "profile").glob("*.yaml"))


@pytest.mark.parametrize("profile", PROFILES)
def test_every_profile_composes_into_an_env_config(profile):
    cfg = load_config([f"profile={profile}"])
    ec = env_config(cfg)
    assert ec.max_steps == 200 and len(ec.categories) == 12


def test_tiny_profile_is_tiny():
    ec = env_config(load_config(["profile=tiny"]))
    assert ec.kitchen_size == "tiny" and ec.width == 64


def test_overrides_apply():
    cfg = load_config(["scene=12", "env.width=128", "reward.use_new_state=false"])
    assert cfg.scene == 12 and env_config(cfg).width == 128 and not env_config(cfg).reward.use_new_state


def test_a_composed_config_is_a_fresh_copy_and_a_changed_conf_file_is_read_again(tmp_path, monkeypatch):
    import shutil

    first = load_config(["seed=5"])
    first.seed = 99  # a caller's change stays in its own copy
    again = load_config(["seed=5"])
    assert again.seed == 5 and again is not first
    assert load_config(["seed=6"]).seed == 6
    shutil.copytree(conf_dir(), tmp_path / "conf")
    monkeypatch.setenv("OBJDIS_CONF_DIR", str(tmp_path / "conf"))
    assert load_config([]).seed == 0
    top = tmp_path / "conf" / "config.yaml"
    top.write_text(top.read_text() + "\nseed: 7\n")
    assert load_config([]).seed == 7  # the file changed: composed anew


@pytest.mark.parametrize("overrides", [
    ["profile=tiny", "out_dir=/tmp/a", "env.query_size=64"],
    ["model=mvole", "mask=pred", "trainer=bc", "train_policy.frames=32", "segmenter.checkpoint=${out_dir}/x.pt"],
    ["seed=3", "profile=cpu", "seed=4"], ["+foo=1", "profile=cpu", "out_dir=/tmp/b"], ["~eval=null", "profile=tiny"],
    ["++seed=9", "seed=10"], ["env.motion.arm_speed=0.2", "env.width=96"],
    ["env.categories=[Apple,Bread]", "agents=tiny", "agents.eval.episodes=3"]])
def test_value_overrides_set_on_a_cached_composition_give_hydras_one_step_composition(overrides):
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3", job_name="objdis"):
        hydra_own = compose(config_name="config", overrides=overrides)
    ours = load_config(overrides)
    assert OmegaConf.to_yaml(ours) == OmegaConf.to_yaml(hydra_own) and OmegaConf.is_struct(ours)
    composed = tuple(o for o in overrides if o[0] in "+~" or o.split("=")[0] in ("profile", "agents", "model",
                                                                                  "mask", "trainer"))
    assert config.split_overrides(conf_dir(), tuple(overrides))[0] == composed  # the rest: set on a copy


@pytest.mark.parametrize("bad", [["no_such_key=1"], ["profile=nope"], ["env.sensors=[rgb,lidar]"], ["scene"],
                                 ["env.split=holdout"], ["env.categories=[Apple,Banana]"]])
def test_bad_overrides_raise_user_error(bad):
    with pytest.raises(UserError):
        env_config(load_config(bad))


@pytest.mark.parametrize("variant,off", [("no_exploration", ["use_new_state"]),
                                         ("no_arm_control", ["use_hand_to_source", "use_source_to_destination"]),
                                         ("no_visibility", ["use_object_observed"])])
def test_reward_ablation_configs_switch_off_their_terms(variant, off):
    r = env_config(load_config([f"reward={variant}"])).reward
    for f in ("use_step", "use_failed_action", "use_pickup", "use_success", "use_hand_to_source",
              "use_source_to_destination", "use_new_state", "use_object_observed"):
        assert getattr(r, f) == (f not in off), f


# --------------------------------------------------------------------------- the builder
from dataclasses import dataclass, field  # noqa: E402

from omegaconf import OmegaConf  # noqa: E402

from objdis.config import build, build_parts  # noqa: E402
from objdis.errors import FieldError  # noqa: E402


@dataclass(frozen=True)
class Inner:
    speed: float = 1.0
    steps: int = 3

    def __post_init__(self):
        if self.steps < 1:
            raise FieldError("steps", f"must be >= 1, got {self.steps}")


@dataclass(frozen=True)
class Outer:
    name: str = "x"
    sizes: tuple[int, ...] = (1, 2)
    pair: tuple[float, float] = (0.0, 1.0)
    limit: int | None = None
    flag: bool = False
    inner: Inner = field(default_factory=Inner)


def test_builder_types_nesting_and_tuples():
    o = build(Outer, {"sizes": [4, 5], "pair": [1, 2.5], "limit": 7, "flag": True, "inner": {"speed": 2}}, "top")
    assert o == Outer("x", (4, 5), (1.0, 2.5), 7, True, Inner(2.0, 3))
    assert isinstance(o.sizes, tuple) and isinstance(o.pair[0], float)
    assert build(Outer, None) == Outer()
    assert build(Outer, OmegaConf.create({"limit": None, "inner": {"steps": 2}})) == Outer(inner=Inner(steps=2))


@pytest.mark.parametrize("node,message", [
    ({"bogus": 1}, "top.bogus: unknown key"),
    ({"inner": {"bogus": 1}}, "top.inner.bogus: unknown key"),
    ({"inner": {"speed": "abc"}}, "top.inner.speed: expected a number, got 'abc'"),
    ({"inner": {"speed": float("nan")}}, "top.inner.speed: expected a finite number"),
    ({"inner": {"steps": 2.5}}, "top.inner.steps: expected an integer, got 2.5"),
    ({"inner": {"steps": True}}, "top.inner.steps: expected an integer, got True"),
    ({"inner": {"steps": 0}}, "top.inner.steps: must be >= 1, got 0"),
    ({"inner": 5}, "top.inner: expected a mapping"),
    ({"sizes": 3}, "top.sizes: expected a list, got 3"),
    ({"sizes": [1, "a"]}, "top.sizes[1]: expected an integer, got 'a'"),
    ({"pair": [1.0]}, "top.pair: expected a list of 2 items"),
    ({"limit": "abc"}, "top.limit: expected an integer, got 'abc'"),
    ({"flag": "yes"}, "top.flag: expected true or false, got 'yes'"),
    ({"name": 5}, "top.name: expected a string, got 5"),
    ({"name": "???"}, "top.name: must be given"),
])
def test_builder_rejects_with_the_full_key_path(node, message):
    with pytest.raises(UserError) as e:
        build(Outer, node, "top")
    assert str(e.value).startswith(message), str(e.value)


def test_build_parts_splits_one_flat_node():
    inner, outer = build_parts({"speed": 2.0, "name": "y"}, "d", Inner, Outer)
    assert inner == Inner(2.0) and outer.name == "y"
    with pytest.raises(UserError, match=r"^d\.nope: unknown key"):
        build_parts({"speed": 2.0, "nope": 1}, "d", Inner, Outer)


# one test per use of the builder: an unknown key is refused, with its path
def _gen(*overrides):
    from objdis.cli.gen_dataset import run_gen_dataset

    return run_gen_dataset(["profile=tiny", *overrides], progress=False)


def _settings(name):
    def check(*overrides):
        from objdis.cli import settings

        return getattr(settings, name)(load_config(["profile=tiny", *overrides]))

    return check


@pytest.mark.parametrize("key,check", [
    ("env.bogus", lambda *o: env_config(load_config(list(o)))),  # EnvConfig
    ("env.motion.bogus", lambda *o: env_config(load_config(list(o)))),  # MotionConfig
    ("reward.bogus", lambda *o: env_config(load_config(list(o)))),  # RewardConfig
    ("dataset.bogus", _gen),  # TasksJob + KitchenSettings + TaskSetSettings
    ("bogus", _settings("demo_settings")),  # RunSettings (the root)
    ("paths.bogus", _settings("eval_settings")),  # PathsSettings
    ("demo.bogus", _settings("demo_settings")),  # DemoSettings
    ("eval.bogus", _settings("eval_settings")),  # EvalSettings
    ("bench.bogus", _settings("bench_settings")),  # BenchSettings
])
def test_every_builder_use_rejects_an_unknown_key(key, check):
    with pytest.raises(UserError, match=rf"^{key.replace('.', '[.]')}: unknown key"):
        check(f"+{key}=1")


def test_query_settings_builder_rejects_an_unknown_key(tmp_path):
    with pytest.raises(UserError, match=r"^dataset\.bogus: unknown key"):
        _gen("dataset=queries", "+dataset.bogus=1", f"dataset.out={tmp_path}")


@pytest.mark.parametrize("cls_path", ["objdis.data.placements.KitchenSettings", "objdis.data.tasks.TaskSetSettings",
                                      "objdis.data.queries.QuerySettings", "objdis.data.jobs.TasksJob",
                                      "objdis.data.jobs.QueriesJob"])
def test_settings_dataclasses_reject_unknown_keys_alone(cls_path):
    import importlib

    module, name = cls_path.rsplit(".", 1)
    cls = getattr(importlib.import_module(module), name)
    given = {"out": "somewhere"} if name.endswith("Job") else {}
    assert build(cls, given, "dataset") == cls(**given)
    with pytest.raises(UserError, match=r"^dataset\.bogus: unknown key"):
        build(cls, {**given, "bogus": 1}, "dataset")



def test_folders_have_no_defaults_in_code():
    from objdis.cli.settings import EvalSettings, PathsSettings
    from objdis.data.jobs import QueriesJob, TasksJob

    for cls, node, key in ((TasksJob, "dataset", "out"), (QueriesJob, "dataset", "out"),
                           (EvalSettings, "eval", "dataset_dir"), (PathsSettings, "paths", "data")):
        with pytest.raises(UserError, match=rf"^{node}\.{key}: missing \(required\)"):
            build(cls, {}, node)


@pytest.mark.parametrize("overrides,message", [
    (["dataset.placements_per_category=0"], "dataset.placements_per_category: must be >= 1, got 0"),
    (["dataset.kitchen_size=huge"], "dataset.kitchen_size: must be one of full, tiny"),
    (["dataset.min_distance=-1"], "dataset.min_distance: must be >= 0"),
    (["dataset.per_pair=0"], "dataset.per_pair: must be >= 1"),
    (["dataset.grid=abc"], "dataset.grid: expected a number, got 'abc'"),
    (["dataset.kitchens_per_split=0"], "dataset.kitchens_per_split: must be >= 1"),
    (["dataset=queries", "dataset.size=512"], "dataset.size: the crop (512 px) exceeds the render"),
    (["dataset=queries", "dataset.distance=[0.9,0.5]"], "dataset.distance: must be [near, far]"),
    (["dataset=queries", "dataset.coverage=0"], "dataset.coverage: must be in (0, 1]"),
])
def test_dataset_ranges_name_the_key(overrides, message, tmp_path):
    with pytest.raises(UserError) as e:
        _gen(*overrides, f"dataset.out={tmp_path / 'x'}")
    assert str(e.value).startswith(message), str(e.value)
    assert not (tmp_path / "x").exists()


def test_each_path_is_defined_once():
    cfg = load_config()
    assert cfg.dataset.out == cfg.paths.tasks == cfg.eval.dataset_dir == "data/tasks"
    assert load_config(["dataset=queries"]).dataset.out == cfg.paths.queries == "data/queries"
    tiny = load_config(["profile=tiny"])
    assert tiny.dataset.out == tiny.eval.dataset_dir == "data/tasks-tiny"
    assert load_config(["profile=tiny", "dataset=queries"]).dataset.out == "data/queries-tiny"
    moved = load_config(["paths.tasks=/somewhere"])
    assert moved.dataset.out == moved.eval.dataset_dir == "/somewhere"
    # the literal folder names appear once in conf/: in paths (and the tiny profile's variant)
    texts = {p: p.read_text() for p in Path(conf_dir()).rglob("*.yaml")}
    hits = [p.name for p, t in texts.items() for line in t.splitlines()
            if "data/tasks" in line.split("#")[0] or "data/queries" in line.split("#")[0]]
    assert hits == [], hits


def test_tiny_dataset_sizes_apply_to_their_dataset_only():
    tasks = load_config(["profile=tiny"]).dataset
    queries = load_config(["profile=tiny", "dataset=queries"]).dataset
    assert tasks.placements_per_category == 6 and "per_category" not in tasks
    assert queries.per_category == 2 and queries.render == 256 and "placements_per_category" not in queries


def test_max_image_side_is_the_kitchens_offscreen_buffer():
    import inspect

    from objdis.sim.scene import load_scene
    from objdis.task.make import MAX_IMAGE_SIDE

    assert inspect.signature(load_scene).parameters["offscreen"].default == MAX_IMAGE_SIDE


@pytest.mark.parametrize("profile", PROFILES)
@pytest.mark.parametrize("dataset", ["tasks", "queries"])
def test_every_profile_and_dataset_passes_every_builder(profile, dataset):
    from objdis.cli.settings import check_config

    check_config(load_config([f"profile={profile}", f"dataset={dataset}"]))


def test_config_command_checks_what_it_prints(capsys):
    from objdis.cli.main import main

    assert main(["config", "profile=tiny"]) == 0 and "kitchen_size: tiny" in capsys.readouterr().out
    assert main(["config", "env.motion.arm_speed=abc"]) == 2
    assert capsys.readouterr().err.strip() == "objdis: error: env.motion.arm_speed: expected a number, got 'abc'"


# --------------------------------------------------------------------------- one schema: each default written once
import dataclasses  # noqa: E402
import re  # noqa: E402
import types  # noqa: E402
import typing  # noqa: E402

# (conf file, key) -> why it says a dataclass default again: it undoes a value an earlier config of the defaults
# list sets (the defaults list: the schema, config.yaml, the groups, the profile, then mask and trainer)
RESTATED = {
    ("trainer/ppo.yaml", "train_policy.trainer"): "trainer=ppo must give PPO after a profile's trainer (cpu: dagger)",
}


def _same(a, b) -> bool:
    """Equal as config values: 1 == 1.0, lists == tuples, but True is not 1."""
    if isinstance(a, bool) or isinstance(b, bool):
        return isinstance(a, bool) and isinstance(b, bool) and a == b
    if isinstance(a, int | float) and isinstance(b, int | float):
        return a == b
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    return type(a) is type(b) and a == b


def _dataclass_in(tp):
    """The dataclass of an annotation (``X`` or ``X | None``), else None."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        return next((a for a in typing.get_args(tp) if dataclasses.is_dataclass(a)), None)
    return tp if dataclasses.is_dataclass(tp) else None


def _repeats(cls, node: dict, path: str, skip=()) -> list[str]:
    """The keys of ``node`` (a YAML mapping read into ``cls``) whose value is its field's default."""
    from objdis.cli.schema import as_config, field_default

    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init and f.name not in skip}
    out = []
    for key, value in node.items():
        if key not in fields:
            continue
        sub, where = _dataclass_in(hints[key]), f"{path}.{key}" if path else key
        args = typing.get_args(hints[key])
        if sub is not None and isinstance(value, dict):
            out += _repeats(sub, value, where)
        elif typing.get_origin(hints[key]) is dict and len(args) == 2 and dataclasses.is_dataclass(args[1]) \
                and isinstance(value, dict):  # agents.rows: name -> AgentRow
            out += [r for name, row in value.items() if isinstance(row, dict)
                    for r in _repeats(args[1], row, f"{where}.{name}")]
        elif (d := field_default(fields[key])) is not dataclasses.MISSING and _same(value, as_config(d)):
            out.append(f"{where} = {value!r}")
    return out


def yaml_repeats(path: Path, conf: Path) -> list[str]:
    """Every value of the conf file ``path`` that is its settings field's default (objdis.cli.schema's nodes; the
    dataset node by the file's dataset: dataset/<name>.yaml, dataset_profile/<name>_<profile>.yaml)."""
    from objdis.cli.schema import NOT_KEYS, dataset_classes, node_classes

    text = path.read_text()
    rel = path.relative_to(conf)
    header = re.search(r"^# @package (\S+)", text, re.MULTILINE)
    package = header.group(1) if header else ".".join(rel.parts[:-1])  # a group file's own package: its group
    node = OmegaConf.to_container(OmegaConf.load(path), resolve=False) or {}
    node = {k: v for k, v in node.items() if k not in ("defaults", "hydra")}
    for part in reversed([] if package in ("", "_global_") else package.split(".")):
        node = {part: node}
    classes = node_classes()
    datasets = dataset_classes()
    dataset = rel.stem.split("_")[0] if rel.parts[0] in ("dataset", "dataset_profile") else None
    found = _repeats(classes[""], {k: v for k, v in node.items() if k not in classes}, "")
    for name, value in node.items():
        if not isinstance(value, dict):
            continue
        if name in classes and name:
            found += _repeats(classes[name], value, name, NOT_KEYS.get(name, ()))
        elif name == "dataset":
            found += sorted({r for cls in datasets.get(dataset, ()) for r in _repeats(cls, value, name)})
    return [r for r in found if (str(rel), r.split(" = ")[0]) not in RESTATED]


def test_no_yaml_value_repeats_its_dataclass_default():
    """Each default is written once, in its settings dataclass: conf/ holds the folders, the options, the profiles
    and the experiments, never a second copy of a default (which would drift from the first)."""
    conf = Path(conf_dir())
    found = {str(p.relative_to(conf)): r for p in sorted(conf.rglob("*.yaml")) if (r := yaml_repeats(p, conf))}
    assert not found, f"YAML values that repeat their dataclass default (delete them, or say in RESTATED why): {found}"
    assert all((conf / file).is_file() for file, _ in RESTATED)


def test_the_check_finds_a_repeated_default(tmp_path):
    conf = tmp_path / "conf"
    (conf / "profile").mkdir(parents=True)
    (conf / "config.yaml").write_text("demo: {steps: 200, fps: 6}\nenv: {motion: {sleep: true}}\nseed: 0\n")
    (conf / "profile" / "x.yaml").write_text("# @package _global_\ntrain_policy: {ppo: {rollout: 128}}\n")
    assert yaml_repeats(conf / "config.yaml", conf) == ["seed = 0", "demo.steps = 200", "env.motion.sleep = True"]
    assert yaml_repeats(conf / "profile" / "x.yaml", conf) == ["train_policy.ppo.rollout = 128"]


def test_the_composed_config_has_every_settings_key():
    """`objdis config` prints every key: the schema holds each field of each node's dataclass."""
    from objdis.cli.schema import NOT_KEYS, dataset_classes, node_classes

    for dataset, parts in dataset_classes().items():
        cfg = load_config([f"dataset={dataset}"])
        for name, cls in node_classes().items():
            node = cfg if name == "" else cfg[name]
            missing = {f.name for f in dataclasses.fields(cls) if f.init} - set(node) - set(NOT_KEYS.get(name, ()))
            assert not missing, (name, missing)
        assert {f.name for cls in parts for f in dataclasses.fields(cls)} == set(cfg.dataset)


def test_mask_and_trainer_are_config_groups():
    assert load_config([]).perception.masks == "gt" and load_config(["mask=pred"]).perception.masks == "predicted"
    assert load_config(["mask=pred", "mask=gt"]).perception.masks == "gt"  # given twice: the last
    cpu = load_config(["profile=cpu"]).train_policy
    assert cpu.trainer == "dagger" and load_config(["profile=cpu", "trainer=ppo"]).train_policy.trainer == "ppo"
    assert load_config(["trainer=bc", "mask=pred"]).train_policy.out.endswith("/mvole-predicted-bc")
    with pytest.raises(UserError, match=r"^mask=maybe: no such option; use mask=gt\|pred \(conf/mask/\)$"):
        load_config(["mask=maybe"])
