"""One config path for every command and test: Hydra's Compose API over the repo's conf/ folder
(:func:`load_config`), then one builder (:func:`build`) that turns a config node into its frozen
dataclass, strictly: an unknown key, a value of the wrong type or out of its range is a UserError
that names the key's full path (``env.motion.arm_speed: expected a number, got 'abc'``).

One schema: the settings dataclasses. Their defaults are composed first (the ``schema`` entry of Hydra's
ConfigStore, objdis.cli.schema, registered when Hydra starts by src/hydra_plugins/objdis_schema.py), then
conf/config.yaml, its groups and the profile; so each default is written once, in its dataclass, and conf/ holds
the folders, the options and the profiles. The schema is stored untyped: the types and ranges are this builder's.

What the builder accepts for a field annotated as

| annotation              | accepted value                                                        |
|-------------------------|-----------------------------------------------------------------------|
| int                     | an integer (not a bool, not 64.5 nor 64.0)                            |
| float                   | a finite integer or float                                             |
| bool / str              | a bool / a string                                                     |
| X \\| None              | null, or what X accepts                                               |
| tuple[X, ...], tuple[X, Y] | a list or tuple (YAML lists become tuples), each item as X / Y     |
| dict                    | a mapping                                                             |
| a dataclass             | a mapping, built the same way (the path grows: ``env.motion``)         |

Range checks live with the dataclasses (``__post_init__`` raising ValueError, ideally
:class:`objdis.errors.FieldError`, which names the field); the builder reports them at the key's path.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import pickle
import re
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

from omegaconf import DictConfig, ListConfig, OmegaConf
from omegaconf.errors import ConfigAttributeError, ConfigKeyError, OmegaConfBaseException

from objdis.errors import UserError

T = TypeVar("T")
MISSING = "???"  # OmegaConf's "a user must give this" marker


def conf_dir() -> Path:
    """conf/ of this checkout (or $OBJDIS_CONF_DIR)."""
    env = os.environ.get("OBJDIS_CONF_DIR")
    candidates = [Path(env)] if env else []
    candidates += [Path(__file__).resolve().parents[2] / "conf", Path.cwd() / "conf"]
    for c in candidates:
        if (c / "config.yaml").is_file():
            return c
    raise UserError(f"no conf/config.yaml found (looked in {', '.join(map(str, candidates))}); set OBJDIS_CONF_DIR")


def conf_stamp(folder: Path) -> tuple:
    """Every YAML file of ``folder`` with its size and modification time: a changed file changes it."""
    files = []
    for p in folder.rglob("*.yaml"):
        st = p.stat()
        files.append((str(p), st.st_mtime_ns, st.st_size))
    return tuple(sorted(files))


def load_config(overrides: list[str] | tuple[str, ...] = (), config_name: str = "config") -> DictConfig:
    """Compose conf/<config_name>.yaml with Hydra overrides (`key=value`, `group=option`, `+new=...`).

    Unknown keys, groups or options raise UserError with Hydra's one-line reason. Hydra composes the defaults
    list (the group choices) and then sets the value overrides on the result, in their order; so does this,
    in two steps: a process composes each (name, group choices) once per state of the conf files (a
    composition costs 0.3-0.5 s on 2 cores, and a run's out_dir or checkpoint is a value override) and sets
    each call's plain key=value overrides on a fresh copy of it, its interpolations unresolved as composed
    (tests/test_config.py checks the result against Hydra's own one-step composition).
    """
    for o in overrides:
        if "=" not in o:
            raise UserError(f"argument {o!r} is not an override: write key=value (e.g. scene=12 profile=tiny)")
    folder = conf_dir()
    stamp = conf_stamp(folder)
    choices, values = split_overrides(folder, tuple(overrides), stamp)
    cfg = pickle.loads(_compose(str(folder), stamp, config_name, choices))
    for line, key, value in values:  # what Hydra does with a plain key=value: merged in at the key, in struct
        try:                           # mode (a key the config lacks is an error: + adds one)
            OmegaConf.update(cfg, key, value, merge=True)
        except (ConfigAttributeError, ConfigKeyError):
            raise UserError(f"bad config override: Could not override '{key}'.") from None
        except OmegaConfBaseException:
            raise UserError(f"bad config override: Error merging override {line}") from None
    return cfg


def split_overrides(folder: Path, overrides: tuple[str, ...], stamp: tuple = ()) -> tuple[tuple[str, ...], list]:
    """(what Hydra must compose, the plain value overrides as (line, key, value)): a ``key=value`` is a value
    override, as in Hydra's defaults list, when its key is no config group's name (agents.eval.episodes is a
    value under the group agents). Anything else (a group of conf/ or of the ConfigStore, a hydra/ or package
    override, a sweep, an added, force-added or deleted key) stays with the composition."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    try:
        parsed = OverridesParser.create().parse_overrides(overrides=list(overrides))
    except HydraException as e:
        raise UserError(override_error(str(e))) from None
    groups = _group_names(str(folder), stamp)
    choices, values = [], []
    for line, o in zip(overrides, parsed, strict=True):
        key = o.key_or_group
        plain_value = not (o.package is not None or o.is_hydra_override() or o.is_sweep_override() or o.is_add()
                           or o.is_force_add() or o.is_delete() or "/" in key or key in groups)
        if plain_value:
            values.append((line, key, o.value()))
        else:
            choices.append(line)
    return tuple(choices), values


@functools.lru_cache(maxsize=8)
def _group_names(folder: str, stamp: tuple) -> frozenset[str]:
    """The names a top-level config group may have: conf/'s folders, the ConfigStore's entries, hydra."""
    from hydra.core.config_store import ConfigStore

    import hydra_plugins.objdis_schema  # noqa: F401  (registers the schema's entries)

    stored = {k.removesuffix(".yaml") for k in ConfigStore.instance().repo}
    return frozenset({p.name for p in Path(folder).iterdir() if p.is_dir()} | stored | {"hydra"})


@functools.lru_cache(maxsize=256)
def _compose(folder: str, stamp: tuple, config_name: str, overrides: tuple[str, ...]) -> bytes:
    """The composed config, pickled (cached by ``load_config``: ``stamp`` is part of the key, so a changed file
    misses; unpickling a copy is ~7x faster than deep-copying the DictConfig)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import HydraException
    from hydra.initialize import get_gh_backup, restore_gh_from_backup

    running = get_gh_backup() if GlobalHydra.instance().is_initialized() else None  # inside a Hydra app's
    if running is not None:                                                           # job (objdis ablate's):
        GlobalHydra.instance().clear()                                                # its state put back after
    try:
        with initialize_config_dir(config_dir=folder, version_base="1.3", job_name="objdis"):
            cfg = compose(config_name=config_name, overrides=list(overrides))
    except (HydraException, OmegaConfBaseException) as e:
        raise UserError(override_error(str(e))) from None
    finally:
        if running is not None:
            restore_gh_from_backup(running)
    OmegaConf.set_readonly(cfg, False)
    return pickle.dumps(cfg)


MISSING_OPTION = re.compile(r"Could not find '([\w/]+)/([^/']+)'")


def override_error(text: str) -> str:
    """Hydra's composition error as one line: a group option that does not exist with the group's options
    (``mask=maybe: no such option; use mask=gt|pred (conf/mask/)``), else its first line."""
    m = MISSING_OPTION.search(text)
    options = re.findall(r"^\t(\S+)$", text.split("Config search path")[0], re.MULTILINE)
    if m and options:
        group, option = m.groups()
        return f"{group}={option}: no such option; use {group}={'|'.join(options)} (conf/{group}/)"
    return f"bad config override: {text.strip().splitlines()[0]}"


def to_yaml(cfg: DictConfig) -> str:
    return OmegaConf.to_yaml(cfg, resolve=True)


# --------------------------------------------------------------------------- the builder
def key_path(path: str, key: str | int) -> str:
    """``env`` + ``width`` -> ``env.width``; ``bench.resolutions`` + 0 -> ``bench.resolutions[0]``."""
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else str(key)


def plain(node: Any, path: str = "") -> Any:
    """``node`` with interpolations resolved, as plain dicts / lists (UserError naming ``path`` when an
    interpolation cannot be resolved)."""
    if isinstance(node, DictConfig | ListConfig):
        try:
            return OmegaConf.to_container(node, resolve=True)
        except OmegaConfBaseException as e:
            msg = str(e).strip().splitlines()[0]
            raise UserError(f"{path or 'config'}: {msg}") from None
    return node


def build(cls: type[T], node: Any, path: str = "") -> T:
    """The dataclass ``cls`` from the config node ``node`` (a DictConfig, a mapping, or None for all
    defaults). ``path`` is the node's key in the composed config (``env``, ``dataset``; "" for the
    root), used in every message. Values that are already instances of a nested dataclass are kept."""
    if not (isinstance(cls, type) and dataclasses.is_dataclass(cls)):
        raise TypeError(f"build() needs a dataclass type, got {cls!r}")
    return _coerce(cls, {} if node is None else node, path)


def build_parts(node: Any, path: str, *classes: type) -> tuple:
    """One flat node that feeds several dataclasses (``dataset`` -> the command's job, the kitchen
    settings, the task-set settings): each class gets the keys it has (a key may feed several), and a
    key none of them has is unknown."""
    values = plain(node, path)
    if not isinstance(values, Mapping):
        raise UserError(f"{path}: expected a mapping of keys, got {values!r}")
    names = [{f.name for f in dataclasses.fields(c)} for c in classes]
    known = set().union(*names)
    unknown = sorted(k for k in values if k not in known)
    if unknown:
        raise UserError(f"{key_path(path, unknown[0])}: unknown key; valid keys: {', '.join(sorted(known))}")
    return tuple(build(c, {k: v for k, v in values.items() if k in n}, path) for c, n in zip(classes, names,
                                                                                            strict=True))


def _coerce(tp: Any, value: Any, path: str) -> Any:
    value = plain(value, path)
    if isinstance(value, str) and value == MISSING:
        raise UserError(f"{path}: must be given (the config has ???)")
    if tp is Any:
        return value
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        return _build_dataclass(tp, value, path)
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is typing.Union or origin is types.UnionType:
        return _coerce_union(args, value, path)
    if origin is typing.Literal:
        if value in args:
            return value
        raise UserError(f"{path}: expected one of {', '.join(map(str, args))}, got {value!r}")
    if origin in (tuple, list) or tp in (tuple, list):
        return _coerce_sequence(tp, origin, args, value, path)
    if origin is dict or tp is dict:
        if not isinstance(value, Mapping):
            raise UserError(f"{path}: expected a mapping, got {value!r}")
        if len(args) == 2:
            return {k: _coerce(args[1], v, key_path(path, str(k))) for k, v in value.items()}
        return dict(value)
    if tp in (bool, int, float, str):
        return _coerce_scalar(tp, value, path)
    raise TypeError(f"{path}: the config builder does not handle fields of type {tp!r}")


def _coerce_union(args: tuple, value: Any, path: str) -> Any:
    if value is None and type(None) in args:
        return None
    options = [a for a in args if a is not type(None)]
    errors = []
    for a in options:
        try:
            return _coerce(a, value, path)
        except UserError as e:
            errors.append(str(e))
    if len(options) == 1:
        raise UserError(errors[0])
    raise UserError(f"{path}: expected {' or '.join(_kind(a) for a in args)}, got {value!r}")


def _coerce_sequence(tp: Any, origin: Any, args: tuple, value: Any, path: str) -> list | tuple:
    if not isinstance(value, list | tuple):
        raise UserError(f"{path}: expected a list, got {value!r}")
    if origin is tuple and args and not (len(args) == 2 and args[1] is Ellipsis):
        if len(value) != len(args):
            raise UserError(f"{path}: expected a list of {len(args)} items, got {value!r}")
        items = [_coerce(a, v, key_path(path, i)) for i, (a, v) in enumerate(zip(args, value, strict=True))]
    else:
        item = args[0] if args else Any
        items = [_coerce(item, v, key_path(path, i)) for i, v in enumerate(value)]
    return tuple(items) if (origin or tp) is tuple else items


def _coerce_scalar(tp: type, value: Any, path: str) -> Any:
    if tp is bool:
        if isinstance(value, bool):
            return value
        raise UserError(f"{path}: expected true or false, got {value!r}")
    if tp is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        raise UserError(f"{path}: expected an integer, got {value!r}")
    if tp is float:
        if isinstance(value, int | float) and not isinstance(value, bool):
            if not math.isfinite(value):
                raise UserError(f"{path}: expected a finite number, got {value!r}")
            return float(value)
        raise UserError(f"{path}: expected a number, got {value!r}")
    if isinstance(value, str):
        return value
    raise UserError(f"{path}: expected a string, got {value!r}")


def _kind(tp: Any) -> str:
    if typing.get_origin(tp) in (tuple, list) or tp in (tuple, list):
        return "a list"
    if typing.get_origin(tp) is dict or tp is dict or dataclasses.is_dataclass(tp):
        return "a mapping"
    return {int: "an integer", float: "a number", bool: "true or false", str: "a string",
            type(None): "null"}.get(tp, getattr(tp, "__name__", str(tp)))


def _build_dataclass(cls: type[T], value: Any, path: str) -> T:
    if not isinstance(value, Mapping):
        raise UserError(f"{path or 'config'}: expected a mapping of {cls.__name__} keys, got {value!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(str(k) for k in value if k not in fields)
    if unknown:
        raise UserError(f"{key_path(path, unknown[0])}: unknown key; valid keys: {', '.join(sorted(fields))}")
    kwargs = {}
    for name, f in fields.items():
        if name in value:
            kwargs[name] = _coerce(hints[name], value[name], key_path(path, name))
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise UserError(f"{key_path(path, name)}: missing (required)")
    try:
        return cls(**kwargs)
    except ValueError as e:  # the dataclass's own range checks (__post_init__)
        field = getattr(e, "field", None)
        if field is not None:
            raise UserError(f"{key_path(path, field)}: {e.reason}") from None
        raise UserError(f"{path or 'config'}: {e}") from None
