"""Scenario files (TOML): load, validate, and turn into plant and node configs.

A scenario has five tables (see docs/sil.md for the full reference):

    [run]      name, seed, duration_h, control_period_s, attitude_source, ...
    [metrics]  C1_tol_m, alpha_settle_h, att_est_tol_deg
    [sensors]  sample periods of the magnetometer, GNSS and inter-satellite link
    [plant]    fields of sim.plant.PlantConfig (checked against its dataclass fields): the truth,
               declared once; the flight nodes' physical parameters are derived from it
               (sil/spacecraft.py)
    [model_error]  where the flight code's beliefs differ from that truth (sil/spacecraft.py)
    [faults]   faults injected on the bus, the nodes, the sensors and the torquers (sil/faults.py)
    [fsw]      flight-node tunings for both nodes (fsw_cycle_config_set names; not the keys
               the spacecraft model owns); [fsw.sat1] / [fsw.sat2] override them per node

Every error names the file, the table and the key, and says what was expected.
Unknown keys are rejected everywhere except [fsw], whose key set lives in the
flight library (the transport rejects an unknown key when it configures a node).
"""
from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sil import _fsw_abi as abi
from sil.faults import FaultSpec, FaultSpecError, parse_faults
from sil.swarm import MAX_SATS, SwarmError, SwarmSpec, parse_swarm
from sil.tables import checked_table, read_toml
from sil.spacecraft import MODEL_ERROR_SPECS, MODEL_KEYS, ModelErrorError, parse_model_error

ATTITUDE_SOURCES = {"truth": abi.FSW_ATT_SOURCE_TRUTH, "ekf": abi.FSW_ATT_SOURCE_EKF}   # fsw_att_source_t
# Node keys the harness sets itself from [run]; a scenario must not set them in [fsw].
HARNESS_NODE_KEYS = ("node_id", "dt_s", "att_source")


class ScenarioError(ValueError):
    """A scenario file is unreadable or holds a bad value; the message names file and key."""


# A run longer than this is refused: the record and every test of mission time cover 10 years.
MAX_DURATION_H = 10 * 8766.0
# The time-series record is kept in memory (one row of ~100 float64 per record_interval_s).
MAX_RECORD_ROWS = 2_000_000


def _check_duration(duration_s: float, record_interval_s: float, where: str) -> None:
    if duration_s > MAX_DURATION_H * 3600.0:
        raise ScenarioError(f"{where}: {duration_s / 3600.0:g} h is beyond the {MAX_DURATION_H:g} h (10 years) "
                            "a run may last")
    rows = duration_s / record_interval_s
    if rows > MAX_RECORD_ROWS:
        raise ScenarioError(f"{where}: {duration_s / 3600.0:g} h at record_interval_s = {record_interval_s:g} s is "
                            f"{rows:.3g} record rows (~{rows * 800 / 2**30:.1f} GiB in memory), more than "
                            f"{MAX_RECORD_ROWS:,}; raise [run] record_interval_s")


# ---------------------------------------------------------------- field specs
@dataclass(frozen=True)
class _Spec:
    kind: type                       # float, int, bool or str
    default: Any                     # None = required
    check: Callable[[Any], str | None] | None = None   # returns an error text or None
    doc: str = ""


def _positive(v: float) -> str | None:
    return None if v > 0 else "must be > 0"


def _non_negative(v: float) -> str | None:
    return None if v >= 0 else "must be >= 0"


def _one_of(*choices: str) -> Callable[[Any], str | None]:
    def check(v: str) -> str | None:
        return None if v in choices else f"must be one of {', '.join(map(repr, choices))}"
    return check


def _int_range(lo: int, hi: int) -> Callable[[Any], str | None]:
    def check(v: int) -> str | None:
        return None if lo <= v <= hi else f"must be in [{lo}, {hi}]"
    return check


