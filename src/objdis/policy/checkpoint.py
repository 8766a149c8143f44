"""Policy files on disk: the training checkpoint and the policy that ships.

One format ("objdis-policy", version 1), two sizes:

| file            | holds                                                                        |
|-----------------|------------------------------------------------------------------------------|
| checkpoint.pt   | the weights (float32), the optimiser, the RNG states, the trainer's counters |
|                 | and recent episodes: what ``resume=true`` continues from                     |
| policy.pt       | the weights only (float16 when ``half``), a few MB: what eval and the        |
|                 | results ship (``objdis eval checkpoint=...`` reads either)                   |

Both carry the header that rebuilds the policy and its env: the model spec, the image and render size,
the perception settings it trained with, the query extractor's tag and the query bank's fingerprint
(the query-feature table itself is a buffer of the weights), the trainer, frames and wall time.
"""

from __future__ import annotations

import io
from pathlib import Path

import torch

from objdis.policy.models import ModelSpec
from objdis.policy.network import ActorCritic
from objdis.runs import atomic_write_bytes

FORMAT = "objdis-policy"
VERSION = 1
COMMAND = "objdis train-policy"


def save(path: str | Path, header: dict, model: ActorCritic, extra: dict | None = None, half: bool = False) -> Path:
    """Write atomically: ``header`` (plain data), the model's weights, and ``extra`` (optimiser, RNG, ...)."""
    sd = model.state_dict()
    if half:
        sd = {k: v.half() if v.is_floating_point() else v for k, v in sd.items()}
    d = {"format": FORMAT, "version": VERSION, **header, "state_dict": sd, **(extra or {})}
    buf = io.BytesIO()
    torch.save(d, buf)
    return atomic_write_bytes(path, buf.getvalue())


def read(path: str | Path) -> dict:
    """The file's dict; ValueError naming the file and what to do when it is missing, corrupt or foreign."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path} does not exist: train a policy with {COMMAND} (its run folder holds "
                         "checkpoint.pt and policy.pt)")
    try:
        d = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as e:  # noqa: BLE001 - a truncated or foreign file
        raise ValueError(f"{path} is not a readable policy file ({type(e).__name__}): it may be truncated; "
                         f"retrain or resume with {COMMAND}") from None
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        what = d.get("format") if isinstance(d, dict) else type(d).__name__
        raise ValueError(f"{path} is not an objdis policy (format {what!r}; a policy comes from {COMMAND})")
    if d.get("version") != VERSION:
        raise ValueError(f"{path} is policy format version {d.get('version')}, this objdis reads {VERSION}")
    return d


def build_model(d: dict, path: str | Path = "") -> ActorCritic:
    """The policy network of a file's dict, with its weights."""
    spec = ModelSpec(**d["spec"])
    sd = {k: v.float() if v.is_floating_point() else v for k, v in d["state_dict"].items()}
    model = ActorCritic(spec, sd["query_table"])
    try:
        model.load_state_dict(sd)
    except RuntimeError as e:
        raise ValueError(f"{path}: the weights do not fit model {spec.name} ({str(e).splitlines()[0]})") from None
    return model


def load(path: str | Path) -> tuple[ActorCritic, dict]:
    """(model in eval mode, header) of a checkpoint.pt or policy.pt."""
    d = read(path)
    model = build_model(d, path)
    header = {k: v for k, v in d.items() if k not in ("state_dict", "optimizer", "rng", "trainer_state")}
    return model.eval(), header
