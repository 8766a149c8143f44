"""The policies of the paper's table as data: which inputs each model reads (the config group ``model=``).

| model        | image channels           | + vector                                   | the paper's row             |
|--------------|--------------------------|--------------------------------------------|-----------------------------|
| nomask       | depth, RGB               | -                                          | No-Mask baseline (1)        |
| mdm          | depth, RGB, mask         | -                                          | Mask-Driven Model (2, 5)    |
| locmdm       | depth, RGB, mask         | 6-d believed pose in the start frame       | Loc-MDM (3, 6)              |
| mvole        | depth, RGB, mask         | the estimator's |hand - estimate|          | m-VOLE (4, 8)               |
| armpointnav  | depth, RGB, mask         | the GT |target - hand| (perfect location)  | ArmPointNav (7)             |

Every model also reads the frozen 512-d query feature of the current target's query image. The mask is
the GT one through the original's gate or the segmenter's (``perception.masks``; ``mask=gt|pred`` on the
command line). ArmPointNav sits in the paper's GT-mask rows, so it gets the mask channel too (its
ManipulaTHOR original had no mask: ``model.mask=false`` gives that).

Beyond the paper, behind ``model.mask_scale`` (default 1, the original's): the mask at ``mask_scale`` times the
image's resolution, folded into ``mask_scale`` squared channels at the image's (space-to-depth), so the CNN keeps
its shape and an object within reach (~8 px of mask at 64) keeps the detail of its 224 mask (at 3: 192 px).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from objdis.errors import FieldError, at_least, one_of

VECTORS = ("location", "pose", "gps")
CORES = ("gru", "lstm", "none")
MODEL_VECTORS = {"nomask": None, "mdm": None, "locmdm": "pose", "mvole": "location", "armpointnav": "gps"}
MODEL_MASKS = {"nomask": False, "mdm": True, "locmdm": True, "mvole": True, "armpointnav": True}
MIN_IMAGE = 36  # the CNN's three convolutions need at least this many pixels


@dataclass(frozen=True)
class ModelSpec:
    """One policy network's shape (model=<name> picks the name, the profiles size it; the checkpoint stores it)."""

    name: str = "mvole"  # nomask | mdm | locmdm | mvole | armpointnav (model=<name>: conf/model/<name>.yaml)
    mask: bool | None = None  # the mask channel (None: the model's own, table above)
    vector: str | None = "default"  # location | pose | gps | None ("default": the model's own)
    image_size: int = 224  # px of the policy's image input (the render is area-downsampled to it)
    hidden: int = 512  # the recurrent core's state (the original's 512)
    core: str = "gru"  # gru (the original's code) | lstm (the paper's text) | none (memoryless; for tests)
    embed: int = 512  # the CNN's and the vector MLP's output size (the original's 512)
    vector_size: int = 3  # the location vector's length (4 when perception.locator.signed)
    mask_scale: int = 1  # the mask channel at image_size x mask_scale px, as mask_scale^2 channels (1: the original's)

    def __post_init__(self):
        one_of(self, "name", tuple(MODEL_VECTORS))
        one_of(self, "core", CORES)
        if self.vector not in VECTORS + (None, "default"):
            raise FieldError("vector", f"must be one of {', '.join(VECTORS)}, null or default, got {self.vector!r}")
        if not isinstance(self.image_size, int) or self.image_size < MIN_IMAGE:
            raise FieldError("image_size", f"must be an integer >= {MIN_IMAGE} (the CNN's convolutions), "
                             f"got {self.image_size!r}")
        at_least(self, 1, "hidden", "embed", "vector_size")
        if not isinstance(self.mask_scale, int) or isinstance(self.mask_scale, bool) or self.mask_scale < 1:
            raise FieldError("mask_scale", f"must be an integer >= 1 (1: the mask at the image's size), "
                             f"got {self.mask_scale!r}")

    @property
    def uses_mask(self) -> bool:
        return MODEL_MASKS[self.name] if self.mask is None else bool(self.mask)

    @property
    def uses_vector(self) -> str | None:
        return MODEL_VECTORS[self.name] if self.vector == "default" else self.vector

    @property
    def mask_size(self) -> int:
        """px of the mask channel's input (the image's size times mask_scale)."""
        return self.image_size * self.mask_scale

    @property
    def channels(self) -> int:
        return 4 + (self.mask_scale ** 2 if self.uses_mask else 0)

    def vector_length(self) -> int:
        v = self.uses_vector
        return {"location": self.vector_size, "pose": 6, "gps": 3, None: 0}[v]

    @classmethod
    def saved(cls, spec: dict) -> dict:
        """A policy file's spec with today's defaults for the fields it was saved without (``mask_scale`` in files
        before 2026-12-24): what to compare with ``asdict`` of this run's spec."""
        return asdict(cls(**spec))

    def describe(self) -> str:
        mask = "mask" if self.mask_scale == 1 else f"mask at {self.mask_size}px"
        parts = ["depth", "RGB"] + ([mask] if self.uses_mask else []) + ["query"]
        if self.uses_vector:
            parts.append(self.uses_vector)
        return f"{self.name}: {' + '.join(parts)} at {self.image_size}px, {self.core.upper()} {self.hidden}"