_RUN: dict[str, _Spec] = {
    "name": _Spec(str, None, doc="scenario name, copied into summary.json"),
    "description": _Spec(str, "", doc="free text"),
    "seed": _Spec(int, None, _int_range(0, 2**63 - 1), "seed of the plant's numpy Generator (launch errors, noise)"),
    "duration_h": _Spec(float, None, _positive, "simulated duration"),
    "control_period_s": _Spec(float, None, _positive, "flight cycle period = plant step"),
    "attitude_source": _Spec(str, None, _one_of(*ATTITUDE_SOURCES), "truth (star-tracker frames) or ekf"),
    "record_interval_s": _Spec(float, 10.0, _positive, "time-series decimation (multiple of control_period_s)"),
    "max_consecutive_misses": _Spec(int, 5, _int_range(1, 1_000_000),
                                    "a node silent this many cycles in a row fails the run"),
    "control": _Spec(bool, True, doc="false: node commands are recorded but zero dipole is applied"),
    "can_log": _Spec(bool, True, doc="keep every frame in can.log.gz (false for months-long runs: ~0.8 GB of gzip a month)"),
}
_METRICS: dict[str, _Spec] = {
    "C1_tol_m": _Spec(float, 1.0, _positive, "converged_h: abs(C1) below this for the rest of the run"),
    "alpha_settle_h": _Spec(float, 1.0, _non_negative,
                            "alpha error statistics start at max(this, first formation-mode time)"),
    "att_est_tol_deg": _Spec(float, 10.0, _positive,
                             "EKF truth-based convergence: error below this for the rest of the run"),
}
_SENSORS: dict[str, _Spec] = {
    "mag_period_s": _Spec(float, None, _positive, "magnetometer sample period (default: control period)"),
    "gnss_period_s": _Spec(float, None, _positive, "GNSS orbit/time frame period (default: control period)"),
    "rel_period_s": _Spec(float, None, _positive, "inter-satellite relative state period (default: control period)"),
}


@dataclass(frozen=True)
class Scenario:
    path: Path
    name: str
    description: str
    seed: int
    duration_s: float
    control_period_s: float
    attitude_source: str
    record_interval_s: float
    max_consecutive_misses: int
    control: bool
    c1_tol_m: float
    alpha_settle_s: float
    att_est_tol_deg: float
    mag_every: int           # sensor periods in control cycles
    gnss_every: int
    rel_every: int
    can_log: bool = True
    plant: Mapping[str, Any] = field(default_factory=dict)    # raw [plant] table
    model_error: Mapping[str, Any] = field(default_factory=dict)   # [model_error], every key (spacecraft.py)
    faults: FaultSpec = field(default_factory=lambda: parse_faults({}, "[faults]"))
    fsw_common: Mapping[str, float] = field(default_factory=dict)
    fsw_per_node: tuple[Mapping[str, float], ...] = ({}, {})
    overrides: tuple[str, ...] = ()          # --set TABLE.KEY=VALUE items applied to the file
    swarm: SwarmSpec | None = None           # [swarm]: slot guidance of N satellites (sil/swarm.py)

    @property
    def n_sats(self) -> int:
        return int(self.plant.get("n_sats", 2))

    @property
    def n_cycles(self) -> int:
        return int(round(self.duration_s / self.control_period_s))

    @property
    def record_every(self) -> int:
        return int(round(self.record_interval_s / self.control_period_s))

    def with_overrides(self, hours: float | None = None, seed: int | None = None,
                       attitude_source: str | None = None, control: bool | None = None) -> Scenario:
        """Copy with CLI overrides applied; values are validated like the file's."""
        changes: dict[str, Any] = {}
        where = f"{self.path}: command-line override"
        if hours is not None:
            if not (isinstance(hours, (int, float)) and math.isfinite(hours) and hours > 0):
                raise ScenarioError(f"{where} --hours: must be a finite number > 0, got {hours!r}")
            changes["duration_s"] = float(hours) * 3600.0
            _check_duration(changes["duration_s"], self.record_interval_s, f"{where} --hours")
            _check_multiple(changes["duration_s"], self.control_period_s, f"{where} --hours")
            _check_space_weather(self.plant, changes["duration_s"], f"{where} --hours")
        if seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
                raise ScenarioError(f"{where} --seed: must be an integer in [0, 2^63), got {seed!r}")
            changes["seed"] = seed
        if attitude_source is not None:
            if attitude_source not in ATTITUDE_SOURCES:
                raise ScenarioError(f"{where} attitude_source: must be truth or ekf, got {attitude_source!r}")
            changes["attitude_source"] = attitude_source
        if control is not None:
            changes["control"] = bool(control)
        return dataclasses.replace(self, **changes)

    def plant_dict(self) -> dict[str, Any]:
        return dict(self.plant)

    def node_configs(self, derived: Mapping[str, float] | None = None) -> list[dict[str, float]]:
        """Config key -> value for nodes 1..n_sats.

        Order of precedence (last wins): `derived` (the spacecraft model's values,
        sil.spacecraft.onboard_config: the truth of [plant] with [model_error] applied), then
        [fsw], then [fsw.satN] (which cannot hold the spacecraft model's keys), then the
        harness keys node_id, dt_s, att_source from [run]."""
        out = []
        for i in range(self.n_sats):
            cfg: dict[str, float] = dict(derived or {})
            cfg.update(self.fsw_common)
            cfg.update(self.fsw_per_node[i])
            cfg["node_id"] = float(i + 1)
            cfg["dt_s"] = float(self.control_period_s)
            cfg["att_source"] = float(ATTITUDE_SOURCES[self.attitude_source])
            out.append(cfg)
        return out


