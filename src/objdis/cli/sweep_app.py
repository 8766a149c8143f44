"""The Hydra application behind `objdis ablate`: one job per point of a sweep's grid, run by Hydra's multirun
with whichever launcher is chosen (basic, joblib, submitit_slurm / submitit_local).

    python -m objdis.cli.sweep_app --multirun +sweep=<name> [hydra/launcher=joblib] [overrides]

A job is one `objdis eval` in the job's process (the sweep's constant ``sweep.eval`` overrides, the job's grid
values, the pass-through overrides) writing into the job's folder; a job whose ``done.json`` matches what
it would run is skipped, so a sweep cut off halfway continues where it stopped. `objdis ablate` is the way
in: it checks the names and overrides first and gathers the results afterwards (objdis.experiments.sweeps).
"""

from __future__ import annotations

import json
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from objdis.config import conf_dir
from objdis.runs import atomic_write_text

DONE = "done.json"
OWN_PREFIXES = ("+sweep=", "sweep=", "+experiment=", "experiment=", "hydra.", "hydra/")


def job_overrides(cfg: DictConfig, task_overrides: list[str]) -> list[str]:
    """The eval command's overrides of this job: the agents' profile and test tasks (the same as the agents
    table's), the sweep's constant ones, then the job's own (its grid values and the pass-through ones), with
    ``eval.agent=<row>`` resolved to the row's shipped file (the job's out_dir moves ${out_dir}-relative paths)."""
    from objdis.config import build
    from objdis.experiments import agents as ag

    a = build(ag.AgentsSettings, cfg.agents, "agents")
    out = [f"profile={a.profile}", *a.eval.overrides(), *[str(o) for o in cfg.sweep.eval],
           f"segmenter.checkpoint='{Path(str(cfg.segmenter.checkpoint)).resolve()}'"]  # (it follows out_dir: moved)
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


def done_key(overrides: list[str], policy_file: str | None) -> dict:
    from objdis.experiments.agents import sha256

    return {"overrides": overrides, "policy_sha256": sha256(Path(policy_file)) if policy_file else None}


@hydra.main(config_path=str(conf_dir()), config_name="config", version_base="1.3")
def job(cfg: DictConfig) -> None:
    hc = HydraConfig.get()
    out = Path(hc.runtime.output_dir)
    overrides = job_overrides(cfg, list(hc.overrides.task))
    policy_file = resolve_policy_file(overrides)
    key = done_key(overrides, policy_file)
    marker = out / DONE
    if marker.is_file():
        try:
            if json.loads(marker.read_text()) == key:
                print(f"[sweep] {out.name}: done already, skipped", flush=True)
                return
        except json.JSONDecodeError:
            pass
    from objdis.cli.evaluate import run_eval
    from objdis.errors import UserError

    print(f"[sweep] {out.name}: objdis eval {' '.join(overrides)}", flush=True)
    try:  # in this process: the job's process has its imports already (a fresh one cost ~4 s a job)
        run_eval([*overrides, f"out_dir='{out}'"])  # (quoted: = and , in the folder's name)
    except UserError as e:
        raise RuntimeError(f"objdis eval for {out.name}: {e}") from None
    atomic_write_text(marker, json.dumps(key, indent=1))


def resolve_policy_file(overrides: list[str]) -> str | None:
    """The policy file a job evaluates (for the done check: a re-shipped file re-runs the job)."""
    values = dict(o.split("=", 1) for o in overrides if "=" in o)
    return values.get("eval.checkpoint", values.get("checkpoint"))


if __name__ == "__main__":
    job()
