"""Configuration files (YAML, SI units): loading, validation and resolution of names.

A scenario names a rail, a pad, a ballast bed, sleeper types and a vehicle; each lives in its own
small file under a config root (``rails/``, ``pads/``, ``ballast/``, ``sleepers/``, ``vehicles/``,
``scenarios/``). :func:`load_scenario` reads a scenario, applies ``--set key=value`` overrides,
validates everything and raises one :class:`ConfigError` listing *every* problem (file, key, value
and what is allowed) — never a traceback for a user's mistake.
"""
from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from .sleeper import Profile, SleeperSpec

KINDS = ("rails", "pads", "ballast", "sleepers", "vehicles", "scenarios")


@dataclass
class Problem:
    file: str
    key: str
    value: object
    allowed: str

    def __str__(self):
        v = "<missing>" if self.value is _MISSING else repr(self.value)
        return f"{self.file}: {self.key} = {v}: {self.allowed}"


class ConfigError(Exception):
    """One or more problems in the configuration; ``problems`` lists them all."""

    def __init__(self, problems):
        self.problems = list(problems)
        super().__init__("invalid configuration:\n  " + "\n  ".join(str(p) for p in self.problems))


_MISSING = object()


def builtin_config_root() -> Path:
    """The built-in config folder: the source tree's ``config/`` or the installed
    ``share/railsim_nodes/config``."""
    here = Path(__file__).resolve().parents[2] / "config"
    if (here / "scenarios").is_dir():
        return here
    for prefix in [sys.prefix, *os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)]:
        p = Path(prefix) / "share" / "railsim_nodes" / "config"
        if (p / "scenarios").is_dir():
            return p
    return here


# ------------------------------------------------------------------------------------ schema
@dataclass
class Num:
    """A number field. ``lo``/``hi`` bounds (``lo_open``: strictly greater), unit for messages,
    ``plausible`` (lo, hi) range to catch wrong units."""
    unit: str = ""
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    required: bool = True
    default: object = None
    integer: bool = False
    plausible: tuple | None = None
    hint: str = ""


@dataclass
class Choice:
    options: tuple
    required: bool = True
    default: object = None


@dataclass
class Text:
    required: bool = True
    default: object = None


@dataclass
class Flag:
    required: bool = False
    default: bool = False


@dataclass
class Any_:
    required: bool = False
    default: object = None


class Checker:
    """Collects problems while reading one file."""

    def __init__(self, file):
        self.file = str(file)
        self.problems: list[Problem] = []

    def add(self, key, value, allowed):
        self.problems.append(Problem(self.file, key, value, allowed))

    def fields(self, data, schema, prefix=""):
        """Validate a mapping against ``schema`` (dict name -> field); returns cleaned values."""
        out = {}
        if not isinstance(data, dict):
            self.add(prefix or "<top>", data, "expected a mapping of keys to values")
            return None
        for k in data:
            if k not in schema:
                self.add(prefix + str(k), data[k],
                         f"unknown key; allowed keys here: {', '.join(sorted(schema))}")
        for k, f in schema.items():
            key = prefix + k
            if k not in data:
                if f.required:
                    self.add(key, _MISSING, "required" + (f" ({_describe(f)})" if _describe(f) else ""))
                out[k] = f.default
                continue
            out[k] = self.value(key, data[k], f)
        return out

    def value(self, key, v, f):
        if isinstance(f, Num):
            return self.number(key, v, f)
        if isinstance(f, Choice):
            if v not in f.options:
                self.add(key, v, f"one of: {', '.join(map(str, f.options))}")
                return None
            return v
        if isinstance(f, Text):
            if not isinstance(v, str) or not v:
                self.add(key, v, "a non-empty text")
                return None
            return v
        if isinstance(f, Flag):
            if not isinstance(v, bool):
                self.add(key, v, "true or false")
                return None
            return v
        return v

    def number(self, key, v, f: Num):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            if isinstance(v, str):
                try:
                    v2 = float(v)
                except ValueError:
                    self.add(key, v, f"a plain number in {f.unit or 'SI units'} (no unit text: SI only)")
                    return None
                v = v2
            else:
                self.add(key, v, f"a number{' in ' + f.unit if f.unit else ''}")
                return None
        if not math.isfinite(v):
            self.add(key, v, "a finite number")
            return None
        if f.integer and (float(v) != int(v)):
            self.add(key, v, "a whole number")
            return None
        bad = ((f.lo is not None and (v <= f.lo if f.lo_open else v < f.lo))
               or (f.hi is not None and v > f.hi))
        if bad:
            self.add(key, v, _describe(f))
            return None
        if f.plausible and not (f.plausible[0] <= v <= f.plausible[1]):
            self.add(key, v, f"outside the plausible range {f.plausible[0]:g}..{f.plausible[1]:g} {f.unit}"
                     f" — check the units (SI){': ' + f.hint if f.hint else ''}")
            return None
        return int(v) if f.integer else float(v)

    def number_list(self, key, v, f: Num, length=None, increasing=False):
        if not isinstance(v, (list, tuple)) or not v:
            self.add(key, v, "a non-empty list of numbers" + (f" in {f.unit}" if f.unit else ""))
            return None
        vals = [self.number(f"{key}[{i}]", x, f) for i, x in enumerate(v)]
        if any(x is None for x in vals):
            return None
        if length is not None and len(vals) != length:
            self.add(key, v, f"exactly {length} values")
            return None
        if increasing and any(b <= a for a, b in zip(vals[:-1], vals[1:])):
            self.add(key, v, "strictly increasing values")
            return None
        return vals

    def profile(self, key, v, f: Num, length):
        """A constant number or a table {y: [...], value: [...]} along a sleeper of ``length``."""
        if isinstance(v, dict):
            if set(v) - {"y", "value"}:
                self.add(key, v, "a number, or a table with keys y and value")
                return None
            ys = self.number_list(key + ".y", v.get("y"), Num("m", lo=0.0), increasing=True)
            vals = self.number_list(key + ".value", v.get("value"), f)
            if ys is None or vals is None:
                return None
            if len(ys) != len(vals):
                self.add(key, v, "y and value must have the same number of entries")
                return None
            if length is not None and (ys[0] > 1e-12 or abs(ys[-1] - length) > 1e-9):
                self.add(key + ".y", ys, f"must run from 0 to the sleeper length {length} m")
                return None
            return Profile(np.array(ys), np.array(vals))
        x = self.number(key, v, f)
        return None if x is None else Profile.const(x, length)


