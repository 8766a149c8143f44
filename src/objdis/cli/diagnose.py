"""`objdis diagnose <name> key=value ...`: the one-off measurements that docs/benchmarks.md and the Readings
quote (objdis.experiments.locator_accuracy, mask_operating_point, feature_probe, failure_modes, presence, seg_curves).

This module is their command line: it reads the ``key=value`` arguments once, checks every one before any work
(an argument without ``=``, an unknown key, a value of the wrong kind: one line ``objdis: error: ...``, exit 2)
and calls the experiment's functions with typed arguments; the experiment modules parse nothing.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import typer

from objdis.errors import UserError
from objdis.perception.corruption import KINDS as CORRUPTIONS
from objdis.perception.locator import FRAME_POINTS, RESTART_ROLES, WEIGHTINGS
from objdis.runs import atomic_write_text
from objdis.task.make import MAX_IMAGE_SIDE, MOTION_NOISE_LIMIT

USAGES = {
    "locator-accuracy": "objdis diagnose locator-accuracy [episodes=200] [gate=on|off] [width=224] "
                        "[weighting=count|recency|mode] [mode_radius=0.3] [frame_point=mean|median] [noise=0] "
                        "[restart=none|<m>] "
                        "[restart_roles=source|both] [segmenter=<model.pt>] [threshold=<p>] [pred_gate=off|on] "
                        "[arm_occlusion=on|off] [forget=0] [confirm=1] "
                        "[corruption=none|missing|partial|confusion p=<p>] [corrupt_gate=off|on] "
                        "[split=test|val] [dataset=data/tasks]",
    "mask-operating-point": "objdis diagnose mask-operating-point segmenter=<model.pt> [episodes=12] [every=2] "
                            "[thresholds=0.5,0.9,...] [presence_thresholds=0.1,0.3,...] [min_pixels=20] [seed=0] "
                            "[split=test|val] [record=false] [dataset=data/tasks]",
    "feature-probe": "objdis diagnose feature-probe [frames=800] [min_pixels=150] [size=96] [segmenter=<model.pt>] "
                     "[threads=2] [data=data/seg] [queries=data/queries]",
    "failure-modes": "objdis diagnose failure-modes <row or episodes.csv> [...] [out=<csv>]",
    "presence": "objdis diagnose presence segmenter=<model.pt> [split=val|test] [frames=400] [min_pixels=20] "
                "[seed=0] [threads=2] [data=data/seg] [queries=data/queries]",
    "seg-curves": "objdis diagnose seg-curves runs=<label>:<train_seg.out>[,...] [title=<text>] [out=<folder>]",
}


# ---------------------------------------------------------------------------------- the values' kinds
def integer(minimum: int, maximum: int | None = None) -> Callable[[str], int]:
    def read(value: str) -> int:
        try:
            n = int(value)
        except ValueError:
            raise ValueError(f"expected an integer, got {value!r}") from None
        if maximum is not None and not minimum <= n <= maximum:
            raise ValueError(f"must be {minimum}..{maximum}, got {n}")
        if n < minimum:
            raise ValueError(f"must be >= {minimum}, got {n}")
        return n
    return read


def number(low: float = -math.inf, high: float = math.inf) -> Callable[[str], float]:
    def read(value: str) -> float:
        try:
            x = float(value)
        except ValueError:
            raise ValueError(f"expected a number, got {value!r}") from None
        if not math.isfinite(x):
            raise ValueError(f"expected a finite number, got {value!r}")
        if not low <= x <= high:
            raise ValueError(f"must be >= {low:g}, got {value}" if high == math.inf else
                             f"must be {low:g}..{high:g}, got {value}")
        return x
    return read


def positive(value: str) -> float:
    x = number()(value)
    if not x > 0:
        raise ValueError(f"must be > 0, got {value}")
    return x


def optional_positive(value: str) -> float | None:
    """``none`` (None) or a number > 0."""
    return None if value == "none" else positive(value)


def choice(*options: str) -> Callable[[str], str]:
    def read(value: str) -> str:
        if value not in options:
            raise ValueError(f"use {' or '.join(options)}, got {value!r}" if len(options) == 2 else
                             f"use one of {', '.join(options)}, got {value!r}")
        return value
    return read


def switch(off: str, on: str) -> Callable[[str], bool]:
    """``on`` (True) or ``off`` (False)."""
    read_choice = choice(off, on)

    def read(value: str) -> bool:
        return read_choice(value.lower()) == on
    return read


def numbers(low: float, high: float) -> Callable[[str], tuple[float, ...]]:
    """A comma-separated list of numbers in [low, high]."""
    read_number = number(low, high)

    def read(value: str) -> tuple[float, ...]:
        return tuple(read_number(v.strip()) for v in value.split(","))
    return read


def text(value: str) -> str:
    if not value:
        raise ValueError("expected a value, got nothing")
    return value


def parse(name: str, argv: list[str], keys: dict[str, Callable[[str], Any]]) -> dict[str, Any]:
    """``key=value`` arguments as {key: typed value} (the keys given only; a key given twice: the last), each
    read by its kind in ``keys``; UserError (one line) for an argument without ``=``, an unknown key or a value
    its kind refuses."""
    out = {}
    for arg in argv:
        key, eq, value = arg.partition("=")
        if not eq:
            raise UserError(f"{name}: {arg!r} is not key=value; usage: {USAGES[name]}")
        if key not in keys:
            raise UserError(f"{name}: {key}: unknown key; valid keys: {', '.join(keys)}")
        try:
            out[key] = keys[key](value)
        except ValueError as e:
            raise UserError(f"{name}: {key}: {e}") from None
    return out


def check_segmenter(name: str, path: str) -> dict:
    """The segmentation model file's metadata; UserError when it is missing or not a model file."""
    from objdis.perception.seg_model import load

    try:
        return load(path)[1]
    except ValueError as e:
        raise UserError(f"{name}: segmenter: {e}") from None


