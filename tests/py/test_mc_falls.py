"""scripts/mc_falls.py: falls to DETUMBLE after the first hour and the runs within the time goals
(docs/validation.md, "DETUMBLE from 8 deg/s in real.toml")."""
from __future__ import annotations

import gzip
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))
import mc_falls as MF  # noqa: E402
from sil import _fsw_abi as ABI  # noqa: E402

F, D, A = ABI.FSW_MODE_FORMATION, ABI.FSW_MODE_DETUMBLE, ABI.FSW_MODE_ACQUIRE
DEG = np.pi / 180.0


def _ts(mode1: list[int], wz1_deg_s: list[float], mode2: list[int]) -> dict[str, np.ndarray]:
    n = len(mode1)
    z = np.zeros(n)
    return {"t_s": np.arange(n) * 1800.0, "mode1": np.array(mode1, float), "mode2": np.array(mode2, float),
            "w1_x_rad_s": z + 1.0 * DEG, "w1_y_rad_s": z, "w1_z_rad_s": np.array(wz1_deg_s) * DEG,
            "w2_x_rad_s": z + 3.0 * DEG, "w2_y_rad_s": z + 4.0 * DEG, "w2_z_rad_s": z + 1.0 * DEG}


def test_falls_after_the_first_hour_with_their_kind():
    # rows every 0.5 h: the fall at 1.0 h is not after the first hour; sat 1 falls from FORMATION at
    # 2.0 h rolling at 6 deg/s (1 deg/s across), sat 2 from ACQUIRE at 2.5 h tumbling (5 deg/s across)
    ts = _ts([F, F, D, F, D, F], [1, 1, 1, 6, 1, 1], [F, F, F, F, A, D])
    fl, form_h = MF.falls(ts)
    assert [(x.sat, x.t_h, x.from_mode) for x in fl] == [(1, 2.0, F), (2, 2.5, A)]
    assert fl[0].roll_deg_s > 2 * fl[0].across_deg_s
    assert fl[1].roll_deg_s < 2 * fl[1].across_deg_s
    assert form_h == 0.5 * (1 + 2)  # FORMATION rows after 1 h: sat 1 at 1.5 and 2.5 h, sat 2 at 1.5 h


def test_goals_and_the_paired_seeds(tmp_path, capsys):
    def camp(name: str, conv: list[float | None]) -> Path:
        d = tmp_path / name
        (d / "rows").mkdir(parents=True)
        for i, c in enumerate(conv):
            row = {"run_id": i, "seed": i + 1, "bound_h": 1.0, "converged_h": c, "plant.msis_f107_sfu": 100.0}
            (d / "rows" / f"run_{i:06d}.json").write_text(json.dumps({"row": row}))
        return d
    # goals at bound 1 h: 2 b + 1.5 = 3.5 h, 1.5 b + 1 = 2.5 h
    base = camp("base", [2.0, 3.0, 9.0, None])
    new = camp("new", [3.0, 4.0, 3.4, 2.5])
    (new / "timeseries").mkdir()
    # FORMATION after 1 h: sat 1 at 1.5 h, sat 2 at 1.5, 2.0, 2.5 h (2 h); sat 1 falls at 2.0 h
    ts = _ts([F, F, F, F, D, D], [1] * 6, [F] * 6)
    cols = list(ts)
    body = "\n".join(",".join(repr(float(ts[k][i])) for k in cols) for i in range(6))
    with gzip.open(new / "timeseries" / "run_000000.csv.gz", "wt", encoding="ascii") as f:
        f.write(",".join(cols) + "\n" + body + "\n")
    assert MF.main(["mc_falls.py", str(new), str(base)]) == 0
    out = capsys.readouterr().out
    assert "falls FORMATION -> DETUMBLE after 1 h: 1 in 2 h of FORMATION" in out
    assert "within 2 bound_h + 1.5 h: 3; within 1.5 bound_h + 1 h: 1" in out
    assert "into the goal [3, 4], out of it [2]" in out


def test_refuses_a_folder_without_rows(tmp_path, capsys):
    assert MF.main(["mc_falls.py", str(tmp_path)]) == 1
    assert "holds no run_*.json" in capsys.readouterr().err
