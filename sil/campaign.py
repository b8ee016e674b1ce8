"""Campaign files (TOML): a base scenario, a master seed and the axes to sample or sweep.

    [campaign]
    name = "paper_launch"                 # optional (default: the file's stem)
    scenario = "../scenarios/paper.toml"  # relative to this file
    runs = 20                             # run ids 0 .. runs-1 (`--runs N` overrides)
    master_seed = 2026                    # every sampled value comes from (master_seed, run id)
    first_seed = 1                        # optional: run i uses [run] seed = first_seed + i
    hours = 12.0                          # optional: [run] duration_h of every run (`--hours` overrides)
    attitude_source = "ekf"               # optional
    set = ["fsw.guid_dT_s=600.0"]         # optional: `--set` items applied to every run

    [axes."plant.density_kg_m3"]          # any `--set` key (TABLE.KEY) or run.seed
    dist = "loguniform"                   # uniform | normal | loguniform | integers | choice
    low = 5e-12
    high = 2e-11

    [axes."fsw.guid_dT_s"]                # a sweep: explicit values ...
    values = [300.0, 600.0]
    [axes."plant.eject_sigma_m_s"]        # ... or a grid
    grid = { start = 0.01, stop = 0.03, num = 3 }
    [axes."plant.msis_f107a_sfu"]         # a linked axis: run i takes the other axis's value
    same_as = "plant.msis_f107_sfu"

The values of run i are a function of (master_seed, i) alone: a sampled axis draws from
numpy.random.default_rng([master_seed, i, crc32(key)]) (its own stream, so adding or reordering
axes does not change the others), the sweep axes form a grid (cartesian product, axes sorted by
key) whose point i mod (grid size) run i takes, and the seed of run i is first_seed + i, or drawn
from SeedSequence([master_seed, i]) when first_seed is absent (unless run.seed is an axis). So a
campaign is reproducible run for run whatever the cluster size or completion order, and growing
`runs` only adds runs. The values reach the scenario as `--set TABLE.KEY=VALUE` items, through
the same validation as the command line's, so every run's scenario is checked before anything runs.

A scenario file given where a campaign is expected is a seed sweep: run i = that scenario with
seed + i (the `sil mc SCENARIO --runs N` of before).
"""
from __future__ import annotations

import hashlib
import json
import math
import tomllib
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sil import scenario as S
from sil.tables import checked_table, read_toml

SET_TABLES = ("run", "metrics", "sensors", "plant", "model_error", "faults", "fsw", "fsw.sat1", "fsw.sat2")
DISTS = ("uniform", "normal", "loguniform", "integers", "choice")
_AXIS_KEYS = {"dist", "low", "high", "mean", "sigma", "values", "weights", "grid", "same_as"}
_CAMPAIGN_KEYS = ("name", "scenario", "runs", "master_seed", "first_seed", "hours", "attitude_source", "set",
                  "description")
SEED_MAX = 2**63 - 1


class CampaignError(ValueError):
    """A campaign file is unreadable or holds a bad value; the message names the file and the key."""


@dataclass(frozen=True)
class Axis:
    key: str                     # TABLE.KEY as for --set, or run.seed
    kind: str                    # one of DISTS, or "values" / "grid" (sweeps), or "same_as" (linked)
    params: Mapping[str, Any]
    points: tuple[Any, ...] = ()   # sweeps: the values in order

    @property
    def sweep(self) -> bool:
        return self.kind in ("values", "grid")

    def draw(self, rng: np.random.Generator) -> Any:
        p = self.params
        if self.kind == "uniform":
            return float(rng.uniform(p["low"], p["high"]))
        if self.kind == "loguniform":
            return float(math.exp(rng.uniform(math.log(p["low"]), math.log(p["high"]))))
        if self.kind == "integers":
            return int(rng.integers(p["low"], p["high"], endpoint=True))
        if self.kind == "choice":
            vals = p["values"]
            j = int(rng.choice(len(vals), p=p.get("weights")))
            return vals[j]
        if self.kind == "normal":
            lo, hi = p.get("low", -math.inf), p.get("high", math.inf)
            for _ in range(10_000):            # truncated normal by rejection (the bounds were checked)
                v = float(rng.normal(p["mean"], p["sigma"]))
                if lo <= v <= hi:
                    return v
            raise CampaignError(f"axis {self.key}: normal(mean {p['mean']}, sigma {p['sigma']}) gave no value in "
                                f"[{lo}, {hi}] in 10000 draws; widen the bounds")
        raise AssertionError(self.kind)


