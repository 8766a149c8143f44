"""The config's one schema: the settings dataclasses. Each default is the dataclass field's, written once (its
comment there says what the key means); :func:`register` puts them into Hydra's ConfigStore, where conf/ composes
them first of all:

| ConfigStore entry         | holds                                             | composed by                        |
|---------------------------|---------------------------------------------------|------------------------------------|
| ``schema``                | the root keys (seed, ...) and every node's defaults | conf/config.yaml's defaults, first |
| ``schema/dataset/<name>`` | ``dataset=<name>``'s keys (tasks / queries / seg) | conf/dataset/<name>.yaml, first    |

conf/ then holds what is not a dataclass default: the folders (``paths``, and the ``${...}`` interpolations of the
fields without a default), the config groups' options, the profiles and the experiments (tests/test_config.py
fails when a YAML value repeats its field's default). The nodes are stored untyped (plain mappings, not OmegaConf
structured configs): the types and ranges are checked by :func:`objdis.config.build`, whose one-line errors name
the key.

Hydra imports ``hydra_plugins.objdis_schema`` (src/hydra_plugins/) when it starts, in every process that composes
(:func:`objdis.config.load_config`, the Hydra app of ``objdis ablate``), and that calls :func:`register`. It
imports every settings dataclass (none imports torch: the trainers' settings live in objdis.train.settings).
"""

from __future__ import annotations

import dataclasses
from typing import Any

# the fields of a node's dataclass that are not keys of that node: set from another node, or computed
NOT_KEYS = {
    "env": ("reward",),  # EnvConfig.reward: the root ``reward`` node (objdis.task.make.env_config)
    "model": ("vector_size",),  # ModelSpec.vector_size: from perception.locator.signed (settings.model_spec)
}


def node_classes() -> dict[str, type]:
    """Each node of the config that one dataclass reads, and that dataclass ("": the root keys). The other nodes
    (objdis.cli.settings.NODES): ``paths`` and ``curves`` have no dataclass defaults (conf/config.yaml holds
    them), ``dataset``'s dataclasses are its option's (:func:`dataset_classes`)."""
    from objdis.cli.bench_settings import BenchSettings
    from objdis.cli.settings import (
        DemoSettings,
        EvalSegSettings,
        EvalSettings,
        PolicySettings,
        RunSettings,
        SegmenterSettings,
    )
    from objdis.experiments.agents import AgentsSettings
    from objdis.experiments.report import ReportSettings
    from objdis.perception.settings import PerceptionSettings
    from objdis.policy.models import ModelSpec
    from objdis.task.env import EnvConfig
    from objdis.task.reward import RewardConfig
    from objdis.train.settings import SegTrainSettings, TrainPolicySettings

    return {"": RunSettings, "env": EnvConfig, "reward": RewardConfig, "perception": PerceptionSettings,
            "demo": DemoSettings, "eval": EvalSettings, "bench": BenchSettings, "train_seg": SegTrainSettings,
            "segmenter": SegmenterSettings, "eval_seg": EvalSegSettings, "model": ModelSpec,
            "policy": PolicySettings, "train_policy": TrainPolicySettings, "agents": AgentsSettings,
            "report": ReportSettings}


def dataset_classes() -> dict[str, tuple[type, ...]]:
    """``dataset=<name>`` -> the dataclasses its one flat node feeds (objdis.config.build_parts)."""
    from objdis.data.jobs import QueriesJob, SegJob, TasksJob
    from objdis.data.placements import KitchenSettings
    from objdis.data.queries import QuerySettings
    from objdis.data.seg_frames import SegSettings
    from objdis.data.tasks import TaskSetSettings

    return {"tasks": (TasksJob, KitchenSettings, TaskSetSettings), "queries": (QueriesJob, QuerySettings),
            "seg": (SegJob, SegSettings)}


def field_default(f: dataclasses.Field) -> Any:
    """The field's default (its default_factory called), or dataclasses.MISSING for a required field."""
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return dataclasses.MISSING


def as_config(value: Any) -> Any:
    """A default as a config value: a dataclass as the mapping of its fields, tuples as lists."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: as_config(getattr(value, f.name)) for f in dataclasses.fields(value) if f.init}
    if isinstance(value, tuple | list):
        return [as_config(v) for v in value]
    if isinstance(value, dict):
        return {k: as_config(v) for k, v in value.items()}
    return value


def defaults(cls: type, skip: tuple[str, ...] = ()) -> dict:
    """Every field of ``cls`` that has a default, with it (nested dataclasses as mappings); required fields and
    ``skip`` left out."""
    out = {}
    for f in dataclasses.fields(cls):
        if not f.init or f.name in skip:
            continue
        d = field_default(f)
        if d is not dataclasses.MISSING:
            out[f.name] = as_config(d)
    return out


def parts_defaults(classes: tuple[type, ...]) -> dict:
    """One flat node's defaults over the classes it feeds (a key several share must have one default)."""
    out: dict = {}
    for cls in classes:
        for k, v in defaults(cls).items():
            if k in out and out[k] != v:
                raise TypeError(f"{cls.__name__}.{k}: default {v!r} differs from another part's {out[k]!r}")
            out[k] = v
    return out


def schema() -> dict:
    """The root node: the root keys' defaults, then each node's in objdis.cli.settings.NODES' order (the order
    `objdis config` prints them in; ``paths``, ``dataset`` and ``curves`` empty here)."""
    from objdis.cli.settings import NODES

    classes = node_classes()
    root = defaults(classes.pop(""))
    if set(classes) - set(NODES):
        raise TypeError(f"nodes missing from objdis.cli.settings.NODES: {sorted(set(classes) - set(NODES))}")
    return {**root, **{name: defaults(classes[name], NOT_KEYS.get(name, ())) if name in classes else {}
                       for name in NODES}}


def register() -> None:
    """The schema's entries in Hydra's ConfigStore (registering again stores the same nodes)."""
    from hydra.core.config_store import ConfigStore

    cs = ConfigStore.instance()
    cs.store(name="schema", node=schema())
    for name, classes in dataset_classes().items():
        cs.store(group="schema/dataset", name=name, node=parts_defaults(classes))