def _describe(f):
    if not isinstance(f, Num):
        return ""
    parts = []
    if f.lo is not None:
        parts.append(f"{'>' if f.lo_open else '>='} {f.lo:g}")
    if f.hi is not None:
        parts.append(f"<= {f.hi:g}")
    s = ("a whole number" if f.integer else "a number") + (" " + " and ".join(parts) if parts else "")
    return s + (f" {f.unit}" if f.unit else "")


POS = dict(lo=0.0, lo_open=True)

RAIL = {
    "name": Text(), "description": Text(required=False),
    "youngs_modulus": Num("Pa", **POS, plausible=(1e9, 1e12), hint="steel is 210e9 Pa"),
    "shear_modulus": Num("Pa", **POS, required=False),
    "area": Num("m^2", **POS, plausible=(1e-4, 1e-1)),
    "second_moment": Num("m^4", **POS, plausible=(1e-7, 1e-3), hint="60E1 is 3038.3e-8 m^4"),
    "mass_per_length": Num("kg/m", **POS, plausible=(5.0, 500.0)),
}
PAD = {
    "name": Text(), "description": Text(required=False),
    "stiffness": Num("N/m", **POS, plausible=(1e6, 1e11), hint="200 kN/mm is 200e6 N/m"),
    "damping": Num("N s/m", lo=0.0, plausible=(0.0, 1e7)),
}
BALLAST = {
    "name": Text(), "description": Text(required=False),
    "bed_modulus": Num("N/m^3", **POS, plausible=(1e6, 1e11), hint="0.1 N/mm^3 is 0.1e9 N/m^3"),
    "damping_per_area": Num("N s/m^3", lo=0.0, plausible=(0.0, 1e8)),
}
SLEEPER = {
    "name": Text(), "description": Text(required=False),
    "length": Num("m", **POS, plausible=(0.5, 10.0)),
    "rail_seats": Any_(required=True),
    "rail_seat_width": Num("m", **POS, plausible=(0.01, 1.0)),
    "youngs_modulus": Any_(required=True),
    "density": Num("kg/m^3", **POS, plausible=(100.0, 20000.0)),
    "section": Any_(required=True),
    "bed_modulus_scale": Any_(), "gap": Any_(), "damping_per_area": Any_(),
}
SECTION = {"y": Any_(required=True), "width_bottom": Any_(required=True),
           "width_top": Any_(required=True), "height": Any_(required=True)}