def run_folder(name: str) -> Path:
    """outputs/<name>/<time>/: where a measurement writes its table."""
    return Path("outputs") / name / time.strftime("%Y%m%d-%H%M%S")


# ---------------------------------------------------------------------------------- the measurements
LOCATOR_KEYS = {"episodes": integer(1), "gate": switch("off", "on"), "width": integer(1, MAX_IMAGE_SIDE),
                "weighting": choice(*WEIGHTINGS), "mode_radius": positive, "frame_point": choice(*FRAME_POINTS),
                "noise": number(0.0, MOTION_NOISE_LIMIT), "restart": optional_positive,
                "restart_roles": choice(*RESTART_ROLES),
                "segmenter": text, "threshold": number(0.0, 1.0), "pred_gate": switch("off", "on"),
                "arm_occlusion": switch("off", "on"), "forget": integer(0), "confirm": integer(1),
                "corruption": choice(*CORRUPTIONS), "p": number(0.0, 1.0),
                "corrupt_gate": switch("off", "on"), "split": choice("test", "val"), "dataset": text}


def run_locator_accuracy(argv: list[str]) -> None:
    from objdis.experiments import locator_accuracy as la
    from objdis.perception.corruption import MaskCorruption
    from objdis.perception.locator import LocatorConfig

    name = "locator-accuracy"
    a = parse(name, argv, LOCATOR_KEYS)
    kw = dict(episodes=a.get("episodes", 200), gate=a.get("gate", True), width=a.get("width", 224),
              weighting=a.get("weighting", "count"), motion_noise=a.get("noise", 0.0), restart_m=a.get("restart"),
              segmenter=a.get("segmenter"), restart_roles=a.get("restart_roles", "source"),
              pred_gate=a.get("pred_gate", False), threshold=a.get("threshold"),
              mode_radius_m=a.get("mode_radius", 0.3), corrupt_gate=a.get("corrupt_gate", False),
              split=a.get("split", "test"), frame_point=a.get("frame_point", "mean"),
              arm_occlusion=a.get("arm_occlusion", True), forget_after=a.get("forget", 0),
              confirm_frames=a.get("confirm", 1))
    try:  # every setting checked by the classes that take it, before any episode
        LocatorConfig(weighting=kw["weighting"], restart_m=kw["restart_m"], restart_roles=kw["restart_roles"],
                      mode_radius_m=kw["mode_radius_m"], frame_point=kw["frame_point"], forget_after=kw["forget_after"],
                      confirm_frames=kw["confirm_frames"])
        corruption = MaskCorruption(a.get("corruption", "none"), a.get("p", 1.0))
    except ValueError as e:
        raise UserError(f"{name}: {e}") from None
    if kw["segmenter"] is not None:
        check_segmenter(name, kw["segmenter"])
    steps = la.run(**kw, corruption=corruption, dataset=a.get("dataset", "data/tasks"))
    out = run_folder(name)
    atomic_write_text(out / "steps.csv", steps.to_csv(index=False))
    what = la.description(**{k: v for k, v in kw.items() if k != "episodes"}, corruption=corruption)
    for line in la.summary_lines(steps, what):
        typer.echo(line)
    typer.echo(f"wrote {out / 'steps.csv'}")


