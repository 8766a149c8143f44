"""Layer 2: Redwood depth noise matches its parameters (quantisation steps, spread, cutoff, jitter)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from objdis.perception.depth_noise import BASELINE_FOCAL, DISPARITY_STD, QUANT, RedwoodDepthNoise


def quantised_disparity(depth: float, std: float) -> tuple[float, float]:
    """Mean and std of round((35.13 / d + N(0, std)) * 8) / 8, computed from the normal's CDF."""
    mu = BASELINE_FOCAL / depth
    ks = np.arange(np.floor((mu - 8 * std) * QUANT) - 1, np.ceil((mu + 8 * std) * QUANT) + 2)

    def cdf(x):
        return 0.5 * (1 + np.vectorize(math.erf)((x - mu) / (std * math.sqrt(2))))

    p = cdf((ks + 0.5) / QUANT) - cdf((ks - 0.5) / QUANT)
    vals = ks / QUANT
    mean = float((p * vals).sum())
    return mean, float(np.sqrt((p * (vals - mean) ** 2).sum()))


@pytest.mark.parametrize("depth", [1.0, 2.5, 4.0])
def test_flat_depth_gives_the_quantised_noisy_disparity(depth):
    rng = np.random.default_rng(0)
    out = RedwoodDepthNoise().apply(np.full((100, 100), depth), rng)
    k = BASELINE_FOCAL * QUANT / out  # integers, the quantised disparity steps
    assert np.allclose(k, np.rint(k), atol=1e-3)
    disp = BASELINE_FOCAL / out
    mean, std = quantised_disparity(depth, DISPARITY_STD)
    assert disp.mean() == pytest.approx(mean, abs=4 * std / 100)  # 10,000 pixels
    assert disp.std() == pytest.approx(std, rel=0.05)


def test_noise_scales_with_the_multiplier():
    rng = np.random.default_rng(1)
    d = np.full((100, 100), 2.0)
    s0 = (BASELINE_FOCAL / RedwoodDepthNoise(0.0).apply(d, rng)).std()
    s3 = (BASELINE_FOCAL / RedwoodDepthNoise(3.0).apply(d, rng)).std()
    assert s0 == pytest.approx(0.0, abs=1e-6)  # without disparity noise a flat depth quantises to one value
    assert s3 == pytest.approx(quantised_disparity(2.0, 3 * DISPARITY_STD)[1], rel=0.05)


def test_far_depth_reads_zero():
    out = RedwoodDepthNoise().apply(np.full((8, 8), 12.0), np.random.default_rng(0))
    assert not out.any()


def test_pixel_jitter_moves_an_edge_by_the_rounded_gaussian():
    d = np.full((200, 200), 1.0)
    d[:, 100:] = 3.0
    out = RedwoodDepthNoise(0.0).apply(d, np.random.default_rng(0))
    near = np.abs(out - 1.0) < 0.1
    # column 99 reads its right neighbour when the horizontal jitter rounds to +1: P(N(0, 0.25) > 0.5) = 2.3%
    swapped = (~near[:, 99]).mean()
    assert swapped == pytest.approx(0.0228, abs=0.02)
    assert near[:, :98].all() and not near[:, 101:].any()


def test_shape_and_dtype_are_kept():
    out = RedwoodDepthNoise().apply(np.full((4, 5, 1), 2.0, np.float32), np.random.default_rng(0))
    assert out.shape == (4, 5, 1) and out.dtype == np.float32
