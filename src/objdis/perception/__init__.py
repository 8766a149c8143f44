"""Perception: what the policy knows of the task's objects beyond the raw frame: the GT-mask gate, the
conditional segmenter (`segmenter`, `seg_model`, `seg_data`, `seg_metrics`), m-VOLE's object location
estimator (`locator`, `stage`), depth noise and mask corruption, and the stage's settings (`settings`)."""