@dataclass(frozen=True)
class Campaign:
    path: Path
    name: str
    scenario_path: Path
    scenario_text: str
    runs: int
    master_seed: int
    first_seed: int | None
    hours: float | None
    attitude_source: str | None
    sets: tuple[str, ...]
    axes: tuple[Axis, ...]
    description: str = ""
    text: str = ""                          # the campaign file verbatim ("" for a scenario seed sweep)
    seed_sweep: bool = False                # built from a scenario file (no [campaign] table)

    @property
    def sweep_axes(self) -> tuple[Axis, ...]:
        return tuple(sorted((a for a in self.axes if a.sweep), key=lambda a: a.key))

    @property
    def linked_axes(self) -> tuple[Axis, ...]:
        return tuple(a for a in self.axes if a.kind == "same_as")

    @property
    def sampled_axes(self) -> tuple[Axis, ...]:
        return tuple(a for a in self.axes if not a.sweep and a.kind != "same_as")

    @property
    def grid_size(self) -> int:
        n = 1
        for a in self.sweep_axes:
            n *= len(a.points)
        return n

    def identity(self) -> dict[str, Any]:
        """What decides every run's inputs (all but `runs`; the scenario by its content, not its path, so a
        resume from another folder is the same campaign): a results folder records it, a resume compares it."""
        return {"scenario_sha256": hashlib.sha256(self.scenario_text.encode()).hexdigest(),
                "master_seed": self.master_seed,
                "first_seed": self.first_seed, "hours": self.hours, "attitude_source": self.attitude_source,
                "set": list(self.sets), "seed_sweep": self.seed_sweep,
                "axes": [{"key": a.key, "kind": a.kind, "params": _plain(a.params), "points": _plain(a.points)}
                         for a in sorted(self.axes, key=lambda a: a.key)]}

    def with_overrides(self, runs: int | None = None, hours: float | None = None,
                       attitude_source: str | None = None, sets: Sequence[str] = ()) -> Campaign:
        import dataclasses  # noqa: PLC0415
        ch: dict[str, Any] = {}
        if runs is not None:
            ch["runs"] = _check_runs(runs, f"{self.path}: --runs")
        if hours is not None:
            ch["hours"] = float(hours)
        if attitude_source is not None:
            ch["attitude_source"] = attitude_source
        if sets:
            ch["sets"] = self.sets + tuple(sets)
        return dataclasses.replace(self, **ch)


@dataclass(frozen=True)
class RunSpec:
    """The inputs of one run: its id, seed and the --set items (base first, then the axes)."""
    run_id: int
    seed: int
    values: Mapping[str, Any]          # axis key -> value (run.seed excluded: it is `seed`)
    sets: tuple[str, ...]              # everything applied to the scenario file, in order

    def rerun_command(self, camp: Campaign, scenario_arg: str | None = None, out: str | None = None) -> str:
        """The `python -m sil run` command that reproduces this run alone."""
        import shlex  # noqa: PLC0415
        args = ["python", "-m", "sil", "run", scenario_arg or str(camp.scenario_path), "--transport", "inproc",
                "--seed", str(self.seed)]
        if camp.hours is not None:
            args += ["--hours", repr(float(camp.hours))]
        if camp.attitude_source is not None:
            args += ["--attitude-source", camp.attitude_source]
        for s in self.sets:
            args += ["--set", s]
        args += ["--out", out or f"out/rerun/run_{self.run_id:06d}"]
        return " ".join(shlex.quote(a) for a in args)


