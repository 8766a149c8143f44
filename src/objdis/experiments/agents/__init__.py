"""The trained agents of the paper's main table: the rows as data (``conf/agents/<profile>.yaml``),
what is done for each (trained, shipped, evaluated), and the results table beside the paper's numbers.

`objdis agents run` (objdis.cli.agents) parses its command line and calls :mod:`.pipeline`, which drives the
steps; the other modules decide and tabulate:

| step      | done when                                                                  | where                       |
|-----------|----------------------------------------------------------------------------|-----------------------------|
| train     | the run's metrics.csv reached its frames (train-policy's updates)          | train_policy.out of the row |
| segmenter | agents.segmenter exists (written once, fp16, from the trained              | ship_dir                    |
|           | segmenter.checkpoint)                                                      |                             |
| ship      | ship_dir/<row>.pt exists (written once: a retrained row is not copied over | ship_dir                    |
|           | it), with its training's metrics.csv as ship_dir/<row>.metrics.csv: a      |                             |
|           | shipped row is not trained again (a fresh clone)                           |                             |
| eval      | <out>/<row>/done.json names the same policy file (sha256) and tasks or the | <out>/<row>/eval-*/latest/  |
|           | shipped ship_dir/<row>.eval.json does (its summary row, kept in git: a     | or ship_dir                 |
|           | fresh clone's table)                                                       |                             |
| table     | always rebuilt: results.csv, learning_curves.png, README.md's table,       | ship_dir                    |
|           | weights.json                                                               |                             |

The modules, lowest first (each imports only those above it):

- settings: AgentsSettings, its rows (AgentRow), their evaluation (AgentsEval) and RowPicks
- files: where a row's files lie (ship_dir/<row>.pt, .metrics.csv, .train.json, .eval.json; <out>/<row>/)
- overrides: a row's train-policy and eval override lists and the shell command of a step
- records: the done-cache (eval_key, done.json), the shipped eval records and the partial-record rule, the
  training records, and the commands the shipped records say ran
- tables: the results table (rows -> DataFrame, the training's cost) and the rows' labels
- rendering: the Markdown table between README.md's markers, the learning curves' records and panels
- weights: ship_dir/weights.json, the weight files in git (size, sha256) and the results each is behind
- pipeline: train -> ship -> evaluate -> table, given the CLI's train-policy and eval commands (not re-exported
  here: import objdis.experiments.agents.pipeline)
"""

from objdis.experiments.agents.files import (
    done_marker,
    eval_summary,
    latest_eval_file,
    shipped,
    shipped_eval,
    shipped_metrics,
    shipped_train,
)
from objdis.experiments.agents.overrides import (
    command,
    eval_overrides,
    predicted,
    row_overrides,
    train_overrides,
)
from objdis.experiments.agents.records import (
    eval_command,
    eval_done,
    eval_folder_done,
    eval_key,
    eval_record,
    eval_row,
    sha256,
    shipped_eval_row,
    train_command,
    trained_frames,
    training_record,
)
from objdis.experiments.agents.rendering import (
    TABLE_END,
    TABLE_START,
    curve_groups,
    curve_records,
    markdown,
    write_readme_table,
)
from objdis.experiments.agents.settings import AgentRow, AgentsEval, AgentsSettings, RowPicks
from objdis.experiments.agents.tables import label, results_table, training_cost

__all__ = [
    "TABLE_END", "TABLE_START", "AgentRow", "AgentsEval", "AgentsSettings", "RowPicks", "command",
    "curve_groups", "curve_records", "done_marker", "eval_command", "eval_done", "eval_folder_done", "eval_key",
    "eval_overrides", "eval_record", "eval_row", "eval_summary", "label", "latest_eval_file", "markdown",
    "predicted", "results_table", "row_overrides", "sha256", "shipped", "shipped_eval", "shipped_eval_row",
    "shipped_metrics", "shipped_train", "train_command", "train_overrides", "trained_frames", "training_cost",
    "training_record", "write_readme_table",
]
