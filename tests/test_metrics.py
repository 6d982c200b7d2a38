"""swaqjax.metrics' curve statistics: the peak mean terrain level a run earned."""

from __future__ import annotations

import numpy as np
import pytest


def test_peak_level_leaves_out_the_curriculum_start():
    """The start levels (random in [0, 4]: a mean of 2) fall while the untrained policy is
    demoted; the peak a run earned is counted from the low point on (a G1 Transformer at 500
    iterations: 2.02 counted the start, 1.04 is what it climbed back to)."""
    from swaqjax.metrics import peak_level

    start = list(np.linspace(2.0, 0.0, 30))  # the demotion, 30 iterations
    flat = [0.0] * 100  # nothing learnt yet
    climb = list(np.linspace(0.0, 1.04, 300)) + [1.04] * 70
    assert peak_level(start + flat + climb) == pytest.approx(1.04)
    assert max(start + flat + climb) == pytest.approx(2.0)  # what the plain maximum said
    # a run that climbs past its start: the plain maximum
    assert peak_level(start + list(np.linspace(0.0, 6.1, 500))) == pytest.approx(6.1)
    # a curve that rises from its first row (a fork) keeps every row
    fork = list(np.linspace(5.0, 6.0, 50)) + list(np.linspace(6.0, 5.5, 50))
    assert peak_level(fork) == pytest.approx(6.0)
    # one that never rises: its last value; noise within the descent does not end it (the average)
    assert peak_level(start) == pytest.approx(0.0)
    noisy = np.linspace(2.0, 0.0, 60) + 0.05 * np.sin(np.arange(60) * 2.5)
    assert peak_level(list(noisy) + [0.3] * 5) < 0.4
    assert peak_level([None, float("nan")]) is None and peak_level([3.0]) == 3.0
