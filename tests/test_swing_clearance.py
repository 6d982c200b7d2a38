"""experiments/swing_clearance.py's swing detector on planted foot heights (no MuJoCo run)."""

from __future__ import annotations

import numpy as np
from conftest import load_script

swing_clearance = load_script("swing_clearance")


def test_swings_are_the_runs_above_contact_that_start_and_end_in_the_record():
    h = np.array([0.05, 0.0, 0.0, 0.02, 0.04, 0.03, 0.0, 0.0, 0.06, 0.0, 0.03, 0.02])
    #            cut at the start      swing (3..5)            (8)        cut at the end
    runs = swing_clearance.swings(h, contact=0.01)
    assert runs == [(3, 6), (8, 9)]
    assert [h[a:b].max() for a, b in runs] == [0.04, 0.06]
    assert swing_clearance.swings(np.zeros(10), contact=0.01) == []
