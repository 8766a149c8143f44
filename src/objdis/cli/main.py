"""`objdis` command line. Every command takes Hydra overrides: `objdis demo scene=12 profile=tiny`."""

from __future__ import annotations

import sys

import typer
from typer.exceptions import TyperException

from objdis.cli.shorthands import shorthands
from objdis.errors import UserError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="Object Displacement (ObjDis) and m-VOLE on MuJoCo. Each command takes Hydra overrides "
    "(key=value, group=option), composed from conf/config.yaml.",
)
bench_app = typer.Typer(no_args_is_help=True, help="Speed benchmarks (ratios measured in one run).")
app.add_typer(bench_app, name="bench")
diagnose_app = typer.Typer(no_args_is_help=True, help="One-off measurements that docs/benchmarks.md and the "
                           "Readings quote; each takes key=value arguments (its own, not Hydra overrides).")
app.add_typer(diagnose_app, name="diagnose")

OVERRIDES = typer.Argument(None, help="Hydra overrides, e.g. scene=12 profile=tiny env.width=128", show_default=False)


@app.command(context_settings={"allow_extra_args": False})
def demo(overrides: list[str] = OVERRIDES):
    """Roll out one episode in a kitchen; write an mp4 and a PNG strip (egocentric RGB, depth,
    segmentation, top-down) into outputs/demo/<time>/."""
    from objdis.cli.demo import run_demo

    run_demo(overrides or [])


@app.command("gen-dataset")
def gen_dataset(overrides: list[str] = OVERRIDES):
    """Generate a dataset: dataset=tasks (reachable poses, placement pools, the fixed val/test task
    sets -> data/tasks/) or dataset=queries (canonical query crops -> data/queries/). Resumable."""
    from objdis.cli.gen_dataset import run_gen_dataset

    run_gen_dataset(overrides or [])


@app.command("train-seg")
def train_seg(overrides: list[str] = OVERRIDES):
    """Train the conditional segmenter on the segmentation frames (paths.seg) with query images from
    paths.queries; writes checkpoint.pt, model.pt and metrics.csv into train_seg.out. resume=true
    continues an interrupted run from its last checkpoint."""
    from objdis.cli.train_seg import run_train_seg

    run_train_seg(shorthands(overrides or [], "train_seg", ("resume", "epochs", "device")))


@app.command("eval-seg")
def eval_seg(overrides: list[str] = OVERRIDES):
    """Score the trained segmenter (segmenter.checkpoint): IoU, precision, recall and miss rate by
    category and object size, on the segmentation test split and on frames of ObjDis test episodes run
    by the expert; CSVs and a plot into outputs/eval-seg/<time>/."""
    from objdis.cli.eval_seg import run_eval_seg

    run_eval_seg(overrides or [])


@app.command("train-policy")
def train_policy(overrides: list[str] = OVERRIDES):
    """Train a policy (model=nomask|mdm|locmdm|mvole|armpointnav, mask=gt|pred, trainer=ppo|bc|dagger)
    on the train kitchens; checkpoint.pt, policy.pt, metrics.csv and TensorBoard files into
    train_policy.out. resume=true continues from the last checkpoint. Under torchrun: DD-PPO."""
    from objdis.cli.train_policy import run_train_policy

    run_train_policy(overrides or [])  # it applies the shorthands (mask=, trainer=, resume=, ...)


@app.command("eval")
def evaluate(overrides: list[str] = OVERRIDES):
    """Evaluate a policy (eval.policy=random|expert, or policy=... ) on the fixed val/test tasks of
    paths.tasks; writes episodes.csv, summary.csv, summary_by_pair.csv and summary.png into
    outputs/eval-<policy>-<split>/<time>/ (outputs/eval-<policy>-<split>/latest: the newest)."""
    from objdis.cli.evaluate import run_eval

    run_eval(overrides or [])  # it applies the shorthands (policy=, split=, checkpoint=, mask=, ...)


@bench_app.command("env")
def bench_env(overrides: list[str] = OVERRIDES):
    """Steps/s of raw mj_step, of the render passes alone and of the full env step, for each
    resolution, in one process and in N processes (bench.processes)."""
    from objdis.cli.bench import run_bench_env
    from objdis.cli.settings import bench_settings
    from objdis.config import load_config

    bench_settings(load_config(overrides or []))  # every key checked before the run folder exists
    run_bench_env(overrides or [])