def _plain(o: Any) -> Any:
    return json.loads(json.dumps(o, default=str))


def _check_runs(v: Any, where: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        raise CampaignError(f"{where}: must be an integer >= 1, got {v!r}")
    if v > 10_000_000:
        raise CampaignError(f"{where}: {v} runs is more than the 10,000,000 a campaign may hold")
    return v


def _number(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise CampaignError(f"{where}: must be a finite number, got {v!r}")
    return float(v)


def _integer(v: Any, where: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise CampaignError(f"{where}: must be an integer, got {v!r}")
    return v


def toml_value(v: Any) -> str:
    """A value as TOML text for `--set` (floats by repr: they read back to the same double)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else ("inf" if v > 0 else "-inf"))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise CampaignError(f"cannot write {type(v).__name__} {v!r} as a scenario value")


def _check_key(key: str, where: str) -> None:
    *tables, name = key.split(".")
    table = ".".join(tables)
    if not tables or not name or table not in SET_TABLES:
        raise CampaignError(f"{where}: {key!r} is not a scenario key TABLE.KEY with TABLE one of "
                            f"{', '.join(SET_TABLES)} (e.g. plant.density_kg_m3, run.seed)")
    if key in ("run.duration_h",):
        raise CampaignError(f"{where}: {key} cannot be an axis (every run of a campaign lasts [campaign] hours)")


def _flatten_axes(raw: Any, prefix: str, where: str) -> list[tuple[str, Mapping[str, Any]]]:
    """[axes.plant.x] and [axes."plant.x"] are the same axis: a table holding dist/values/grid is a leaf."""
    if not isinstance(raw, Mapping):
        raise CampaignError(f"{where}: [axes.{prefix}] must be a table (dist = ..., or values = [...]), "
                            f"got {type(raw).__name__} {raw!r}")
    out: list[tuple[str, Mapping[str, Any]]] = []
    for k, v in raw.items():
        key = f"{prefix}.{k}" if prefix else k
        if not isinstance(v, Mapping):
            raise CampaignError(f"{where}: [axes.{prefix or k}] {k}: an axis is a table with dist = ... or "
                                f"values = [...] or grid = {{...}}, got {v!r}")
        if _AXIS_KEYS & set(v):
            out.append((key, v))
        else:
            out += _flatten_axes(v, key, where)
    return out


def parse_axis(key: str, raw: Mapping[str, Any], where: str) -> Axis:
    w = f"{where}: [axes.\"{key}\"]"
    _check_key(key, w)
    if "same_as" in raw:
        checked_table(raw, w, ("same_as",), CampaignError)
        if not isinstance(raw["same_as"], str) or raw["same_as"] == key:
            raise CampaignError(f"{w} same_as: must name another axis (TABLE.KEY), got {raw['same_as']!r}")
        return Axis(key, "same_as", {"axis": raw["same_as"]})
    # dist = "choice" lists its values too: those are not a sweep
    kinds = [k for k in ("dist", "values", "grid") if k in raw and not (k == "values" and raw.get("dist") == "choice")]
    if len(kinds) != 1 or (kinds == ["values"] and "dist" in raw):
        raise CampaignError(f"{w}: give exactly one of dist = \"{'|'.join(DISTS)}\", values = [...] (a sweep) "
                            f"or grid = {{start, stop, num}} (a sweep), got {', '.join(sorted(raw)) or 'nothing'}")
    if "dist" in raw:
        dist = raw["dist"]
        if dist not in DISTS:
            raise CampaignError(f"{w} dist: must be one of {', '.join(map(repr, DISTS))}, got {dist!r}")
        need = {"uniform": ("low", "high"), "loguniform": ("low", "high"), "integers": ("low", "high"),
                "normal": ("mean", "sigma"), "choice": ("values",)}[dist]
        optional = {"normal": ("low", "high"), "choice": ("weights",)}.get(dist, ())
        checked_table(raw, w, ("dist",) + need + optional, CampaignError)
        for k in need:
            if k not in raw:
                raise CampaignError(f"{w}: dist = {dist!r} needs {k}")
        p: dict[str, Any] = {}
        if dist == "choice":
            vals = raw["values"]
            if not isinstance(vals, list) or not vals:
                raise CampaignError(f"{w} values: must be a non-empty array, got {vals!r}")
            p["values"] = list(vals)
            if "weights" in raw:
                wts = raw["weights"]
                if not isinstance(wts, list) or len(wts) != len(vals):
                    raise CampaignError(f"{w} weights: must be an array of {len(vals)} numbers, got {wts!r}")
                wv = [_number(x, f"{w} weights") for x in wts]
                if any(x < 0 for x in wv) or sum(wv) <= 0:
                    raise CampaignError(f"{w} weights: must be >= 0 with a positive sum, got {wts!r}")
                p["weights"] = [x / sum(wv) for x in wv]
        elif dist == "integers":
            p["low"], p["high"] = _integer(raw["low"], f"{w} low"), _integer(raw["high"], f"{w} high")
            if p["low"] > p["high"]:
                raise CampaignError(f"{w}: low {p['low']} > high {p['high']}")
        elif dist == "normal":
            p["mean"], p["sigma"] = _number(raw["mean"], f"{w} mean"), _number(raw["sigma"], f"{w} sigma")
            if p["sigma"] <= 0:
                raise CampaignError(f"{w} sigma: must be > 0, got {raw['sigma']!r}")
            for k in ("low", "high"):
                if k in raw:
                    p[k] = _number(raw[k], f"{w} {k}")
            if p.get("low", -math.inf) >= p.get("high", math.inf):
                raise CampaignError(f"{w}: low {p['low']} >= high {p['high']}")
        else:
            p["low"], p["high"] = _number(raw["low"], f"{w} low"), _number(raw["high"], f"{w} high")
            if p["low"] >= p["high"]:
                raise CampaignError(f"{w}: low {p['low']!r} must be < high {p['high']!r}")
            if dist == "loguniform" and p["low"] <= 0:
                raise CampaignError(f"{w} low: loguniform needs low > 0, got {p['low']!r}")
        return Axis(key, dist, p)
    if "values" in raw:
        checked_table(raw, w, ("values",), CampaignError)
        vals = raw["values"]
        if not isinstance(vals, list) or not vals:
            raise CampaignError(f"{w} values: must be a non-empty array, got {vals!r}")
        return Axis(key, "values", {}, tuple(vals))
    checked_table(raw, w, ("grid",), CampaignError)
    g = raw["grid"]
    if not isinstance(g, Mapping):
        raise CampaignError(f"{w} grid: must be a table {{ start = ..., stop = ..., num = ... }}, got {g!r}")
    checked_table(g, f"{w} grid", ("start", "stop", "num"), CampaignError)
    for k in ("start", "stop", "num"):
        if k not in g:
            raise CampaignError(f"{w} grid: needs {k}")
    num = _integer(g["num"], f"{w} grid num")
    if num < 1:
        raise CampaignError(f"{w} grid num: must be >= 1, got {num}")
    pts = tuple(float(x) for x in np.linspace(_number(g["start"], f"{w} grid start"),
                                              _number(g["stop"], f"{w} grid stop"), num))
    return Axis(key, "grid", {"start": g["start"], "stop": g["stop"], "num": num}, pts)


def load(path: str | Path) -> Campaign:
    """A campaign file, or a scenario file (no [campaign] table) as a seed sweep of --runs runs."""
    path = Path(path)
    text, doc = read_toml(path, "campaign file", CampaignError)
    if "campaign" not in doc:
        if "run" in doc:                         # a scenario: a seed sweep
            return Campaign(path=path, name=path.stem, scenario_path=path, scenario_text=text, runs=1,
                            master_seed=0, first_seed=None, hours=None, attitude_source=None, sets=(), axes=(),
                            seed_sweep=True)
        raise CampaignError(f"{path}: no [campaign] table (a campaign file) and no [run] table (a scenario file)")
    unknown = sorted(set(doc) - {"campaign", "axes"})
    if unknown:
        raise CampaignError(f"{path}: unknown table(s) {', '.join(unknown)}; allowed: [campaign], [axes.KEY]")
    c = checked_table(doc["campaign"], f"{path}: [campaign]", _CAMPAIGN_KEYS, CampaignError)
    for k in ("scenario", "runs", "master_seed"):
        if k not in c:
            raise CampaignError(f"{path}: [campaign] {k}: required key missing")
    w = f"{path}: [campaign]"
    if not isinstance(c["scenario"], str) or not c["scenario"]:
        raise CampaignError(f"{w} scenario: must be a path (relative to the campaign file), got {c['scenario']!r}")
    scn_path = (path.parent / c["scenario"]) if not Path(c["scenario"]).is_absolute() else Path(c["scenario"])
    scn_path = Path(_relpath(scn_path))
    try:
        scn_text = scn_path.read_text(encoding="utf-8")
    except OSError as e:
        raise CampaignError(f"{w} scenario: cannot read {scn_path}: {e.strerror or e}") from None
    runs = _check_runs(c["runs"], f"{w} runs")
    ms = _integer(c["master_seed"], f"{w} master_seed")
    if not 0 <= ms <= SEED_MAX:
        raise CampaignError(f"{w} master_seed: must be in [0, 2^63), got {ms}")
    first = c.get("first_seed")
    if first is not None:
        first = _integer(first, f"{w} first_seed")
        if not 0 <= first <= SEED_MAX:
            raise CampaignError(f"{w} first_seed: must be in [0, 2^63), got {first}")
    hours = c.get("hours")
    if hours is not None:
        hours = _number(hours, f"{w} hours")
        if hours <= 0:
            raise CampaignError(f"{w} hours: must be > 0, got {c['hours']!r}")
    att = c.get("attitude_source")
    if att is not None and att not in S.ATTITUDE_SOURCES:
        raise CampaignError(f"{w} attitude_source: must be one of {', '.join(S.ATTITUDE_SOURCES)}, got {att!r}")
    sets = c.get("set", [])
    if not isinstance(sets, list) or not all(isinstance(s, str) for s in sets):
        raise CampaignError(f"{w} set: must be an array of \"TABLE.KEY=VALUE\" strings, got {sets!r}")
    for k in ("name", "description"):
        if k in c and not isinstance(c[k], str):
            raise CampaignError(f"{w} {k}: must be a string, got {c[k]!r}")
    axes = tuple(parse_axis(k, v, str(path)) for k, v in _flatten_axes(doc.get("axes", {}), "", str(path)))
    own = {a.key for a in axes if a.kind != "same_as"}
    for a in axes:
        if a.kind == "same_as" and a.params["axis"] not in own:
            raise CampaignError(f"{path}: [axes.\"{a.key}\"] same_as: {a.params['axis']!r} is not a sampled or "
                                f"swept axis of this campaign (axes: {', '.join(sorted(own)) or 'none'})")
    if first is not None and any(a.key == "run.seed" for a in axes):
        raise CampaignError(f"{w} first_seed: run.seed is also an axis; keep one of the two")
    camp = Campaign(path=path, name=c.get("name", path.stem), scenario_path=scn_path, scenario_text=scn_text,
                    runs=runs, master_seed=ms, first_seed=first, hours=hours, attitude_source=att,
                    sets=tuple(sets), axes=axes, description=c.get("description", ""), text=text)
    if first is not None and first + runs - 1 > SEED_MAX:
        raise CampaignError(f"{w} first_seed: first_seed + runs - 1 is beyond 2^63 - 1")
    return camp


def _relpath(p: Path) -> str:
    import os  # noqa: PLC0415
    try:
        return os.path.relpath(p)
    except ValueError:
        return str(p)


def seed_sweep(camp: Campaign, runs: int, first_seed: int | None) -> Campaign:
    """A scenario file as a campaign: runs seeds from first_seed (default: the scenario's [run] seed)."""
    import dataclasses  # noqa: PLC0415
    if first_seed is None:
        try:
            first_seed = S.from_dict(tomllib.loads(camp.scenario_text), camp.scenario_path, plant_fields=False).seed
        except S.ScenarioError as e:
            raise CampaignError(str(e)) from None
    return dataclasses.replace(camp, runs=_check_runs(runs, f"{camp.path}: --runs"), first_seed=first_seed)


def run_spec(camp: Campaign, i: int) -> RunSpec:
    """Run i's inputs, from (master_seed, i) alone."""
    if not 0 <= i < camp.runs:
        raise IndexError(i)
    values: dict[str, Any] = {}
    sweep = camp.sweep_axes
    if sweep:
        j = i % camp.grid_size
        idx = []
        for a in reversed(sweep):            # last axis fastest
            idx.append(j % len(a.points))
            j //= len(a.points)
        for a, k in zip(sweep, reversed(idx)):
            values[a.key] = a.points[k]
    for a in camp.sampled_axes:
        rng = np.random.default_rng([camp.master_seed, i, zlib.crc32(a.key.encode())])
        values[a.key] = a.draw(rng)
    for a in camp.linked_axes:
        values[a.key] = values[a.params["axis"]]
    values = {k: values[k] for k in sorted(values)}
    if "run.seed" in values:
        seed = values.pop("run.seed")
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= SEED_MAX:
            raise CampaignError(f"{camp.path}: [axes.\"run.seed\"] run {i}: a seed must be an integer in "
                                f"[0, 2^63), got {seed!r}")
    elif camp.first_seed is not None:
        seed = camp.first_seed + i
    else:
        seed = int(np.random.SeedSequence([camp.master_seed, i]).generate_state(1, np.uint64)[0] >> np.uint64(1))
    sets = camp.sets + tuple(f"{k}={toml_value(v)}" for k, v in values.items())
    return RunSpec(i, seed, values, sets)


def scenario_of(camp: Campaign, spec: RunSpec, plant_fields: bool = True) -> S.Scenario:
    """Run spec -> the validated Scenario, exactly as `python -m sil run` builds it from its rerun command."""
    import dataclasses  # noqa: PLC0415
    where = str(camp.scenario_path)
    doc = tomllib.loads(camp.scenario_text)
    if spec.sets:
        doc = S.apply_sets(doc, spec.sets, where)
    scn = dataclasses.replace(S.from_dict(doc, camp.scenario_path, plant_fields), overrides=tuple(spec.sets))
    return scn.with_overrides(hours=camp.hours, seed=spec.seed, attitude_source=camp.attitude_source)


def validate_all(camp: Campaign, ids: Sequence[int] | None = None) -> list[RunSpec]:
    """Every run's spec, each scenario built and checked (CampaignError names the run and the axis)."""
    out = []
    for i in (range(camp.runs) if ids is None else ids):
        spec = run_spec(camp, i)
        try:
            scenario_of(camp, spec)
        except S.ScenarioError as e:
            vals = ", ".join(f"{k} = {toml_value(v)}" for k, v in spec.values.items())
            raise CampaignError(f"{camp.path}: run {i} ({vals or 'no axis values'}; seed {spec.seed}): {e}") from None
        out.append(spec)
    return out


def axis_columns(camp: Campaign) -> list[str]:
    return sorted(a.key for a in camp.axes if a.key != "run.seed")