VEHICLE = {
    "name": Text(), "description": Text(required=False),
    "axle_offsets": Any_(required=True), "wheel_loads": Any_(required=True),
    "speed": Num("m/s", **POS, hi=200.0),
}
SCENARIO = {"name": Text(), "description": Text(required=False), "track": Any_(required=True),
            "vehicle": Any_(required=True), "run": Any_(required=True), "rail": Any_(required=True),
            "sleepers": Any_(required=True)}
TRACK = {
    "rail": Text(), "pad": Text(), "ballast": Text(), "sleeper_type": Text(),
    "n_sleepers": Num("", lo=1, integer=True, hi=100000),
    "sleeper_spacing": Num("m", **POS, plausible=(0.2, 5.0)),
    "first_sleeper": Num("m", lo=0.0),
    "rail_length": Num("m", **POS),
    "overrides": Any_(default=[]),
}
OVERRIDE = {"sleeper": Num("", lo=0, integer=True), "gap": Num("m", lo=0.0, required=False, hi=0.1),
            "support_scale": Num("", **POS, required=False), "pad_scale": Num("", **POS, required=False)}
SC_VEHICLE = {"name": Text(), "speed": Num("m/s", **POS, hi=200.0, required=False),
              "start_position": Num("m", required=True)}
RUN = {"duration": Num("s", **POS), "time_step": Num("s", **POS, hi=0.01),
       "output_rate": Num("Hz", **POS)}
RAIL_SOLVER = {"methods": Any_(required=True),
               "foundation": Choice(("continuous", "discrete")),
               "distribution": Choice(("sleeper_width", "tributary"), required=False, default="sleeper_width"),
               "element_length": Num("m", **POS),
               "feeds_sleepers": Choice(("static", "dynamic"), required=False, default=None)}
SLEEPER_SOLVER = {"watched": Any_(required=True), "types": Any_(required=True),
                  "methods": Any_(required=True), "element_length": Num("m", **POS),
                  "load_model": Choice(("distributed", "point"), required=False, default="distributed"),
                  "tensionless": Flag()}
METHODS = ("static", "dynamic")


# ------------------------------------------------------------------------------------ results
@dataclass
class RailCfg:
    name: str
    EI: float
    mass_per_length: float
    raw: dict


@dataclass
class VehicleCfg:
    name: str
    axle_offsets: np.ndarray
    wheel_loads: np.ndarray
    speed: float
    start_position: float

    def wheel_positions(self, t):
        """Positions (m) of every wheel at time(s) t (s): shape (..., n_axles)."""
        return self.start_position + self.speed * np.asarray(t, float)[..., None] - self.axle_offsets


@dataclass
class Scenario:
    name: str
    file: str
    raw: dict
    rail: RailCfg
    pad: dict
    ballast: dict
    sleeper_types: dict        # name -> SleeperSpec (all types the scenario uses)
    vehicle: VehicleCfg
    track: dict
    run: dict
    rail_solver: dict
    sleeper_solver: dict

    @property
    def output_every(self):
        """Internal time steps per output step."""
        return int(round(1.0 / (self.run["output_rate"] * self.run["time_step"])))

    @property
    def output_dt(self):
        return self.output_every * self.run["time_step"]

    @property
    def n_output(self):
        """Number of output steps after t = 0."""
        return int(math.floor(self.run["duration"] / self.output_dt + 1e-9))

    @property
    def sleeper_positions(self):
        t = self.track
        return t["first_sleeper"] + t["sleeper_spacing"] * np.arange(t["n_sleepers"])


# ------------------------------------------------------------------------------------ loading
def read_yaml(path: Path, problems: list):
    try:
        with open(path) as fh:
            data = yaml.safe_load(fh)
    except FileNotFoundError:
        problems.append(Problem(str(path), "<file>", str(path), "file not found"))
        return None
    except yaml.YAMLError as e:
        problems.append(Problem(str(path), "<file>", str(path), f"not valid YAML: {e}"))
        return None
    if not isinstance(data, dict):
        problems.append(Problem(str(path), "<top>", data, "expected a mapping of keys to values"))
        return None
    return data


def resolve(kind, name, root: Path):
    """Path of a named config of ``kind`` (a name like ``standard`` or a path to a .yaml)."""
    p = Path(name)
    if p.suffix in (".yaml", ".yml") and p.exists():
        return p
    for r in (root, builtin_config_root()):
        q = r / kind / f"{name}.yaml"
        if q.exists():
            return q
    return root / kind / f"{name}.yaml"