@bench_app.command("perception")
def bench_perception(overrides: list[str] = OVERRIDES):
    """The location estimator's and the conditional segmenter's ms per frame beside the env step's, timed in
    the same run (bench.resolutions, bench.steps; segmenter.checkpoint, or an untrained one of the same speed)."""
    from objdis.cli.bench import run_bench_perception
    from objdis.cli.settings import bench_settings
    from objdis.config import load_config

    bench_settings(load_config(overrides or []))  # every key checked before the run folder exists
    run_bench_perception(overrides or [])


@bench_app.command("train")
def bench_train(overrides: list[str] = OVERRIDES):
    """End-to-end training frames/s (envs + expert labels + inference + update) against env-only frames/s
    with the same worker layout, in one run, for the composed train-policy settings (model=, trainer=, ...)."""
    from objdis.cli.bench import run_bench_train

    run_bench_train(overrides or [])


ARGUMENTS = typer.Argument(None, help="key=value arguments (listed above)", show_default=False)


@diagnose_app.command("locator-accuracy")
def diagnose_locator_accuracy(args: list[str] = ARGUMENTS):
    """How far m-VOLE's location estimate is from the object, the expert driving on seeded test tasks.

    Arguments (defaults): episodes=200 gate=on|off width=224 weighting=count|recency|mode mode_radius=0.3
    frame_point=mean|median noise=0 (LoCoBot motion noise) restart=none|<m> restart_roles=source|both
    segmenter=<model.pt> (predicted masks) threshold=<p> pred_gate=off|on arm_occlusion=on|off forget=0 confirm=1
    corruption=none|missing|partial|confusion p=<p> corrupt_gate=off|on split=test|val dataset=data/tasks.
    Writes outputs/locator-accuracy/<time>/steps.csv, prints a line a role."""
    from objdis.cli.diagnose import run_locator_accuracy

    run_locator_accuracy(args or [])


@diagnose_app.command("mask-operating-point")
def diagnose_mask_operating_point(args: list[str] = ARGUMENTS):
    """A segmenter's detections against false alarms by threshold on task frames, the expert driving.

    Arguments (defaults): segmenter=<model.pt> (required) episodes=12 every=2
    thresholds=0.5,0.9,0.95,0.98,0.99,0.995 presence_thresholds=0.1,0.3,0.5,0.7,0.9 (a segmenter with a
    presence output) min_pixels=20 seed=0 split=test|val record=false|true (split=val: the best thresholds written
    into the model file) dataset=data/tasks. Writes outputs/mask-operating-point/<time>/frames.csv, prints a line a
    role and threshold."""
    from objdis.cli.diagnose import run_mask_operating_point

    run_mask_operating_point(args or [])


@diagnose_app.command("feature-probe")
def diagnose_feature_probe(args: list[str] = ARGUMENTS):
    """How well frozen trunks' features tell the categories apart on seg test crops (no training).

    Arguments (defaults): frames=800 (seg test frames) min_pixels=150 size=96 segmenter=<model.pt> (its query
    trunk probed too) threads=2 data=data/seg queries=data/queries. Prints each trunk's nearest-prototype
    accuracy."""
    from objdis.cli.diagnose import run_feature_probe

    run_feature_probe(args or [])


@diagnose_app.command("failure-modes")
def diagnose_failure_modes(args: list[str] = ARGUMENTS):
    """Where agents' episodes fail: the search, the pickup or the delivery.

    Arguments: row names (their latest test evaluation under outputs/agents/cpu/<row>/) or episodes.csv files,
    and out=<csv> to write the table too."""
    from objdis.cli.diagnose import run_failure_modes

    run_failure_modes(args or [])


@diagnose_app.command("presence")
def diagnose_presence(args: list[str] = ARGUMENTS):
    """How a segmenter's presence output decides, overall and by category, on the seg split's pairs.

    Arguments (defaults): segmenter=<model.pt> (required, with a presence output) split=val|test frames=400
    min_pixels=20 seed=0 threads=2 data=data/seg queries=data/queries. Writes
    outputs/presence/<time>/pairs.csv and by_category.csv, prints the table."""
    from objdis.cli.diagnose import run_presence

    run_presence(args or [])


@diagnose_app.command("seg-curves")
def diagnose_seg_curves(args: list[str] = ARGUMENTS):
    """Segmenter training runs side by side: val IoU, misses and false alarms after each epoch.

    Arguments: runs=<label>:<train_seg.out>[,<label>:<folder>...] (required) title=<text> out=<folder>
    (default outputs/seg-curves/<time>/). Writes curves.csv and val_curves.png, prints a line a run."""
    from objdis.cli.diagnose import run_seg_curves

    run_seg_curves(args or [])


