"""Layer 0: the source tree's shape: arrows point one way, no private reach-ins, files a person can hold."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "objdis"
FILES = sorted(p for p in SRC.rglob("*.py"))
# the pipeline's floors, lowest first: a module may import its own floor and those below it
FLOORS = ["sim", "task", "data", "perception", "policy", "train", "experiments", "cli"]
SHARED = {"errors", "config", "runs", "media", "formats", "parallel", "manifests", "hashing", "__init__", "__main__"}  # below every floor
MAX_LINES = 400
LONG_FILES: dict[str, str] = {}  # relative path -> why it may be longer (none today)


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


def imports(tree: ast.AST) -> list[str]:
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append(node.module)
    return out


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(SRC)))
def test_imports_point_down_the_pipeline(path):
    name = module_name(path)
    me = floor_of(name)
    assert me is not None, f"{name}: not on a floor of the pipeline {FLOORS} nor a shared module {sorted(SHARED)}"
    if name == "objdis.__main__":
        return  # the entry point calls the CLI
    for mod in imports(ast.parse(path.read_text())):
        other = floor_of(mod)
        if other is None or other == -1:
            continue
        assert me != -1, f"{name} (shared, below every floor) imports {mod}"
        assert other <= me, f"{name} (floor {FLOORS[me]}) imports {mod} (floor {FLOORS[other]})"


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(SRC)))
def test_no_private_name_used_outside_its_module(path):
    tree = ast.parse(path.read_text())
    bad = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
            v = node.value
            if isinstance(v, ast.Name) and v.id in ("self", "cls"):
                continue
            if isinstance(v, ast.Call) and isinstance(v.func, ast.Name) and v.func.id == "super":
                continue
            bad.append(f"line {node.lineno}: .{node.attr}")
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("objdis"):
            bad += [f"line {node.lineno}: import {a.name}" for a in node.names if a.name.startswith("_")]
    assert not bad, f"{path.relative_to(SRC)} uses private names of other modules/objects: {bad}"


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(SRC)))
def test_files_a_person_can_hold_in_their_head(path):
    rel = str(path.relative_to(SRC))
    n = len(path.read_text().splitlines())
    assert n <= MAX_LINES or rel in LONG_FILES, f"{rel} has {n} lines (> {MAX_LINES})"
