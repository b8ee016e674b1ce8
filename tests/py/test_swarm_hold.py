"""scripts/swarm_hold.py's count of exits from FORMATION by the commanded alpha (docs/swarm.md)."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))
import swarm_hold as SH  # noqa: E402
from sil import _fsw_abi as ABI  # noqa: E402

F, D, A = ABI.FSW_MODE_FORMATION, ABI.FSW_MODE_DETUMBLE, ABI.FSW_MODE_ACQUIRE


def test_exits_are_counted_in_the_bin_of_the_last_formation_row():
    t = np.arange(12) * 600.0                  # 10 min rows
    mode = np.array([D, F, F, D, A, F, F, F, A, F, F, F])
    alpha = np.array([90, 30, 30, 90, 90, 50, 50, 80, 90, 90, 40, np.nan])
    hours, exits = SH.formation_drops(t, mode, alpha)
    # FORMATION rows: 30, 30 (bin 0), 50, 50 (bin 2), 80 (bin 5), 90 (bin 5: the last bin is closed),
    # 40 (bin 1); the NaN row is not counted
    np.testing.assert_allclose(hours, np.array([2, 1, 2, 0, 0, 2]) / 6.0)
    # exits: after the second 30 deg row and after the 80 deg row; the run ends in FORMATION
    assert exits.tolist() == [1, 0, 0, 0, 0, 1]


def test_rows_before_the_start_and_short_records():
    t = np.arange(6) * 60.0
    mode = np.array([F, D, F, F, D, D])
    alpha = np.full(6, 20.0)
    hours, exits = SH.formation_drops(t, mode, alpha, t_min_s=120.0)
    assert exits.tolist() == [1, 0, 0, 0, 0, 0]          # the exit at 60 s is before the start
    np.testing.assert_allclose(hours, [2 / 60.0, 0, 0, 0, 0, 0])
    hours, exits = SH.formation_drops(t[:1], mode[:1], alpha[:1])
    assert hours.sum() == 0.0 and exits.sum() == 0