def available(kind, root: Path):
    names = set()
    for r in (root, builtin_config_root()):
        names |= {p.stem for p in (r / kind).glob("*.yaml")}
    return sorted(names)


def apply_overrides(data: dict, sets, file):
    """Apply ``key.sub=value`` overrides (values parsed as YAML) to a scenario mapping."""
    problems = []
    for s in sets or ():
        if "=" not in s:
            problems.append(Problem(file, "--set", s, "expected KEY=VALUE, e.g. vehicle.speed=40"))
            continue
        key, val = s.split("=", 1)
        try:
            value = yaml.safe_load(val)
        except yaml.YAMLError:
            value = val
        node = data
        parts = key.strip().split(".")
        for p in parts[:-1]:
            if not isinstance(node.get(p), dict):
                node[p] = {}
            node = node[p]
        node[parts[-1]] = value
    return problems


def load_scenario(path, sets=(), root=None) -> Scenario:
    """Load and validate a scenario file and everything it names. Raises ConfigError."""
    path = Path(path)
    if not path.exists() and path.suffix not in (".yaml", ".yml"):
        path = resolve("scenarios", str(path), builtin_config_root())
    root = Path(root) if root else (path.resolve().parent.parent if path.parent.name == "scenarios"
                                    else builtin_config_root())
    problems: list[Problem] = []
    data = read_yaml(path, problems)
    if data is None:
        raise ConfigError(problems)
    problems += apply_overrides(data, sets, str(path))
    ck = Checker(path)
    top = ck.fields(data, SCENARIO)
    track = ck.fields(top["track"], TRACK, "track.") if top["track"] is not None else None
    veh = ck.fields(top["vehicle"], SC_VEHICLE, "vehicle.") if top["vehicle"] is not None else None
    run = ck.fields(top["run"], RUN, "run.") if top["run"] is not None else None
    rs = ck.fields(top["rail"], RAIL_SOLVER, "rail.") if top["rail"] is not None else None
    ss = ck.fields(top["sleepers"], SLEEPER_SOLVER, "sleepers.") if top["sleepers"] is not None else None
    problems += ck.problems
    ck.problems = []

    def sub(kind, name, schema, key):
        if not name:
            return None, None
        p = resolve(kind, name, root)
        if not p.exists():
            problems.append(Problem(str(path), key, name,
                                    f"no such {kind[:-1]}; available: {', '.join(available(kind, root))}"))
            return None, None
        d = read_yaml(p, problems)
        if d is None:
            return None, p
        c = Checker(p)
        out = c.fields(d, schema)
        problems.extend(c.problems)
        return out, p

    rail = pad = ballast = vehicle = None
    types = {}
    if track:
        r, _ = sub("rails", track["rail"], RAIL, "track.rail")
        if r and r["youngs_modulus"] and r["second_moment"] and r["mass_per_length"]:
            rail = RailCfg(r["name"], r["youngs_modulus"] * r["second_moment"], r["mass_per_length"], r)
        pad, _ = sub("pads", track["pad"], PAD, "track.pad")
        ballast, _ = sub("ballast", track["ballast"], BALLAST, "track.ballast")
    type_names = []
    if track and track["sleeper_type"]:
        type_names.append(track["sleeper_type"])
    if ss and ss["types"] is not None:
        if not isinstance(ss["types"], list) or not ss["types"] or not all(isinstance(t, str) for t in ss["types"]):
            problems.append(Problem(str(path), "sleepers.types", ss["types"], "a non-empty list of sleeper type names"))
        else:
            type_names += [t for t in ss["types"] if t not in type_names]
    for tn in type_names:
        d, p = sub("sleepers", tn, SLEEPER, "sleepers.types" if tn != (track or {}).get("sleeper_type") else "track.sleeper_type")
        if d is not None:
            spec = _sleeper_spec(d, p, ballast, problems)
            if spec is not None:
                types[tn] = spec
    if veh:
        v, vp = sub("vehicles", veh["name"], VEHICLE, "vehicle.name")
        if v:
            vehicle = _vehicle(v, vp, veh, problems)
    # cross-field checks of the scenario itself
    F = str(path)
    if track and None not in (track["n_sleepers"], track["sleeper_spacing"], track["first_sleeper"], track["rail_length"]):
        last = track["first_sleeper"] + track["sleeper_spacing"] * (track["n_sleepers"] - 1)
        if last > track["rail_length"] + 1e-9:
            problems.append(Problem(F, "track.rail_length", track["rail_length"],
                                    f">= the last sleeper position {last:g} m (first_sleeper + spacing*(n_sleepers-1))"))
        track["overrides"] = _overrides(track["overrides"], track["n_sleepers"], F, problems)
    if run and None not in run.values():
        ratio = 1.0 / (run["output_rate"] * run["time_step"])
        if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6 * ratio:
            problems.append(Problem(F, "run.output_rate", run["output_rate"],
                                    f"1/output_rate must be a whole multiple (>= 1) of run.time_step = {run['time_step']:g} s "
                                    f"(e.g. {1.0 / (run['time_step'] * max(1, round(ratio))):g} Hz)"))
        elif run["duration"] < 1.0 / run["output_rate"] - 1e-12:
            problems.append(Problem(F, "run.duration", run["duration"], f">= one output interval {1 / run['output_rate']:g} s"))
    for sect, cfg in (("rail", rs), ("sleepers", ss)):
        if cfg is None:
            continue
        m = cfg["methods"]
        if not isinstance(m, list) or not m or any(x not in METHODS for x in m) or len(set(m)) != len(m):
            problems.append(Problem(F, f"{sect}.methods", m, "a non-empty list of distinct methods from: static, dynamic"))
            cfg["methods"] = None
    if rs:
        if rs["methods"] and rs["feeds_sleepers"] is None:
            rs["feeds_sleepers"] = "dynamic" if "dynamic" in rs["methods"] else rs["methods"][0]
        elif rs["methods"] and rs["feeds_sleepers"] not in rs["methods"]:
            problems.append(Problem(F, "rail.feeds_sleepers", rs["feeds_sleepers"], f"one of rail.methods {rs['methods']}"))
        if track and rs["element_length"] and track["sleeper_spacing"] and rs["element_length"] > track["sleeper_spacing"]:
            problems.append(Problem(F, "rail.element_length", rs["element_length"],
                                    f"> 0 and <= track.sleeper_spacing = {track['sleeper_spacing']:g} m"))
    if ss:
        w = ss["watched"]
        n = track["n_sleepers"] if track and track["n_sleepers"] else None
        if not isinstance(w, list) or not all(isinstance(i, int) and not isinstance(i, bool) for i in w) or len(set(w)) != len(w):
            problems.append(Problem(F, "sleepers.watched", w, "a list of distinct sleeper ids (whole numbers, may be empty)"))
            ss["watched"] = None
        elif n is not None and any(i < 0 or i >= n for i in w):
            problems.append(Problem(F, "sleepers.watched", w, f"sleeper ids from 0 to {n - 1} (track.n_sleepers = {n})"))
            ss["watched"] = None
        if ss["element_length"] and types:
            shortest = min(t.length for t in types.values())
            if ss["element_length"] > shortest / 10:
                problems.append(Problem(F, "sleepers.element_length", ss["element_length"],
                                        f"> 0 and <= 1/10 of the sleeper length ({shortest / 10:g} m)"))
    if vehicle and track and run and None not in (track["rail_length"], run["duration"]):
        y0 = vehicle.wheel_positions(0.0)
        y1 = vehicle.wheel_positions(run["duration"])
        if y0.min() < 0 or y1.max() > track["rail_length"]:
            problems.append(Problem(F, "vehicle.start_position", vehicle.start_position,
                                    f"every axle must stay on the rail [0, {track['rail_length']:g}] m during the run: "
                                    f"axles span {y0.min():.3f}..{y1.max():.3f} m; allowed start_position "
                                    f"{vehicle.axle_offsets.max():g}..{track['rail_length'] - vehicle.speed * run['duration']:g} m"))
    if problems:
        raise ConfigError(problems)
    return Scenario(name=top["name"], file=str(path), raw=data, rail=rail, pad=pad, ballast=ballast,
                    sleeper_types=types, vehicle=vehicle, track=track, run=run, rail_solver=rs,
                    sleeper_solver=ss)


