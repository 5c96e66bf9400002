"""The ensemble file: parsing and checks (reference: docs/ensembles.md).

An ensemble file is TOML::

    base = "case:colima"            # or a run config, relative to this file
    name = "colima_ensemble"        # default: the file's stem

    [sampling]
    method = "latin_hypercube"      # sobol | grid | one_at_a_time
    n = 30
    seed = 1                        # default: one derived from base, sampling, parameters

    [parameters."material.basal_friction_angle"]
    distribution = "uniform"
    low = "8 deg"
    high = "14 deg"

    [overrides]                     # fixed values for every run (as geoflow run --set)
    "run.end_time" = "5 min"

    [thresholds]                    # exceedance maps, per peak field
    maximum_depth = ["0.1 m", "0.5 m", "1 m"]

    [runs]
    retries = 1                     # a failing run is tried this many more times
    outputs = "peak"                # or "full" (snapshots.nc and map.png too)

    [observed]                      # calibration (optional)
    dem_of_difference = "dod.asc"   # or footprint = "mask.tif"
    threshold = "0.5 m"             # observed impact: |DoD| >= threshold
    field = "maximum_depth"         # the runs' footprint: field > field_threshold
    field_threshold = "0.1 m"

    [refine]
    rounds = 2                      # narrowed rounds around the best run
    n = 8
    fraction = 0.5

Every parameter is a numeric key of the run config (docs/cli.md), including
``release.volume_scale``; values take the config's units syntax. Every problem is a
:class:`~landlab_geoflow.config.ConfigError` naming the file and the key, raised before
anything runs: the sampled configs themselves are loaded and checked here too.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import ConfigError, RunConfig, load_config
from ..parameters import KIND_DIMENSION, SCHEMA, parse_quantity
from .sampling import DESIGNS, DISTRIBUTIONS, Distribution, design

__all__ = ["DEFAULT_THRESHOLDS", "EnsembleSpec", "Observed", "Parameter", "load_ensemble"]

#: peak field -> (dimension, default thresholds); the runs' GeoTIFF is ``FIELD.tif``
DEFAULT_THRESHOLDS = {
    "maximum_depth": ("length", ["0.1 m", "0.5 m", "1 m"]),
    "maximum_impact_pressure": ("pressure", ["1 kPa", "10 kPa", "30 kPa", "100 kPa"]),
    "maximum_speed": ("velocity", ["1 m/s", "5 m/s"]),
}
#: how thresholds are written in file names, per dimension: (unit, factor from SI)
_LABEL_UNITS = {"length": ("m", 1.0), "pressure": ("kPa", 1e-3), "velocity": ("mps", 1.0)}
_NOT_NUMERIC = {"bool", "str", "strings", "path", "bounds", "times"}
_SECTIONS = {"base", "name", "description", "sampling", "parameters", "overrides",
             "thresholds", "runs", "observed", "refine"}  # fmt: skip


def threshold_label(field_name: str, value: float) -> str:
    """File stem of an exceedance map, e.g. ``maximum_impact_pressure_gt_30kPa``.

    Examples
    --------
    >>> threshold_label("maximum_impact_pressure", 30000.0), threshold_label("maximum_depth", 0.1)
    ('maximum_impact_pressure_gt_30kPa', 'maximum_depth_gt_0.1m')
    """
    unit, f = _LABEL_UNITS[DEFAULT_THRESHOLDS[field_name][0]]
    return f"{field_name}_gt_{value * f:.10g}{unit}"


@dataclass(frozen=True)
class Parameter:
    """A sampled config key and its distribution (SI units)."""

    key: str
    dist: Distribution
    integer: bool = False


@dataclass(frozen=True)
class Observed:
    """The mapped event of a calibration."""

    path: Path
    kind: str  # "footprint" (impact where > 0) or "dem_of_difference" (|dz| >= threshold)
    threshold: float
    field: str
    field_threshold: float


@dataclass
class EnsembleSpec:
    """A checked ensemble file (module docstring); values in SI units."""

    path: Path
    name: str
    base: str
    base_config: Path
    builtin: bool
    method: str
    n: int
    seed: int | None
    parameters: list[Parameter]
    overrides: dict
    thresholds: dict  # field -> sorted list of SI values
    retries: int = 1
    outputs: str = "peak"
    observed: Observed | None = None
    refine_rounds: int = 0
    refine_n: int = 8
    refine_fraction: float = 0.5
    description: str = ""

    def error(self, where: str, why: str) -> ConfigError:
        return ConfigError(f"{self.path}: {where}: {why}")

    def member_overrides(self, values: dict) -> dict:
        """The ``--set`` overrides of one member: ``[overrides]``, ``values``, GeoTIFFs on
        and, for peak outputs, no snapshots or map."""
        over = dict(self.overrides)
        over.update(values)
        over["output.geotiffs"] = True  # the maps are made of the members' GeoTIFFs
        if self.outputs == "peak":
            over.update({"output.netcdf": False, "output.map": False})
        return over

    def load_member(self, values: dict) -> RunConfig:
        """The run config of one member: the base with :meth:`member_overrides`."""
        return load_config(self.base_config, builtin=self.builtin,
                           overrides=self.member_overrides(values))  # fmt: skip

    def samples(self, round_: int = 0, centre: dict | None = None) -> list[dict]:
        """The parameter values of every member of a round (``key -> SI value``).

        Round 0 is the design of ``[sampling]``; a refinement round ``r >= 1`` is a Latin
        hypercube of ``refine.n`` points (seed ``seed + r``) in distributions narrowed
        to ``refine.fraction^r`` of their ranges around ``centre`` (the best run).
        """
        params = self.parameters
        if round_ == 0:
            choices = {j: len(p.dist.values) for j, p in enumerate(params)
                       if p.dist.kind == "choice"}  # fmt: skip
            u = design(self.method, self.n, len(params), self.seed, choices)
            dists = [p.dist for p in params]
        else:
            seed = None if self.seed is None else self.seed + round_
            u = design("latin_hypercube", self.refine_n, len(params), seed)
            frac = self.refine_fraction**round_
            dists = [p.dist.narrowed(centre[p.key], frac) for p in params]
        cols = [d.ppf(u[:, j]) for j, d in enumerate(dists)]
        out = []
        for i in range(u.shape[0]):
            row = {}
            for p, col in zip(params, cols, strict=True):
                v = float(col[i])
                row[p.key] = int(round(v)) if p.integer else v
            out.append(row)
        return out

    def to_dict(self) -> dict:
        """The resolved ensemble (SI units), as ``ensemble.json`` records it."""
        obs = None
        if self.observed is not None:
            o = self.observed
            obs = {o.kind: str(o.path), "threshold": o.threshold, "field": o.field,
                   "field_threshold": o.field_threshold}  # fmt: skip
        return {
            "name": self.name,
            "description": self.description,
            "source": str(self.path),
            "base": self.base,
            "base_config": str(self.base_config),
            "sampling": {"method": self.method, "n": self.n, "seed": self.seed},
            "parameters": {p.key: p.dist.to_dict() for p in self.parameters},
            "overrides": self.overrides,
            "thresholds": self.thresholds,
            "runs": {"retries": self.retries, "outputs": self.outputs},
            "observed": obs,
            "refine": {
                "rounds": self.refine_rounds,
                "n": self.refine_n,
                "fraction": self.refine_fraction,
            },  # fmt: skip
        }

    def fingerprint(self) -> str:
        """A hash of everything that decides the members (not retries or refinement)."""
        d = self.to_dict()
        keep = {k: d[k] for k in ("base", "sampling", "parameters", "overrides")}
        keep["outputs"] = self.outputs
        return hashlib.sha256(json.dumps(keep, sort_keys=True).encode()).hexdigest()[:16]


def _table(spec_path, raw, name) -> dict:
    v = raw.get(name, {})
    if not isinstance(v, dict):
        raise ConfigError(f"{spec_path}: {name}: expected a [{name}] table")
    return v


def _unknown(spec_path, where, table, known):
    import difflib

    for k in table:
        if k not in known:
            close = difflib.get_close_matches(k, list(known), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ConfigError(f"{spec_path}: {where}{k}: unknown key{hint}")


def _int(spec_path, where, v, lo):
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise ConfigError(f"{spec_path}: {where}: expected an integer >= {lo}, got {v!r}")
    return v


def _quantity(spec_path, where, v, dim):
    try:
        x = parse_quantity(v, dim)
    except ValueError as e:
        raise ConfigError(f"{spec_path}: {where}: {e}") from None
    if not math.isfinite(x):
        raise ConfigError(f"{spec_path}: {where}: must be finite, got {v!r}")
    return x


def _parameter(spec_path, key, body) -> Parameter:
    where = f'parameters."{key}"'
    sec, _, name = key.rpartition(".")
    if sec not in SCHEMA or not sec or name not in SCHEMA[sec]:
        hint = ""
        if key in SCHEMA and isinstance(body, dict) and "distribution" not in body:
            hint = ' (quote the dotted key: [parameters."section.key"])'
        raise ConfigError(f"{spec_path}: {where}: not a key of the run config (docs/cli.md)"
                          f"{hint}")  # fmt: skip
    k = SCHEMA[sec][name]
    if k.kind in _NOT_NUMERIC:
        raise ConfigError(f"{spec_path}: {where}: a {k.kind} key cannot be sampled (numbers only)")
    if not isinstance(body, dict):
        raise ConfigError(f"{spec_path}: {where}: expected a table with a distribution")
    kind = body.get("distribution")
    if kind not in DISTRIBUTIONS:
        raise ConfigError(f"{spec_path}: {where}.distribution: must be one of "
                          f"{', '.join(map(repr, DISTRIBUTIONS))}, got {kind!r}")  # fmt: skip
    need, optional = DISTRIBUTIONS[kind]
    _unknown(spec_path, f"{where}.", body, {"distribution", *need, *optional})
    for a in need:
        if a not in body:
            raise ConfigError(f"{spec_path}: {where}.{a}: required for a {kind} distribution")
    dim = KIND_DIMENSION.get(k.kind, k.kind)
    if k.kind in ("int", "fraction"):
        dim = "number"
    args = {}
    for a in (*need, *optional):
        if a not in body:
            continue
        if a == "values":
            vals = body[a]
            if not isinstance(vals, list) or not vals:
                raise ConfigError(f"{spec_path}: {where}.values: expected a non-empty list")
            args[a] = tuple(_quantity(spec_path, f"{where}.values[{i}]", v, dim)
                            for i, v in enumerate(vals))  # fmt: skip
        elif a == "sigma":
            args[a] = _quantity(spec_path, f"{where}.sigma", body[a], "number")
        else:
            args[a] = _quantity(spec_path, f"{where}.{a}", body[a], dim)
    low, high = args.get("low"), args.get("high")
    for a, v in [(a, args[a]) for a in ("low", "high") if a in args] + [
        (f"values[{i}]", v) for i, v in enumerate(args.get("values", ()))
    ]:
        bad_lo = k.lo is not None and (v <= k.lo if k.lo_open else v < k.lo)
        bad_hi = k.hi is not None and (v >= k.hi if k.hi_open else v > k.hi)
        if bad_lo or bad_hi:
            lo_s = "-inf" if k.lo is None else f"{k.lo:g}"
            hi_s = "inf" if k.hi is None else f"{k.hi:g}"
            raise ConfigError(f"{spec_path}: {where}.{a}: {v:g} is outside the key's range "
                              f"{'(' if k.lo_open else '['}{lo_s}, {hi_s}"
                              f"{')' if k.hi_open else ']'}")  # fmt: skip
    if low is not None and high is not None and not low < high:
        raise ConfigError(f"{spec_path}: {where}: needs low < high, got {low:g} >= {high:g}")
    for a in ("sd", "sigma", "median"):
        if a in args and not args[a] > 0.0:
            raise ConfigError(f"{spec_path}: {where}.{a}: must be > 0, got {args[a]:g}")
    if kind == "loguniform" and not low > 0.0:
        raise ConfigError(f"{spec_path}: {where}.low: a loguniform needs low > 0, got {low:g}")
    if kind in ("normal", "lognormal"):
        if (
            k.lo is not None
            and (low is None or low < k.lo)
            and not (kind == "lognormal" and k.lo <= 0.0)
        ):
            raise ConfigError(f"{spec_path}: {where}.low: the key is >= {k.lo:g}: truncate the "
                              f"{kind} with low inside the key's range")  # fmt: skip
        if k.hi is not None and (high is None or high > k.hi):
            raise ConfigError(f"{spec_path}: {where}.high: the key is <= {k.hi:g}: truncate the "
                              f"{kind} with high inside the key's range")  # fmt: skip
        mid = args.get("mean", args.get("median"))
        if (low is not None and mid < low) or (high is not None and mid > high):
            raise ConfigError(f"{spec_path}: {where}: the centre {mid:g} lies outside [low, high]")
    dist = Distribution(kind, **args)
    return Parameter(key, dist, integer=k.kind == "int")


def _thresholds(spec_path, raw) -> dict:
    table = _table(spec_path, raw, "thresholds")
    _unknown(spec_path, "thresholds.", table, DEFAULT_THRESHOLDS)
    out = {}
    for fld, (dim, default) in DEFAULT_THRESHOLDS.items():
        vals = table.get(fld, default)
        if not isinstance(vals, list):
            raise ConfigError(f"{spec_path}: thresholds.{fld}: expected a list")
        if not vals:
            raise ConfigError(f"{spec_path}: thresholds.{fld}: give at least one threshold")
        xs = [_quantity(spec_path, f"thresholds.{fld}[{i}]", v, dim) for i, v in enumerate(vals)]
        if any(x < 0.0 for x in xs):
            raise ConfigError(f"{spec_path}: thresholds.{fld}: thresholds must be >= 0")
        out[fld] = sorted(set(xs))
    return out


def _observed(spec_path, raw) -> Observed | None:
    if "observed" not in raw:
        return None
    t = _table(spec_path, raw, "observed")
    _unknown(
        spec_path,
        "observed.",
        t,
        {"footprint", "dem_of_difference", "threshold", "field", "field_threshold"},
    )
    kinds = [k for k in ("footprint", "dem_of_difference") if k in t]
    if len(kinds) != 1:
        raise ConfigError(f"{spec_path}: observed: give one of footprint or dem_of_difference")
    kind = kinds[0]
    p = Path(str(t[kind])).expanduser()
    p = p if p.is_absolute() else spec_path.parent / p
    if not p.is_file():
        raise ConfigError(f"{spec_path}: observed.{kind}: file not found: {p}")
    thr = 0.0
    if kind == "dem_of_difference":
        if "threshold" not in t:
            raise ConfigError(f"{spec_path}: observed.threshold: required with dem_of_difference")
        thr = _quantity(spec_path, "observed.threshold", t["threshold"], "length")
    fld = t.get("field", "maximum_depth")
    if fld not in DEFAULT_THRESHOLDS:
        raise ConfigError(f"{spec_path}: observed.field: must be one of "
                          f"{', '.join(DEFAULT_THRESHOLDS)}, got {fld!r}")  # fmt: skip
    fthr = _quantity(spec_path, "observed.field_threshold", t.get("field_threshold", "0.1 m")
                     if fld == "maximum_depth" else t.get("field_threshold", 0.0),
                     DEFAULT_THRESHOLDS[fld][0])  # fmt: skip
    return Observed(p.resolve(), kind, thr, fld, fthr)


def _flatten(spec_path, table, prefix="") -> dict:
    """``[overrides]`` as ``"section.key" -> value``, whether the keys are quoted
    (``"material.basal_friction_angle" = ...``) or TOML dotted (nested tables)."""
    out = {}
    for k, v in table.items():
        dotted = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(spec_path, v, f"{dotted}."))
        else:
            sec, _, name = dotted.rpartition(".")
            if sec not in SCHEMA or name not in SCHEMA.get(sec, {}):
                raise ConfigError(f"{spec_path}: overrides.{dotted}: not a key of the run config")
            out[dotted] = v
    return out


def _base(spec_path, raw):
    from ..cases.registry import case_config_path

    base = raw.get("base")
    if not isinstance(base, str) or not base.strip():
        raise ConfigError(f"{spec_path}: base: required: 'case:NAME' or a run config path")
    if base.startswith("case:"):
        try:
            return base, case_config_path(base[5:]), True
        except KeyError as e:
            raise ConfigError(f"{spec_path}: base: {e.args[0]}") from None
    p = Path(base).expanduser()
    p = p if p.is_absolute() else spec_path.parent / p
    if not p.is_file():
        raise ConfigError(f"{spec_path}: base: run config not found: {p}")
    return base, p.resolve(), False


def load_ensemble(path) -> EnsembleSpec:
    """Read and check an ensemble file (module docstring).

    Every member's run config of the first round is loaded here, so that a sampled
    value the run config refuses is an error before anything runs.

    Raises
    ------
    ConfigError
    """
    spec_path = Path(path)
    try:
        raw = tomllib.loads(spec_path.read_bytes().decode("utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"{spec_path}: ensemble file not found") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(f"{spec_path}: cannot read ensemble file: {e}") from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{spec_path}: not valid TOML: {e}") from None
    spec_path = spec_path.resolve()
    _unknown(spec_path, "", raw, _SECTIONS)
    base, base_config, builtin = _base(spec_path, raw)
    sampling = _table(spec_path, raw, "sampling")
    _unknown(spec_path, "sampling.", sampling, {"method", "n", "seed"})
    method = sampling.get("method", "latin_hypercube")
    if method not in DESIGNS:
        raise ConfigError(f"{spec_path}: sampling.method: must be one of "
                          f"{', '.join(map(repr, DESIGNS))}, got {method!r}")  # fmt: skip
    if "n" not in sampling:
        raise ConfigError(f"{spec_path}: sampling.n: required (points, or levels for grid)")
    n = _int(spec_path, "sampling.n", sampling["n"], 1)
    if method == "sobol" and 2 ** round(math.log2(n)) != n:
        raise ConfigError(f"{spec_path}: sampling.n: sobol needs a power of 2, got {n}")
    seed = sampling.get("seed")
    if seed is not None:
        seed = _int(spec_path, "sampling.seed", seed, 0)
    else:  # the same file gives the same samples: a seed from what decides them
        text = json.dumps({k: raw.get(k) for k in ("base", "sampling", "parameters")},
                          sort_keys=True, default=str)  # fmt: skip
        seed = int(hashlib.sha256(text.encode()).hexdigest()[:8], 16)
    params_t = _table(spec_path, raw, "parameters")
    if not params_t:
        raise ConfigError(f"{spec_path}: parameters: give at least one sampled parameter")
    params = [_parameter(spec_path, k, v) for k, v in params_t.items()]
    overrides = _flatten(spec_path, _table(spec_path, raw, "overrides"))
    runs = _table(spec_path, raw, "runs")
    _unknown(spec_path, "runs.", runs, {"retries", "outputs"})
    outputs = runs.get("outputs", "peak")
    if outputs not in ("peak", "full"):
        raise ConfigError(f"{spec_path}: runs.outputs: must be 'peak' or 'full', got {outputs!r}")
    refine = _table(spec_path, raw, "refine")
    _unknown(spec_path, "refine.", refine, {"rounds", "n", "fraction"})
    frac = refine.get("fraction", 0.5)
    if isinstance(frac, bool) or not isinstance(frac, int | float) or not 0.0 < frac < 1.0:
        raise ConfigError(f"{spec_path}: refine.fraction: expected a number in (0, 1)")
    name = raw.get("name", spec_path.stem)
    if not isinstance(name, str) or not name.strip() or "/" in name:
        raise ConfigError(f"{spec_path}: name: expected a plain name, got {name!r}")
    spec = EnsembleSpec(
        path=spec_path, name=name, base=base, base_config=base_config, builtin=builtin,
        method=method, n=n, seed=seed, parameters=params, overrides=overrides,
        thresholds=_thresholds(spec_path, raw),
        retries=_int(spec_path, "runs.retries", runs.get("retries", 1), 0), outputs=outputs,
        observed=_observed(spec_path, raw),
        refine_rounds=_int(spec_path, "refine.rounds", refine.get("rounds", 0), 0),
        refine_n=_int(spec_path, "refine.n", refine.get("n", 8), 2), refine_fraction=float(frac),
        description=str(raw.get("description", "")),
    )  # fmt: skip
    if spec.refine_rounds and spec.observed is None:
        raise ConfigError(f"{spec_path}: refine.rounds: refinement needs an [observed] event")
    try:
        spec.load_member({})
    except ConfigError as e:
        raise ConfigError(f"{spec_path}: base {base} with [overrides]: {e}") from None
    for i, values in enumerate(spec.samples(0)):
        try:
            spec.load_member(values)
        except ConfigError as e:
            shown = ", ".join(f"{k} = {v:.6g}" for k, v in values.items())
            raise ConfigError(f"{spec_path}: member {i} ({shown}): {e}") from None
    return spec


def member_key(cfg: RunConfig) -> str:
    """The run key of a member: a hash of its resolved config, input files by content.

    Two members with the same resolved config (and the same input files, wherever they
    lie) share a key, so a finished run is found again by any ensemble that asks for it.
    """
    from ..model_inputs import sha256

    def norm(v):
        if isinstance(v, Path):
            return {"sha256": sha256(v)} if v.is_file() else str(v)
        if isinstance(v, dict):
            return {k: norm(x) for k, x in v.items()}
        if isinstance(v, list | tuple):
            return [norm(x) for x in v]
        if isinstance(v, float | np.floating):
            return repr(float(v))
        return v

    doc = {sec: norm(vals) for sec, vals in cfg.sections.items()}
    doc.pop("", None)
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16]
