"""Scenario files: every bad value is rejected with a message naming the file and the key."""
from __future__ import annotations

import copy
import re
from pathlib import Path

import pytest

from sil import scenario as S

ROOT = Path(__file__).resolve().parents[2]
GOOD = {
    "run": {"name": "t", "seed": 3, "duration_h": 0.5, "control_period_s": 1.0, "attitude_source": "truth"},
    "metrics": {"C1_tol_m": 0.5},
    "plant": {"altitude_m": 340e3, "omega0_deg_s": [1.0, 1.0, 1.0], "differential_drag": True},
    "fsw": {"pd_k_w": 2.0, "sat2": {"pd_k_a": 3.0}},
}
FIELDS = {"altitude_m": 300e3, "omega0_deg_s": (0.0, 0.0, 0.0), "differential_drag": True, "n": 2}


def load(doc, tmp_path, fields=FIELDS):
    import tomllib  # the writer below only handles what GOOD uses
    p = tmp_path / "s.toml"
    p.write_text(_toml(doc))
    assert tomllib.loads(p.read_text()) == doc
    return S.load(p, plant_fields=fields), p


def _toml(doc) -> str:
    def val(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return '"' + v + '"'
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        return repr(v)
    out = []
    def table(name, d):
        out.append(f"[{name}]")
        subs = {k: v for k, v in d.items() if isinstance(v, dict)}
        for k, v in d.items():
            if not isinstance(v, dict):
                out.append(f"{k} = {val(v)}")
        for k, v in subs.items():
            table(f"{name}.{k}", v)
    for name, d in doc.items():
        table(name, d)
    return "\n".join(out) + "\n"


def test_good_scenario_resolves(tmp_path):
    scn, p = load(GOOD, tmp_path)
    assert scn.n_cycles == 1800 and scn.record_every == 10 and scn.seed == 3
    assert scn.c1_tol_m == 0.5 and scn.alpha_settle_s == 3600.0      # default 1 h
    assert (scn.mag_every, scn.gnss_every, scn.rel_every) == (1, 1, 1)
    n1, n2 = scn.node_configs({"guid_mass_kg": 3.0, "pd_k_w": 9.0})
    assert n1 == {"guid_mass_kg": 3.0, "pd_k_w": 2.0, "node_id": 1.0, "dt_s": 1.0, "att_source": 0.0}
    assert n2["pd_k_a"] == 3.0 and n2["node_id"] == 2.0 and "pd_k_a" not in n1
    ekf = scn.with_overrides(hours=2, seed=9, attitude_source="ekf")
    assert ekf.n_cycles == 7200 and ekf.seed == 9 and ekf.node_configs()[0]["att_source"] == 1.0


def _bad(tmp_path, mutate, *needles, fields=FIELDS):
    doc = copy.deepcopy(GOOD)
    mutate(doc)
    with pytest.raises(S.ScenarioError) as e:
        load(doc, tmp_path, fields)
    msg = str(e.value)
    assert str(tmp_path / "s.toml") in msg, msg
    for n in needles:
        assert n in msg, msg
    return msg


@pytest.mark.parametrize("mutate,needles", [
    (lambda d: d["run"].update(duration_h=-1.0), ("[run] duration_h", "> 0")),
    (lambda d: d["run"].update(duration_h="12"), ("[run] duration_h", "number")),
    (lambda d: d["run"].update(duration_h=1e-5), ("[run] duration_h", "multiple")),
    (lambda d: d["run"].update(seed=1.5), ("[run] seed", "integer")),
    (lambda d: d["run"].update(seed=-1), ("[run] seed",)),
    (lambda d: d["run"].update(seed=True), ("[run] seed", "integer")),
    (lambda d: d["run"].update(attitude_source="gyro"), ("[run] attitude_source", "'truth'", "'ekf'")),
    (lambda d: d["run"].update(control_period_s=0.0), ("[run] control_period_s", "> 0")),
    (lambda d: d["run"].update(record_interval_s=2.5), ("[run] record_interval_s", "multiple")),
    (lambda d: d["run"].update(control="yes"), ("[run] control", "true or false")),
    (lambda d: d["run"].update(max_consecutive_misses=0), ("[run] max_consecutive_misses",)),
    (lambda d: d["run"].update(durration_h=1.0), ("[run] unknown key(s) durration_h", "duration_h")),
    (lambda d: d["run"].pop("seed"), ("[run] seed", "required")),
    (lambda d: d["metrics"].update(C1_tol_m=0), ("[metrics] C1_tol_m",)),
    (lambda d: d["metrics"].update(alpha_settle_h=-0.1), ("[metrics] alpha_settle_h", ">= 0")),
    (lambda d: d.update(sensors={"gnss_period_s": 1.5}), ("[sensors] gnss_period_s", "multiple")),
    (lambda d: d.update(sensor={"gnss_period_s": 1.0}), ("unknown table", "sensor")),
    (lambda d: d["plant"].update(altitud_m=1.0), ("[plant] unknown key(s) altitud_m", "altitude_m")),
    (lambda d: d["plant"].update(altitude_m="high"), ("[plant] altitude_m", "number")),
    (lambda d: d["plant"].update(omega0_deg_s=3.0), ("[plant] omega0_deg_s", "array")),
    (lambda d: d["plant"].update(omega0_deg_s=[1.0, "a", 1.0]), ("[plant] omega0_deg_s[1]", "number")),
    (lambda d: d["plant"].update(differential_drag=1), ("[plant] differential_drag", "true or false")),
    (lambda d: d["plant"].update(n=2.5), ("[plant] n", "integer")),
    (lambda d: d["fsw"].update(dt_s=0.5), ("[fsw] dt_s", "set by the harness")),
    (lambda d: d["fsw"].update(pd_k_w="big"), ("[fsw] pd_k_w", "number")),
    (lambda d: d["fsw"].update(sat3={"pd_k_w": 1.0}), ("fsw.sat3", "[fsw.sat1]")),
    (lambda d: d["fsw"]["sat2"].update(node_id=1), ("[fsw.sat2] node_id", "harness")),
    (lambda d: d["fsw"].update({"bad-key": 1.0}), ("[fsw] bad-key", "config key")),
])
def test_bad_values_name_file_and_key(tmp_path, mutate, needles):
    _bad(tmp_path, mutate, *needles)


def test_non_finite_values_rejected(tmp_path):
    p = tmp_path / "s.toml"
    base = _toml(GOOD)
    for line, needle in (("duration_h = nan", "[run] duration_h"), ("duration_h = inf", "[run] duration_h")):
        p.write_text(base.replace("duration_h = 0.5", line))
        with pytest.raises(S.ScenarioError, match=r"\[run\] duration_h: must be finite"):
            S.load(p, plant_fields=FIELDS)
    p.write_text(base.replace("pd_k_w = 2.0", "pd_k_w = -inf"))
    with pytest.raises(S.ScenarioError, match=r"\[fsw\] pd_k_w: must be finite"):
        S.load(p, plant_fields=FIELDS)
    p.write_text(base.replace("altitude_m = 340000.0", "altitude_m = nan"))
    with pytest.raises(S.ScenarioError, match=r"\[plant\] altitude_m: must be finite"):
        S.load(p, plant_fields=FIELDS)


def test_unreadable_and_malformed_files(tmp_path):
    with pytest.raises(S.ScenarioError, match="cannot read scenario file"):
        S.load(tmp_path / "missing.toml")
    p = tmp_path / "broken.toml"
    p.write_text("[run]\nname = \n")
    with pytest.raises(S.ScenarioError, match=r"broken.toml: not valid TOML"):
        S.load(p)
    p.write_text("run = 3\n")
    with pytest.raises(S.ScenarioError, match=r"\[run\] must be a table"):
        S.load(p, plant_fields=FIELDS)
    p.write_text("[metrics]\nC1_tol_m = 1.0\n")
    with pytest.raises(S.ScenarioError, match=r"missing table \[run\]"):
        S.load(p, plant_fields=FIELDS)


def test_cli_overrides_are_validated(tmp_path):
    scn, _ = load(GOOD, tmp_path)
    for kw, needle in (({"hours": -1}, "--hours"), ({"hours": float("nan")}, "--hours"),
                       ({"seed": -3}, "--seed"), ({"seed": 1.5}, "--seed"),
                       ({"attitude_source": "sun"}, "attitude_source")):
        with pytest.raises(S.ScenarioError, match=needle):
            scn.with_overrides(**kw)


@pytest.mark.parametrize("name", sorted(p.name for p in (ROOT / "sil" / "scenarios").glob("*.toml")))
def test_shipped_scenarios_validate_against_the_real_plant(name):
    pytest.importorskip("sim.plant", reason="sim.plant not importable yet")
    scn = S.load(ROOT / "sil" / "scenarios" / name)     # checks [plant] against PlantConfig's fields
    from sim.plant import PlantConfig
    PlantConfig.from_dict(scn.plant_dict())
    assert scn.n_cycles >= 1


def test_set_overrides_are_validated_like_the_file(tmp_path):
    _, p = load(GOOD, tmp_path)
    scn = S.load(p, plant_fields=FIELDS, sets=["plant.altitude_m=300e3", "fsw.sat1.pd_k_w=5.0",
                                               'run.attitude_source="ekf"', "metrics.C1_tol_m=0.25"])
    assert scn.plant["altitude_m"] == 300e3 and scn.attitude_source == "ekf" and scn.c1_tol_m == 0.25
    assert scn.node_configs()[0]["pd_k_w"] == 5.0 and scn.node_configs()[1]["pd_k_w"] == 2.0
    assert scn.overrides == ("plant.altitude_m=300e3", "fsw.sat1.pd_k_w=5.0", 'run.attitude_source="ekf"',
                             "metrics.C1_tol_m=0.25")
    for bad, needle in (("plant.altitud_m=1.0", "unknown key(s) altitud_m"), ("run.seed=-1", "[run] seed"),
                        ("altitude_m=1", "TABLE.KEY=VALUE"), ("orbit.x=1", "unknown table [orbit]"),
                        ("run.attitude_source=ekf", "not a TOML value"), ("fsw.dt_s=2.0", "set by the harness")):
        with pytest.raises(S.ScenarioError, match=re.escape(needle)):
            S.load(p, plant_fields=FIELDS, sets=[bad])


def test_a_daily_space_weather_history_must_cover_the_run():
    """real.toml (24 h from 2027-06-01 00:00, one UTC day and its last instant: 2 rows) with a
    2-row history loads; 1 row is refused at load and a longer --hours at override, naming the key."""
    real = Path(__file__).resolve().parents[2] / "sil" / "scenarios" / "real.toml"
    two = "plant.msis_daily=[[120.0, 120.0, 15.0], [130.0, 121.0, 30.0]]"
    scn = S.load(real, sets=[two])
    assert len(scn.plant["msis_daily"]) == 2
    with pytest.raises(S.ScenarioError, match=r"spans 2 UTC days .* msis_daily has 1 rows"):
        S.load(real, sets=["plant.msis_daily=[[120.0, 120.0, 15.0]]"])
    with pytest.raises(S.ScenarioError, match=r"--hours: the run spans 3 UTC days"):
        scn.with_overrides(hours=50.0)
