"""`objdis eval policy=random|expert split=val|test`: the fixed task set, per-episode and summary CSVs
and a summary picture (objdis.experiments.evaluation)."""

from __future__ import annotations

import typer

from objdis.config import load_config
from objdis.runs import run_folder


def run_eval(overrides: list[str], progress: bool = True) -> None:
    from objdis.cli.settings import eval_settings
    from objdis.cli.shorthands import eval_shorthands
    from objdis.experiments.evaluation import evaluate_policy
    from objdis.task.dataset import load_tasks, task_subset

    overrides = eval_shorthands(list(overrides))
    cfg = load_config(overrides)
    run_cfg, ev, env_cfg = eval_settings(cfg)  # every key checked, the dataset's manifest against the env
    tasks = task_subset(load_tasks(ev.dataset_dir, ev.split), ev.episodes, ev.subset_seed)
    env_source, policy, name = env_cfg, ev.policy, ev.policy
    if ev.checkpoint is not None:
        env_source, policy, name = trained_policy(cfg, overrides, ev, env_cfg)
    with run_folder(cfg, f"eval-{name}-{ev.split}") as run:
        report = evaluate_policy(env_source, policy, ev.split, tasks, run, seed=run_cfg.seed,
                                 workers=ev.workers, progress=progress, random_prefix=ev.random_prefix,
                                 name=name, videos=ev.videos)
    typer.echo(report.line())
    typer.echo(f"wrote {', '.join(str(f) for f in report.files)}")


def trained_policy(cfg, overrides: list[str], ev, env_cfg):
    """(env stack, policy reference, run name) of eval.checkpoint: the header read and checked up front."""
    from objdis.cli.settings import trained_policy_stack
    from objdis.errors import UserError
    from objdis.policy import checkpoint
    from objdis.policy.query_features import bank_fingerprint
    from objdis.task.queries import QueryBank
    from objdis.train.evaluate import TrainedPolicyRef

    try:
        _, header = checkpoint.load(ev.checkpoint)
    except ValueError as e:
        raise UserError(f"eval.checkpoint: {e}") from None
    try:
        bank = QueryBank(cfg.paths.queries)
    except ValueError as e:
        raise UserError(f"paths.queries: {e}") from None
    if bank_fingerprint(bank) != header["query_extractor"]["bank"]:
        raise UserError(f"eval.checkpoint: {ev.checkpoint} was trained with another query bank than "
                        f"{cfg.paths.queries} (its rows differ): regenerate it with objdis gen-dataset dataset=queries "
                        "and the policy's profile, or set paths.queries")
    stack = trained_policy_stack(cfg, overrides, header, env_cfg)
    name = f"{header['spec']['name']}-{stack.perception.masks}"
    return stack, TrainedPolicyRef(str(ev.checkpoint), ev.sample), name