OPERATING_POINT_KEYS = {"segmenter": text, "episodes": integer(1), "every": integer(1),
                        "thresholds": numbers(0.0, 1.0), "min_pixels": integer(0), "seed": integer(0),
                        "split": choice("test", "val"), "record": switch("false", "true"), "dataset": text,
                        "presence_thresholds": numbers(0.0, 1.0)}


def run_mask_operating_point(argv: list[str]) -> None:
    from objdis.experiments import mask_operating_point as mop

    name = "mask-operating-point"
    a = parse(name, argv, OPERATING_POINT_KEYS)
    if "segmenter" not in a:
        raise UserError(f"{name}: name the segmenter: segmenter=<model.pt>; usage: {USAGES[name]}")
    segmenter, split, record = a["segmenter"], a.get("split", "test"), a.get("record", False)
    if record and split != "val":
        raise UserError(f"{name}: record=true chooses the threshold the segmenter keeps: only on split=val "
                        "(not the test tasks)")
    if check_segmenter(name, segmenter).get("dropped") and record:
        raise UserError(f"{name}: {segmenter} is a shipped segmenter (written once): record on the trained model.pt")
    thresholds = a.get("thresholds", (0.5, 0.9, 0.95, 0.98, 0.99, 0.995))
    every = a.get("every", 2)
    frames = mop.run(segmenter, a.get("episodes", 12), every, thresholds, a.get("seed", 0),
                     dataset=a.get("dataset", "data/tasks"), split=split)
    out = run_folder(name)
    atomic_write_text(out / "frames.csv", frames.to_csv(index=False))
    presence = (a.get("presence_thresholds", mop.PRESENCE_THRESHOLDS) if "presence" in frames else (None,))
    points = mop.operating_points(frames, thresholds, a.get("min_pixels", 20), presence)
    for line in mop.summary_lines(points):
        typer.echo(line)
    typer.echo(f"wrote {out / 'frames.csv'} ({segmenter}, {frames.task.nunique()} {split} episodes, "
               f"every {every} steps)")
    if record:
        pt, best, roles = mop.record_threshold(segmenter, points)
        typer.echo(f"mask threshold {best:g}" + ("" if pt is None else f", presence threshold {pt:g}")
                   + f" (most detection frames per false-alarm frame, both roles), recorded in {segmenter}")
        for role, (rpt, rt) in roles.items():
            typer.echo(f"{role}'s masks: presence {'none' if rpt is None else f'{rpt:g}'}, mask threshold {rt:g} "
                       f"(the most detections with >= "
                       f"{mop.TARGET_RATIO:g} detection frames per false-alarm frame, else the best ratio)")


FEATURE_PROBE_KEYS = {"frames": integer(1), "min_pixels": integer(1), "size": integer(8), "segmenter": text,
                      "threads": integer(1), "data": text, "queries": text}


def run_feature_probe(argv: list[str]) -> None:
    import torch

    from objdis.experiments import feature_probe

    name = "feature-probe"
    a = parse(name, argv, FEATURE_PROBE_KEYS)
    if "segmenter" in a:
        check_segmenter(name, a["segmenter"])
    torch.set_num_threads(a.pop("threads", 2))
    for line in feature_probe.probe(**a):
        typer.echo(line)


