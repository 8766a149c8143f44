"""The conditional segmenter's architecture choices, by name (no torch: the config schema reads them in every
command): its trunks, how the query is fused with the scene, and what it is conditioned on
(objdis.perception.segmenter, objdis.perception.backbone)."""

BACKBONES = ("resnet18", "lite0")
QUERY_FUSIONS = ("spatial", "global", "gated")
CONDITIONS = ("query", "category")
