"""The agents' settings (``conf/agents/<profile>.yaml``, the ``agents`` node): the rows as data, their evaluation's
tasks, and what a row's training picks by name (RowPicks, read off its overrides by the CLI)."""

from __future__ import annotations

from dataclasses import dataclass, field

from objdis.errors import FieldError
from objdis.experiments import paper


@dataclass(frozen=True)
class AgentRow:
    paper_row: int | None = None  # 1-8: the paper's main-table row this reproduces
    train: tuple[str, ...] = ()  # train-policy overrides (model=, mask=, trainer=, ...)
    recipe: str | None = None  # a named override list of AgentsSettings.recipes, put before train
    policy: str | None = None  # random | expert: a row that is only evaluated
    note: str = ""  # where the row differs from the paper's protocol
    label: str | None = None  # the name in tables and charts (None: from its model and masks, e.g. m-VOLE (GT mask))
    after: str | None = None  # the row this one's training goes on from (its shipped policy: init_from): a stage
    #                           of one recipe, so the table counts that row's frames and time in this one's

    def __post_init__(self):
        if (self.policy is None) == (not self.train and self.recipe is None):
            raise FieldError("train", "give a row either train overrides (or a recipe) or policy (random | expert)")
        if self.policy is not None and self.policy not in ("random", "expert"):
            raise FieldError("policy", f"must be random or expert, got {self.policy!r}")
        if self.paper_row is not None and self.paper_row not in paper.MAIN:
            raise FieldError("paper_row", f"must be one of the paper's rows 1-8, got {self.paper_row!r}")


@dataclass(frozen=True)
class RowPicks:
    """What a row's training picks by name: the model=, mask=, trainer= and reward= that its train-policy
    overrides give last (its recipe's, then its own train; None: not given, the profile's). Read off the
    overrides by the CLI (objdis.cli.agents.row_picks), the one parser of override strings: below it the rows'
    overrides are only passed on, and what the tables and charts need of them comes as these."""
    model: str | None = None
    mask: str | None = None  # gt | pred
    trainer: str | None = None
    reward: str | None = None


@dataclass(frozen=True)
class AgentsEval:
    split: str = "test"
    episodes: int | None = 300
    subset_seed: int | None = 0
    workers: int = 2
    sample: bool = True  # trained policies sample their actions (false: the most likely one)

    def overrides(self) -> list[str]:
        return [f"split={self.split}", f"episodes={'null' if self.episodes is None else self.episodes}",
                f"eval.subset_seed={'null' if self.subset_seed is None else self.subset_seed}",
                f"eval.workers={self.workers}", *([] if self.sample else ["eval.sample=false"])]


@dataclass(frozen=True)
class AgentsSettings:
    profile: str = "cpu"
    ship_dir: str = "docs/results/cpu"
    out: str = "outputs/agents/cpu"
    only: tuple[str, ...] | None = None
    train: bool = True
    evaluate: bool = True  # false: the selected rows are trained and shipped, not evaluated on the table's tasks
    #                        (a stage measured on val first: `objdis eval ... split=val` on its shipped file)
    segmenter: str | None = None  # the shipped segmenter (written once from segmenter.checkpoint) every row
    #                               reads: the query features and the predicted masks (null: segmenter.checkpoint)
    query_table: str | None = None  # the rows' query features from this table file instead (policy.query_extractor=
    #   table: the features a segmenter's query trunk gave, kept without that segmenter; segmenter then only for
    #   what else reads it)
    mask_segmenter: str | None = None  # beyond that, the predicted-mask rows' masks from this shipped segmenter
    #   (null: segmenter's); their query features stay segmenter's (policy.query_segmenter): the ones the GT-mask
    #   policies they go on from learnt with
    mask_segmenter_from: str | None = None  # the trained model.pt mask_segmenter is shipped from (once)
    category_segmenter: str | None = None  # the segmentation table's category arm (segmenter_model=category) reads
    category_segmenter_from: str | None = None  # this shipped file, written once from that trained model.pt
    eval: AgentsEval = field(default_factory=AgentsEval)
    recipes: dict[str, tuple[str, ...]] = field(default_factory=dict)  # name -> train-policy overrides that
    #                                                                     several rows share (a row's recipe)
    rows: dict[str, AgentRow] = field(default_factory=dict)

    def __post_init__(self):
        if not self.rows:
            raise FieldError("rows", "list at least one row")
        names = list(self.rows)
        for k, (name, row) in enumerate(self.rows.items()):
            if row.after is not None and row.after not in names[:k]:
                raise FieldError(f"rows.{name}.after", f"must name a row listed before it, got {row.after!r}")
            if row.recipe is not None and row.recipe not in self.recipes:
                raise FieldError(f"rows.{name}.recipe", f"no recipe {row.recipe!r}; recipes: "
                                 f"{', '.join(self.recipes) or 'none'}")
        for name in self.only or ():
            if name not in self.rows:
                raise FieldError("only", f"no row {name!r}; rows: {', '.join(self.rows)}")
        if self.mask_segmenter and not (self.segmenter or self.query_table):
            raise FieldError("mask_segmenter", "needs agents.query_table or agents.segmenter (where the rows' query "
                                               "features come from)")

    def selected(self) -> list[str]:
        return [n for n in self.rows if self.only is None or n in self.only]