# ---------------------------------------------------------------- loading
def _check_multiple(value: float, period: float, where: str) -> int:
    n = value / period
    k = int(round(n))
    if k < 1 or abs(n - k) > 1e-9 * max(1.0, n):
        raise ScenarioError(f"{where}: {value:g} s must be a whole multiple (>= 1) of control_period_s = {period:g} s")
    return k


def _coerce(value: Any, spec: _Spec, where: str) -> Any:
    if spec.kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(f"{where}: must be a number, got {type(value).__name__} {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ScenarioError(f"{where}: must be finite, got {value!r}")
    elif spec.kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(f"{where}: must be an integer, got {type(value).__name__} {value!r}")
    elif spec.kind is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f"{where}: must be true or false, got {type(value).__name__} {value!r}")
    elif spec.kind is str:
        if not isinstance(value, str):
            raise ScenarioError(f"{where}: must be a string, got {type(value).__name__} {value!r}")
    if spec.check is not None:
        err = spec.check(value)
        if err:
            raise ScenarioError(f"{where}: {err}, got {value!r}")
    return value


def _table(doc: Mapping[str, Any], name: str, specs: dict[str, _Spec], path: Path,
           required: bool = True) -> dict[str, Any]:
    raw = doc.get(name)
    if raw is None and required:
        raise ScenarioError(f"{path}: missing table [{name}]")
    raw = checked_table(raw, f"{path}: [{name}]", specs, ScenarioError)
    out: dict[str, Any] = {}
    for key, spec in specs.items():
        where = f"{path}: [{name}] {key}"
        if key in raw:
            out[key] = _coerce(raw[key], spec, where)
        elif spec.default is None and required:
            raise ScenarioError(f"{where}: required key missing ({spec.doc})")
        else:
            out[key] = spec.default
    return out


def _fsw_values(raw: Any, where: str) -> dict[str, float]:
    if not isinstance(raw, dict):
        raise ScenarioError(f"{where}: must be a table of key = number, got {type(raw).__name__}")
    out: dict[str, float] = {}
    for key, value in raw.items():
        w = f"{where} {key}"
        if key in HARNESS_NODE_KEYS:
            raise ScenarioError(f"{w}: set by the harness from [run] (control_period_s, attitude_source); "
                                "remove it from the scenario")
        if key in MODEL_KEYS:
            raise ScenarioError(f"{w}: a spacecraft-model value, derived from [plant] (the truth); to give the "
                                "flight code a different belief, state it in [model_error] "
                                f"({', '.join(sorted(MODEL_ERROR_SPECS))})")
        if isinstance(value, bool):
            value = 1.0 if value else 0.0
        if not isinstance(value, (int, float)):
            raise ScenarioError(f"{w}: must be a number, got {type(value).__name__} {value!r}")
        if not math.isfinite(float(value)):
            raise ScenarioError(f"{w}: must be finite, got {value!r}")
        if len(key) > 63 or not key.replace("_", "").isalnum():
            raise ScenarioError(f"{w}: not a valid config key name (letters, digits, _; <= 63 chars)")
        out[key] = float(value)
    return out