@app.command("curves")
def curves(overrides: list[str] = OVERRIDES):
    """Learning curves: every snapshot of the runs (curves.runs=[<train_policy.out>, ...]) evaluated on the
    first curves.episodes tasks of curves.split; curves.csv and curves.png into outputs/curves/<time>/."""
    from objdis.cli.curves import run_curves

    run_curves(overrides or [])


@app.command("agents")
def agents(action: str = typer.Argument(..., help="run | table"), overrides: list[str] = OVERRIDES):
    """The main table's agents (conf/agents/<agents>.yaml, default cpu): `run` trains each row (resume=true),
    ships its fp16 policy once to agents.ship_dir/<row>.pt, evaluates the shipped file on the fixed test
    subset (skipping what is done) and writes the table; `table` only rewrites results.csv, README.md's table
    and learning_curves.png from what is done. agents.only=[mvole-gt,...] picks rows."""
    from objdis.cli.agents import run_agents

    run_agents(overrides or [], action)


@app.command("ablate")
def ablate(overrides: list[str] = OVERRIDES):
    """A sweep (conf/sweep/<name>.yaml) as a Hydra multirun: `objdis ablate sweep=mask_dropout
    [launcher=basic|joblib|submitit_local|submitit_slurm] [reuse=false]`; results.csv and pictures in
    outputs/<sweep>/. Finished jobs are skipped, so an interrupted sweep continues where it stopped; the point
    of no corruption (sweep.identity) takes the agent's shipped test evaluation unless reuse=false."""
    from objdis.cli.ablate import run_ablate

    run_ablate(overrides or [])


@app.command("experiment")
def experiment(name: str = typer.Argument(..., help="an experiment of conf/experiment/, e.g. table_depth_noise"),
               overrides: list[str] = OVERRIDES):
    """A table of the paper (conf/experiment/<name>.yaml): its evaluations (a Hydra multirun, or the agents
    pipeline's), then results.csv beside the paper's numbers and its picture in outputs/<name>/.
    launcher=joblib runs the jobs in parallel; a rerun skips what is done; reuse=false evaluates the no-noise
    point too instead of taking the agent's shipped test evaluation."""
    from objdis.cli.ablate import run_experiment

    run_experiment(name, overrides or [])


@app.command("report")
def report(overrides: list[str] = OVERRIDES):
    """Every experiment's and sweep's results in out_dir (results.csv + pictures) as one Markdown report,
    report.dir/report.md, the files copied beside it."""
    from objdis.cli.report import run_report

    run_report(overrides or [])


@app.command("config")
def show_config(overrides: list[str] = OVERRIDES):
    """Print the composed config (after overrides), every key checked."""
    from objdis.cli.settings import check_config
    from objdis.config import load_config, to_yaml

    typer.echo(to_yaml(check_config(load_config(overrides or []))))


ABORTED = 130  # the shell's code for a command ended by Ctrl-C (128 + SIGINT)


def _terminated(signum, frame):
    raise KeyboardInterrupt  # SIGTERM (kill, a job scheduler, a session's end) ends a command as Ctrl-C does


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code: 0 ok; 2 bad input (one line on stderr, no traceback);
    130 Ctrl-C or SIGTERM (one line, "objdis: aborted"; a training run saves its last updates first);
    a bug keeps its traceback and exits 1."""
    import signal
    import threading

    from objdis.runs import finish_open_runs

    result, ok = None, False
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminated) if main_thread else None
    try:
        result = app(args=argv, standalone_mode=False)
        ok = result in (None, 0)
    except UserError as e:
        typer.echo(f"objdis: error: {e}", err=True)
        return 2
    except (KeyboardInterrupt, typer.Abort):
        result = ABORTED
    except TyperException as e:  # usage errors: unknown option, missing argument
        message = e.format_message().strip()
        if message:  # (no message: a bare `objdis` / `objdis bench`, whose usage was printed)
            typer.echo(f"objdis: error: {message}", err=True)
        return 2
    except typer.Exit as e:
        result = e.exit_code
        ok = result == 0
    finally:  # run folders of commands that made theirs with make_run_dir: latest, or removed when empty
        finish_open_runs(succeeded=ok)
        if main_thread:
            signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)
    if result == ABORTED:  # typer turns a KeyboardInterrupt inside a command into Exit(130)
        typer.echo("objdis: aborted", err=True)
        return ABORTED
    return result if isinstance(result, int) else 0


if __name__ == "__main__":
    sys.exit(main())
