"""Layer 0: the source tree's shape: arrows point one way, no private reach-ins.

Each check walks every module and reports all of its violations at once (file and line), as one test."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "objdis"
FILES = sorted(p for p in SRC.rglob("*.py"))
# the pipeline's floors, lowest first: a module may import its own floor and those below it
FLOORS = ["sim", "task", "data", "perception", "policy", "train", "experiments", "cli"]
# the shared modules, below every floor
SHARED = {"errors", "config", "runs", "media", "formats", "parallel", "manifests", "hashing", "stage_clock", "__init__",
          "__main__"}


def floor_of(module: str) -> int | None:
    parts = module.split(".")
    if module == "objdis":
        return -1
    if parts[0] != "objdis":
        return None
    head = parts[1]
    if head in SHARED:
        return -1
    return FLOORS.index(head) if head in FLOORS else None


def module_name(path: Path) -> str:
    rel = path.relative_to(SRC.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def import_violations(path: Path) -> list[str]:
    rel = path.relative_to(SRC)
    name = module_name(path)
    me = floor_of(name)
    if me is None:
        return [f"{rel}: {name} is not on a floor of the pipeline {FLOORS} nor a shared module {sorted(SHARED)}"]
    if name == "objdis.__main__":
        return []  # the entry point calls the CLI
    bad = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            mods = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            mods = [node.module]
        else:
            continue
        for mod in mods:
            other = floor_of(mod)
            if other is None or other == -1:
                continue
            if me == -1:
                bad.append(f"{rel}:{node.lineno}: {name} (shared, below every floor) imports {mod}")
            elif other > me:
                bad.append(f"{rel}:{node.lineno}: {name} (floor {FLOORS[me]}) imports {mod} (floor {FLOORS[other]})")
    return bad


def private_name_violations(path: Path) -> list[str]:
    rel = path.relative_to(SRC)
    bad = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
            v = node.value
            if isinstance(v, ast.Name) and v.id in ("self", "cls"):
                continue
            if isinstance(v, ast.Call) and isinstance(v.func, ast.Name) and v.func.id == "super":
                continue
            bad.append(f"{rel}:{node.lineno}: .{node.attr}")
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("objdis"):
            bad += [f"{rel}:{node.lineno}: import {a.name}" for a in node.names if a.name.startswith("_")]
    return bad


def test_imports_point_down_the_pipeline():
    assert FILES
    bad = [v for path in FILES for v in import_violations(path)]
    assert not bad, "modules off the pipeline's floors, or imports that point up it:\n" + "\n".join(bad)


def test_no_private_name_used_outside_its_module():
    assert FILES
    bad = [v for path in FILES for v in private_name_violations(path)]
    assert not bad, "private names of other modules/objects used:\n" + "\n".join(bad)