def _overrides(ov, n, F, problems):
    if ov is None:
        return []
    if not isinstance(ov, list):
        problems.append(Problem(F, "track.overrides", ov, "a list of {sleeper: id, gap: m, support_scale: x, pad_scale: x}"))
        return []
    out = []
    for i, o in enumerate(ov):
        c = Checker(F)
        d = c.fields(o, OVERRIDE, f"track.overrides[{i}].")
        problems.extend(c.problems)
        if d is None or d["sleeper"] is None:
            continue
        if d["sleeper"] >= n:
            problems.append(Problem(F, f"track.overrides[{i}].sleeper", d["sleeper"], f"a sleeper id from 0 to {n - 1}"))
            continue
        out.append(d)
    return out


def _vehicle(v, vp, veh, problems):
    c = Checker(vp)
    offs = c.number_list("axle_offsets", v["axle_offsets"], Num("m", lo=0.0), increasing=True)
    loads = c.number_list("wheel_loads", v["wheel_loads"], Num("N", **POS, plausible=(1e3, 1e6), hint="22.5 t axle is 110.4e3 N per wheel"))
    if offs and offs[0] != 0.0:
        c.add("axle_offsets[0]", offs[0], "0 (offsets are measured from the leading axle)")
        offs = None
    if offs and loads and len(offs) != len(loads):
        c.add("wheel_loads", v["wheel_loads"], f"one wheel load per axle ({len(offs)} values)")
        loads = None
    problems.extend(c.problems)
    speed = veh["speed"] if veh["speed"] is not None else v["speed"]
    if offs is None or loads is None or speed is None or veh["start_position"] is None:
        return None
    return VehicleCfg(v["name"], np.array(offs), np.array(loads), float(speed), float(veh["start_position"]))