def run_failure_modes(argv: list[str]) -> None:
    """Arguments: row names or episodes.csv paths, and ``out=<csv>`` (the table written there too)."""
    import pandas as pd

    from objdis.experiments.failure_modes import failure_table

    name = "failure-modes"
    given = parse(name, [a for a in argv if a.startswith("out=")], {"out": text})
    agents = [a for a in argv if not a.startswith("out=")]
    if not agents:
        raise UserError(f"{name}: name an agent row or an episodes.csv; usage: {USAGES[name]}")
    table = failure_table(agents)
    with pd.option_context("display.width", 200, "display.max_columns", None, "display.max_rows", None):
        typer.echo(table.T.round(1).to_string())  # a measure a line, an agent a column: 20 measures stay readable
    if "out" in given:
        atomic_write_text(Path(given["out"]), table.to_csv())


def labelled_folders(value: str) -> dict[str, str]:
    """``label:folder,label:folder`` as {label: folder} (labels unique)."""
    out = {}
    for item in value.split(","):
        label, colon, folder = item.strip().partition(":")
        if not colon or not label or not folder:
            raise ValueError(f"expected label:folder, got {item!r}")
        if label in out:
            raise ValueError(f"the label {label!r} is given twice")
        out[label] = folder
    return out


SEG_CURVES_KEYS = {"runs": labelled_folders, "title": text, "out": text}


def run_seg_curves(argv: list[str]) -> None:
    from objdis.experiments import seg_curves
    from objdis.media import write_png

    name = "seg-curves"
    a = parse(name, argv, SEG_CURVES_KEYS)
    if "runs" not in a:
        raise UserError(f"{name}: name the runs: runs=<label>:<train_seg.out>,...; usage: {USAGES[name]}")
    try:
        table = seg_curves.curves(a["runs"])
    except ValueError as e:
        raise UserError(f"{name}: runs: {e}") from None
    out = Path(a["out"]) if "out" in a else run_folder(name)
    atomic_write_text(out / "curves.csv", table.to_csv(index=False))
    title = a.get("title", "segmenter training: validation after each epoch (" + ", ".join(a["runs"]) + ")")
    write_png(out / "val_curves.png", seg_curves.plot(table, title))
    for line in seg_curves.summary_lines(table):
        typer.echo(line)
    typer.echo(f"wrote {out / 'curves.csv'} and {out / 'val_curves.png'}")


PRESENCE_KEYS = {"segmenter": text, "split": choice("val", "test"), "frames": integer(1), "min_pixels": integer(1),
                 "seed": integer(0), "threads": integer(1), "data": text, "queries": text}


def run_presence(argv: list[str]) -> None:
    import torch

    from objdis.experiments import presence
    from objdis.perception.seg_model import Segmenter

    name = "presence"
    a = parse(name, argv, PRESENCE_KEYS)
    if "segmenter" not in a:
        raise UserError(f"{name}: name the segmenter: segmenter=<model.pt>; usage: {USAGES[name]}")
    check_segmenter(name, a["segmenter"])
    torch.set_num_threads(a.get("threads", 2))
    seg = Segmenter(a["segmenter"])
    try:
        pairs = presence.pair_scores(seg, a.get("data", "data/seg"), a.get("queries", "data/queries"),
                                     a.get("split", "val"), a.get("frames", 400), a.get("seed", 0))
    except ValueError as e:
        raise UserError(f"{name}: segmenter: {e}") from None
    table = presence.by_category(pairs, a.get("min_pixels", 20))
    out = run_folder(name)
    atomic_write_text(out / "pairs.csv", pairs.to_csv(index=False))
    atomic_write_text(out / "by_category.csv", table.to_csv(index=False))
    for line in presence.summary_lines(pairs, table):
        typer.echo(line)
    typer.echo(f"wrote {out / 'pairs.csv'} and {out / 'by_category.csv'} ({a['segmenter']})")
