"""Perception: what the policy knows of the task's objects beyond the raw frame (m-VOLE's object
location estimator, the GT-mask gate; the conditional segmenter and noise models come next)."""