def _sleeper_spec(d, p, ballast, problems):
    c = Checker(p)
    L = d["length"]
    seats = c.number_list("rail_seats", d["rail_seats"], Num("m", lo=0.0), length=2, increasing=True)
    if L and seats and (seats[0] <= 0 or seats[1] >= L):
        c.add("length", L, f"longer than its rail seats: rail seats at {seats} m need 0 < y < length")
        seats = None
    if L and seats and d["rail_seat_width"] and (seats[0] - d["rail_seat_width"] / 2 < 0 or seats[1] + d["rail_seat_width"] / 2 > L):
        c.add("rail_seat_width", d["rail_seat_width"], "rail seats ± half their width must lie on the sleeper")
    E = c.profile("youngs_modulus", d["youngs_modulus"], Num("Pa", **POS, plausible=(1e8, 1e12), hint="concrete is ~38e9 Pa"), L) if L else None
    sec = None
    if d["section"] is not None and L:
        s = c.fields(d["section"], SECTION, "section.")
        if s:
            ys = c.number_list("section.y", s["y"], Num("m", lo=0.0), increasing=True)
            cols = {k: c.number_list(f"section.{k}", s[k], Num("m", **POS, plausible=(0.01, 3.0)))
                    for k in ("width_bottom", "width_top", "height")}
            if ys and all(v is not None for v in cols.values()):
                if ys[0] != 0.0 or abs(ys[-1] - L) > 1e-9:
                    c.add("section.y", ys, f"stations must run from 0 to the sleeper length {L} m")
                elif any(len(v) != len(ys) for v in cols.values()):
                    c.add("section", {k: len(v) for k, v in cols.items()}, f"every column needs {len(ys)} values (one per y station)")
                else:
                    sec = {k: Profile(np.array(ys), np.array(v)) for k, v in cols.items()}
    scale = c.profile("bed_modulus_scale", d["bed_modulus_scale"], Num("", lo=0.0), L) if d["bed_modulus_scale"] is not None and L else None
    gap = c.profile("gap", d["gap"], Num("m", lo=0.0, hi=0.1), L) if d["gap"] is not None and L else None
    damp = c.profile("damping_per_area", d["damping_per_area"], Num("N s/m^3", lo=0.0), L) if d["damping_per_area"] is not None and L else None
    problems.extend(c.problems)
    if None in (L, seats, E, sec, d["density"], d["rail_seat_width"]) or ballast is None or ballast.get("bed_modulus") is None:
        return None
    C = Profile.const(ballast["bed_modulus"], L)
    if scale is not None:
        C = Profile(scale.y, scale.value * ballast["bed_modulus"])
    if damp is None:
        damp = Profile.const(ballast["damping_per_area"] or 0.0, L)
    return SleeperSpec(name=d["name"], length=L, rail_seats=tuple(seats), rail_seat_width=d["rail_seat_width"],
                       E=E, width_bottom=sec["width_bottom"], width_top=sec["width_top"], height=sec["height"],
                       density=d["density"], bed_modulus=C, bed_damping=damp, gap=gap,
                       keypoints=tuple(np.unique(np.concatenate([E.y, C.y, damp.y] + ([gap.y] if gap is not None else [])))))
