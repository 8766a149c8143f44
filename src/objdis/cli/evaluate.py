"""`objdis eval policy=random|expert split=val|test`: the fixed task set, per-episode and summary CSVs
and a summary picture (objdis.experiments.evaluation)."""

from __future__ import annotations

import typer

from objdis.config import load_config
from objdis.errors import UserError
from objdis.runs import run_folder


def run_eval(overrides: list[str], progress: bool = True) -> None:
    from objdis.cli.settings import eval_settings
    from objdis.cli.shorthands import eval_shorthands
    from objdis.experiments.evaluation import evaluate_policy
    from objdis.task.dataset import load_tasks, task_subset
    from objdis.task.policies import NoisyExpert

    overrides = eval_shorthands(list(overrides))
    cfg = load_config(overrides)
    run_cfg, ev, env_cfg = eval_settings(cfg)  # every key checked, the dataset's manifest against the env
    if ev.agent is not None:
        ev = agent_policy(cfg, ev)
    tasks = load_tasks(ev.dataset_dir, ev.split)
    if ev.categories is not None:  # e.g. the zero-shot table's seen / novel objects
        tasks = [t for t in tasks if t.source in ev.categories and t.destination in ev.categories]
        if not tasks:
            raise UserError(f"eval.categories: no {ev.split} task has both objects among {list(ev.categories)}")
    tasks = task_subset(tasks, ev.episodes, ev.subset_seed)
    env_source, policy, name = env_cfg, ev.policy, ev.policy
    if ev.expert_noise > 0:
        if ev.policy != "expert" or ev.checkpoint is not None:
            raise UserError("eval.expert_noise applies to policy=expert only (no checkpoint, no trained agent)")
        policy = NoisyExpert(ev.expert_noise)
        name = str(policy)
    if ev.checkpoint is not None:
        env_source, policy, name = trained_policy(cfg, overrides, ev, env_cfg)
    with run_folder(cfg, f"eval-{name}-{ev.split}") as run:
        report = evaluate_policy(env_source, policy, ev.split, tasks, run, seed=run_cfg.seed,
                                 workers=ev.workers, progress=progress, random_prefix=ev.random_prefix,
                                 name=name, videos=ev.videos, paths=ev.paths)
    typer.echo(report.line())
    typer.echo(f"wrote {', '.join(str(f) for f in report.files)}")


def agent_policy(cfg, ev):
    """``ev`` with eval.agent's policy: the row's shipped file (agents.ship_dir/<row>.pt) or random / expert."""
    from dataclasses import replace

    from objdis.cli.agents import agents_settings
    from objdis.errors import UserError
    from objdis.experiments import agents as ag

    if ev.checkpoint is not None:
        raise UserError("eval.agent and eval.checkpoint both name a policy: give one")
    s = agents_settings(cfg)
    if ev.agent not in s.rows:
        raise UserError(f"eval.agent: no row {ev.agent!r} in agents={s.profile}; rows: {', '.join(s.rows)}")
    row = s.rows[ev.agent]
    if row.policy:
        return replace(ev, policy=row.policy)
    path = ag.shipped(s, ev.agent)
    if not path.is_file():
        raise UserError(f"eval.agent={ev.agent}: {path} does not exist: train and ship it with "
                        f"objdis agents run agents=<profile> 'agents.only=[{ev.agent}]'")
    return replace(ev, checkpoint=str(path))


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
    trained = header.get("masks_segmenter")  # a predicted-mask policy's masks (None: GT masks, or no such key)
    try:
        stack = trained_policy_stack(cfg, overrides, header, env_cfg)
    except UserError as e:
        if trained and "needs a segmenter" in str(e):
            raise UserError(f"{e}; {ev.checkpoint} was trained with the masks of {trained['file']}: "
                            f"segmenter.checkpoint={trained['file']}") from None
        raise
    if trained and stack.segmenter is not None:
        from objdis.train.run_header import masks_segmenter

        if masks_segmenter(stack)["sha256"] != trained["sha256"]:  # on purpose in the segmentation table
            typer.echo(f"note: the masks come from {stack.segmenter.checkpoint}, not from the segmenter "
                       f"{ev.checkpoint} was trained with ({trained['file']})", err=True)
    name = f"{header['spec']['name']}-{stack.perception.masks}"
    return stack, TrainedPolicyRef(str(ev.checkpoint), ev.sample), name
