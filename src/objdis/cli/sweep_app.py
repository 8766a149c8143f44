"""The Hydra application behind `objdis ablate`: one job per point of a sweep's grid, run by Hydra's multirun
with whichever launcher is chosen (basic, joblib, submitit_slurm / submitit_local).

    python -m objdis.cli.sweep_app --multirun +sweep=<name> [hydra/launcher=joblib] [overrides]

A job is one `objdis eval` in the job's process (the sweep's constant ``sweep.eval`` overrides, the job's grid
values, the pass-through overrides) writing into the job's folder; a job whose ``done.json`` matches what
it would run is skipped, so a sweep cut off halfway continues where it stopped (done.json also keeps how long
the job's eval took, so a sweep's wall time can be summed over the runs that finished its jobs). A job at the sweep's
``sweep.identity`` point (e.g. masks kept with p=1, no motion noise) is the agent's own test evaluation: it
takes the row's shipped record (agents.ship_dir/<row>.eval.json) instead of evaluating it again, when that
record is of the same policy file and tasks and every other override of the job was in the record's command
(`objdis ablate ... reuse=false`: evaluate it anyway). `objdis ablate` is the way in: it checks the names and
overrides first and gathers the results afterwards (objdis.experiments.sweeps).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from objdis.config import conf_dir
from objdis.hashing import file_sha256
from objdis.runs import atomic_write_text

DONE = "done.json"
OWN_PREFIXES = ("+sweep=", "sweep=", "++sweep.", "+experiment=", "experiment=", "hydra.", "hydra/")


def job_overrides(cfg: DictConfig, a, task_overrides: list[str]) -> list[str]:
    """The eval command's overrides of this job: the agents' profile and test tasks (the same as the agents
    table's), the sweep's constant ones, then the job's own (its grid values and the pass-through ones), with
    ``eval.agent=<row>`` resolved to the row's shipped file (the job's out_dir moves ${out_dir}-relative paths)."""
    from objdis.experiments import agents as ag

    out = [f"profile={a.profile}", *a.eval.overrides(), *[str(o) for o in cfg.sweep.eval],
           f"segmenter.checkpoint='{Path(job_segmenter(cfg, a, task_overrides)).resolve()}'"]  # (out_dir moves)
    for o in task_overrides:
        if o.startswith(OWN_PREFIXES):
            continue
        key, _, value = o.partition("=")
        if key in ("out_dir", "profile"):  # the job writes into its own folder; the agents' profile is first
            continue
        if key in ("eval.agent", "agent") and value in a.rows:
            row = a.rows[value]
            o = f"eval.policy={row.policy}" if row.policy else f"eval.checkpoint={ag.shipped(a, value).resolve()}"
        out.append(o)
    return out


def job_segmenter(cfg: DictConfig, a, task_overrides: list[str]) -> str:
    """The segmenter file of the job's predicted masks: the agents' shipped one (agents.mask_segmenter or
    agents.segmenter, what their rows were trained and evaluated with) for the conditional segmenter, and
    agents.category_segmenter for the category one (the segmentation table's category arm), unless the job names a
    file; else the composed segmenter.checkpoint."""
    given = dict(o.partition("=")[::2] for o in [*task_overrides, *map(str, cfg.sweep.eval)])
    given = {k.lstrip("+~"): v for k, v in given.items()}
    model = given.get("segmenter_model", "conditional")
    if (a.mask_segmenter or a.segmenter) and "segmenter.checkpoint" not in given and model == "conditional":
        return str(a.mask_segmenter or a.segmenter)
    if a.category_segmenter and "segmenter.checkpoint" not in given and model == "category":
        return str(a.category_segmenter)
    return str(cfg.segmenter.checkpoint)


def done_key(overrides: list[str], policy_file: str | None) -> dict:
    return {"overrides": overrides, "policy_sha256": file_sha256(policy_file) if policy_file else None}


def same_job(done: dict, key: dict) -> bool:
    """Whether a done.json is of the job ``key`` describes: all but its ``seconds`` (how long the job's eval
    took, written beside the key; 0 for a reused record) the same."""
    return {k: v for k, v in done.items() if k != "seconds"} == key


@hydra.main(config_path=str(conf_dir()), config_name="config", version_base="1.3")
def job(cfg: DictConfig) -> None:
    hc = HydraConfig.get()
    out = Path(hc.runtime.output_dir)
    from objdis.config import build
    from objdis.experiments.agents import AgentsSettings

    a = build(AgentsSettings, cfg.agents, "agents")
    overrides = job_overrides(cfg, a, list(hc.overrides.task))
    policy_file = resolve_policy_file(overrides)
    key = done_key(overrides, policy_file)
    record = shipped_equivalent(cfg, a, list(hc.overrides.task), list(hc.sweeper.params or {}))
    if record is not None:
        key["reused_from"] = str(record[0])
    marker = out / DONE
    if marker.is_file():
        try:
            if same_job(json.loads(marker.read_text()), key):
                print(f"[sweep] {out.name}: done already, skipped", flush=True)
                return
        except json.JSONDecodeError:
            pass
    if record is not None:
        import pandas as pd

        path, summary = record
        print(f"[sweep] {out.name}: the agent's own test evaluation, reused from {path}", flush=True)
        atomic_write_text(out / "eval-reused" / "latest" / "summary.csv", pd.DataFrame([summary]).to_csv(index=False))
        atomic_write_text(marker, json.dumps({**key, "seconds": 0.0}, indent=1))
        return
    from objdis.cli.evaluate import run_eval
    from objdis.errors import UserError

    print(f"[sweep] {out.name}: objdis eval {' '.join(overrides)}", flush=True)
    t0 = time.monotonic()
    try:  # in this process: the job's process has its imports already (a fresh one cost ~4 s a job)
        run_eval([*overrides, f"out_dir='{out}'"])  # (quoted: = and , in the folder's name)
    except UserError as e:
        raise RuntimeError(f"objdis eval for {out.name}: {e}") from None
    atomic_write_text(marker, json.dumps({**key, "seconds": time.monotonic() - t0}, indent=1))


def shipped_equivalent(cfg: DictConfig, a, task_overrides: list[str], grid_keys: list[str]) \
        -> tuple[Path, dict] | None:
    """(record file, its summary row) when this job is the row's own test evaluation: every grid key is
    ``eval.agent`` or a ``sweep.identity`` key at its identity value; the row's shipped record is of its current
    policy file and tasks (what the agents table trusts); every pass-through override (not the grid's, not the
    sweep's, not agents.*) appears verbatim in the record's eval command. Else None: the job evaluates."""
    from objdis.experiments import agents as ag

    identity = {str(k): str(v) for k, v in (cfg.sweep.get("identity") or {}).items()}
    if not identity or not cfg.sweep.get("reuse", True):
        return None
    values = dict(o.partition("=")[::2] for o in task_overrides if not o.startswith(OWN_PREFIXES))
    row = values.get("eval.agent")
    if any(k != "eval.agent" and k not in identity for k in grid_keys) or not all(
            same_value(values.get(k), v) for k, v in identity.items()):
        return None
    if row not in a.rows:
        return None
    summary = ag.shipped_eval_row(a, row, columns=None)
    if summary is None:
        return None
    command = [canonical(o) for o in json.loads(ag.shipped_eval(a, row).read_text()).get("eval_command", "").split()]
    passed = [canonical(o) for o in task_overrides if not o.startswith(OWN_PREFIXES)
              and o.partition("=")[0] not in grid_keys and not o.startswith(("agents", "out_dir=", "profile="))]
    if any(o not in command for o in passed):
        return None
    return ag.shipped_eval(a, row), summary


def canonical(override: str) -> str:
    """The override as a comparison reads it: a boolean's value in lower case (Hydra's multirun hands a job
    ``key=False`` for the ``key=false`` typed, and the record's command holds what was typed)."""
    key, eq, value = override.partition("=")
    return f"{key}={value.lower()}" if eq and value.lower() in ("true", "false") else override


def same_value(given: str | None, identity: str) -> bool:
    if given is None:
        return False
    try:
        return float(given) == float(identity)
    except ValueError:
        return given == identity


def resolve_policy_file(overrides: list[str]) -> str | None:
    """The policy file a job evaluates (for the done check: a re-shipped file re-runs the job)."""
    values = dict(o.split("=", 1) for o in overrides if "=" in o)
    return values.get("eval.checkpoint", values.get("checkpoint"))


if __name__ == "__main__":
    job()