def _plant_table(raw: Any, path: Path, plant_fields: Mapping[str, Any] | None) -> dict[str, Any]:
    where = f"{path}: [plant]"
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise ScenarioError(f"{where} must be a table, got {type(raw).__name__}")
    if plant_fields is None:
        return dict(raw)
    unknown = sorted(set(raw) - set(plant_fields))
    if unknown:
        raise ScenarioError(f"{where} unknown key(s) {', '.join(unknown)}; allowed: {', '.join(sorted(plant_fields))}")
    for key, value in raw.items():
        _check_like(value, plant_fields[key], f"{where} {key}")
    return dict(raw)


def _check_like(value: Any, default: Any, where: str) -> None:
    """The value must have the shape and type of the PlantConfig field's default."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ScenarioError(f"{where}: must be true or false, got {value!r}")
    elif isinstance(default, (int, float)):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(f"{where}: must be a number, got {type(value).__name__} {value!r}")
        if isinstance(default, int) and not isinstance(value, int):
            raise ScenarioError(f"{where}: must be an integer, got {value!r}")
        if not math.isfinite(float(value)):
            raise ScenarioError(f"{where}: must be finite, got {value!r}")
    elif isinstance(default, str):
        if not isinstance(value, str):
            raise ScenarioError(f"{where}: must be a string, got {value!r}")
    elif isinstance(default, (tuple, list)):
        # Element types here; the allowed lengths (e.g. 3 or 9 inertia values) are PlantConfig's to check.
        if not isinstance(value, list):
            raise ScenarioError(f"{where}: must be an array of numbers, got {value!r}")
        proto = default[0] if len(default) else 0.0
        for j, v in enumerate(value):
            if isinstance(v, list):                    # nested arrays, e.g. one quaternion per satellite
                for jj, x in enumerate(v):
                    _check_like(x, 0.0, f"{where}[{j}][{jj}]")
            else:
                _check_like(v, proto, f"{where}[{j}]")


def _check_space_weather(plant: Mapping[str, Any], duration_s: float, where: str) -> None:
    """A daily NRLMSIS index history ([plant] msis_daily) must cover every UTC day of the run."""
    rows = plant.get("msis_daily")
    if not rows or plant.get("atmosphere") != "nrlmsis":
        return
    try:
        from sim.atmosphere import days_spanned  # noqa: PLC0415
        from sim.plant import PlantConfig  # noqa: PLC0415
    except ImportError:
        return
    need = days_spanned(plant.get("epoch_utc", PlantConfig.epoch_utc), duration_s)
    if need > len(rows):
        raise ScenarioError(f"{where}: the run spans {need} UTC days from [plant] epoch_utc, but [plant] "
                            f"msis_daily has {len(rows)} rows (one per day)")


def _check_with_plant_config(plant: Mapping[str, Any], path: Path) -> None:
    """Let sim.plant.PlantConfig check ranges and shapes now, so a bad [plant] fails at load time."""
    try:
        from sim.plant import PlantConfig  # noqa: PLC0415
    except ImportError:
        return
    try:
        PlantConfig.from_dict(plant)
    except (TypeError, ValueError) as e:
        raise ScenarioError(f"{path}: [plant] {e}") from None


def plant_field_defaults() -> dict[str, Any] | None:
    """Field name -> default of sim.plant.PlantConfig, or None if sim is not importable."""
    try:
        from sim.plant import PlantConfig  # noqa: PLC0415  (optional at validation time)
    except ImportError:
        return None
    out: dict[str, Any] = {}
    for f in dataclasses.fields(PlantConfig):
        if f.default is not dataclasses.MISSING:
            out[f.name] = f.default
        elif f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
            out[f.name] = f.default_factory()  # type: ignore[misc]
        else:
            out[f.name] = None
    return out


def apply_sets(doc: dict[str, Any], sets: list[str] | tuple[str, ...], where: str) -> dict[str, Any]:
    """Apply `TABLE.KEY=VALUE` overrides (VALUE in TOML syntax: 1e-11, true, "ekf", [1, 2, 3]).

    TABLE is run, metrics, sensors, plant, swarm, fsw or fsw.satN (N = 1..n_sats); the result is validated
    like the file itself, so a bad key or value is reported with the same messages."""
    import copy  # noqa: PLC0415
    doc = copy.deepcopy(doc)
    for item in sets:
        lhs, eq, rhs = item.partition("=")
        if not eq or "." not in lhs:
            raise ScenarioError(f"{where} --set {item!r}: expected TABLE.KEY=VALUE, e.g. plant.density_kg_m3=2e-11")
        *tables, key = lhs.strip().split(".")
        table = ".".join(tables)
        if table not in ("run", "metrics", "sensors", "plant", "model_error", "faults", "swarm", "fsw") + tuple(
                f"fsw.sat{i}" for i in range(1, MAX_SATS + 1)):
            raise ScenarioError(f"{where} --set {item!r}: unknown table [{table}]; allowed: run, metrics, "
                                f"sensors, plant, model_error, faults, swarm, fsw, fsw.sat1 .. fsw.sat{MAX_SATS}")
        try:
            value = tomllib.loads(f"v = {rhs.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            raise ScenarioError(f"{where} --set {item!r}: {rhs.strip()!r} is not a TOML value "
                                '(strings need quotes: run.attitude_source="ekf")') from None
        node = doc
        for t in tables:
            node = node.setdefault(t, {})
            if not isinstance(node, dict):
                raise ScenarioError(f"{where} --set {item!r}: [{table}] is not a table in the file")
        node[key] = value
    return doc


def load(path: str | Path, plant_fields: Mapping[str, Any] | None | bool = True,
         sets: list[str] | tuple[str, ...] = ()) -> Scenario:
    """Read and validate a scenario file, with optional `TABLE.KEY=VALUE` overrides.

    plant_fields: mapping field -> default used to check [plant] (True: take them from
    sim.plant.PlantConfig; None/False: accept [plant] as is and let PlantConfig check it)."""
    path = Path(path)
    _, doc = read_toml(path, "scenario file", ScenarioError)
    if sets:
        doc = apply_sets(doc, sets, str(path))
    scn = from_dict(doc, path, plant_fields)
    return dataclasses.replace(scn, overrides=tuple(sets))


def from_dict(doc: Mapping[str, Any], path: str | Path = "<scenario>",
              plant_fields: Mapping[str, Any] | None | bool = True) -> Scenario:
    path = Path(path)
    known = {"run", "metrics", "sensors", "plant", "model_error", "faults", "fsw", "swarm"}
    unknown = sorted(set(doc) - known)
    if unknown:
        raise ScenarioError(f"{path}: unknown table(s)/key(s) {', '.join(unknown)}; allowed tables: "
                            f"{', '.join(sorted(known))}")
    run = _table(doc, "run", _RUN, path)
    met = _table(doc, "metrics", _METRICS, path, required=False)
    sen = _table(doc, "sensors", _SENSORS, path, required=False)

    dt = run["control_period_s"]
    duration_s = run["duration_h"] * 3600.0
    _check_duration(duration_s, run["record_interval_s"], f"{path}: [run] duration_h")
    _check_multiple(duration_s, dt, f"{path}: [run] duration_h")
    _check_multiple(run["record_interval_s"], dt, f"{path}: [run] record_interval_s")
    every = {}
    for key in ("mag", "gnss", "rel"):
        p = sen[f"{key}_period_s"]
        every[key] = 1 if p is None else _check_multiple(p, dt, f"{path}: [sensors] {key}_period_s")

    check_plant = plant_fields is True
    if plant_fields is True:
        plant_fields = plant_field_defaults()
    elif plant_fields is False:
        plant_fields = None
    plant = _plant_table(doc.get("plant"), path, plant_fields)
    if check_plant:
        _check_with_plant_config(plant, path)
        _check_space_weather(plant, duration_s, f"{path}: [run] duration_h")
    try:
        model_error = parse_model_error(doc.get("model_error"), f"{path}: [model_error]")
    except ModelErrorError as e:
        raise ScenarioError(str(e)) from None
    n_sats_raw = plant.get("n_sats", 2)
    try:
        faults = parse_faults(doc.get("faults"), f"{path}: [faults]",
                              n_sats_raw if isinstance(n_sats_raw, int) and 2 <= n_sats_raw <= MAX_SATS else 2)
    except FaultSpecError as e:
        raise ScenarioError(str(e)) from None

    fsw_raw = doc.get("fsw", {})
    if not isinstance(fsw_raw, dict):
        raise ScenarioError(f"{path}: [fsw] must be a table, got {type(fsw_raw).__name__}")
    common_raw = {k: v for k, v in fsw_raw.items() if not isinstance(v, dict)}
    subs = {k: v for k, v in fsw_raw.items() if isinstance(v, dict)}
    n_sats = plant.get("n_sats", 2)
    if isinstance(n_sats, bool) or not isinstance(n_sats, int) or not 2 <= n_sats <= MAX_SATS:
        raise ScenarioError(f"{path}: [plant] n_sats: an integer 2..{MAX_SATS} (node ids 1..{MAX_SATS}: the harness's "
                            f"in-library bus; the CAN identifiers' node field allows 254), got {n_sats!r}")
    if n_sats > 2 and doc.get("swarm") is None:
        raise ScenarioError(f"{path}: [plant] n_sats = {n_sats}: more than a pair needs a [swarm] table "
                            "(slot guidance; the C1 guidance is the pair's)")
    allowed = {f"sat{i}" for i in range(1, n_sats + 1)}
    bad_subs = sorted(set(subs) - allowed)
    if bad_subs:
        raise ScenarioError(f"{path}: [fsw] unknown sub-table(s) {', '.join('fsw.' + b for b in bad_subs)}; "
                            f"allowed: [fsw.sat1] .. [fsw.sat{n_sats}] ([plant] n_sats = {n_sats})")
    common = _fsw_values(common_raw, f"{path}: [fsw]")
    per = tuple(_fsw_values(subs.get(f"sat{i}", {}), f"{path}: [fsw.sat{i}]") for i in range(1, n_sats + 1))
    try:
        swarm = parse_swarm(doc.get("swarm"), f"{path}: [swarm]", n_sats, dt)
    except SwarmError as e:
        raise ScenarioError(str(e)) from None
    if swarm is not None:
        for i, p in enumerate(({},) + per):
            bad = sorted(k for k in (common if i == 0 else p) if k in ("slot_mode", "slot_target_m"))
            if bad:
                raise ScenarioError(f"{path}: [fsw{'' if i == 0 else f'.sat{i}'}] {', '.join(bad)}: set by the "
                                    "harness from [swarm] (the slot assignment)")

    return Scenario(
        path=path, name=run["name"], description=run["description"], seed=run["seed"],
        duration_s=duration_s, control_period_s=dt, attitude_source=run["attitude_source"],
        record_interval_s=run["record_interval_s"], max_consecutive_misses=run["max_consecutive_misses"],
        control=run["control"], can_log=run["can_log"], c1_tol_m=met["C1_tol_m"], alpha_settle_s=met["alpha_settle_h"] * 3600.0,
        att_est_tol_deg=met["att_est_tol_deg"], mag_every=every["mag"], gnss_every=every["gnss"],
        rel_every=every["rel"], plant=plant, model_error=model_error, faults=faults, fsw_common=common,
        fsw_per_node=per, swarm=swarm)


def reference() -> str:
    """Markdown table of the [run], [metrics], [sensors] keys (for docs/sil.md)."""
    lines = ["| table | key | type | default | meaning |", "| --- | --- | --- | --- | --- |"]
    for tname, specs in (("run", _RUN), ("metrics", _METRICS), ("sensors", _SENSORS)):
        for key, s in specs.items():
            d = "required" if s.default is None and tname != "sensors" else (
                "control period" if s.default is None else repr(s.default))
            lines.append(f"| [{tname}] | `{key}` | {s.kind.__name__} | {d} | {s.doc} |")
    return "\n".join(lines)
