"""Parameter distributions and sampling designs of an ensemble (docs/ensembles.md).

A design gives points ``u`` in the unit hypercube (one column per parameter); each
parameter's distribution maps its column to values through the inverse of its
cumulative distribution function, so every design works with every distribution:

* ``latin_hypercube``: ``scipy.stats.qmc.LatinHypercube`` (one point in each of ``n``
  equal-probability strata of every parameter);
* ``sobol``: scrambled ``scipy.stats.qmc.Sobol`` (``n`` a power of 2, its balance
  properties hold only then);
* ``grid``: the full factorial of ``n`` levels per parameter at the mid-probabilities
  ``(i + 1/2) / n`` (``n^d`` points; a ``choice`` takes each of its values once);
* ``one_at_a_time``: every parameter in turn over ``n`` levels with the others at
  their medians (``d n`` points).

Distributions: ``uniform(low, high)``, ``loguniform(low, high)``,
``normal(mean, sd)`` and ``lognormal(median, sigma)`` (``sigma`` of the natural
logarithm), both optionally truncated to ``[low, high]``, and ``choice(values)``
(equal probabilities); values in the config keys' canonical units (degrees for angles).

Examples
--------
>>> d = Distribution("uniform", low=10.0, high=30.0)
>>> [round(v, 6) for v in d.ppf(np.array([0.0, 0.25, 1.0]))]
[10.0, 15.0, 30.0]
>>> u = design("latin_hypercube", 4, 2, seed=1)
>>> u.shape, bool(((u >= 0) & (u < 1)).all())
((4, 2), True)
>>> sorted(np.floor(u[:, 0] * 4).astype(int).tolist())
[0, 1, 2, 3]
>>> design("grid", 2, 2)
array([[0.25, 0.25],
       [0.25, 0.75],
       [0.75, 0.25],
       [0.75, 0.75]])
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["DESIGNS", "DISTRIBUTIONS", "Distribution", "design"]

DESIGNS = ("latin_hypercube", "sobol", "grid", "one_at_a_time")
#: distribution -> (required arguments, optional arguments)
DISTRIBUTIONS = {
    "uniform": (("low", "high"), ()),
    "loguniform": (("low", "high"), ()),
    "normal": (("mean", "sd"), ("low", "high")),
    "lognormal": (("median", "sigma"), ("low", "high")),
    "choice": (("values",), ()),
}


@dataclass(frozen=True)
class Distribution:
    """One parameter's distribution (arguments in the key's canonical unit)."""

    kind: str
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    sd: float | None = None
    median: float | None = None
    sigma: float | None = None
    values: tuple = field(default_factory=tuple)

    def _frozen(self):
        from scipy import stats

        if self.kind == "normal":
            loc, scale = self.mean, self.sd
        else:  # lognormal: a normal in log space
            loc, scale = math.log(self.median), self.sigma
        lo = -np.inf if self.low is None else self._to_z(self.low)
        hi = np.inf if self.high is None else self._to_z(self.high)
        return stats.truncnorm((lo - loc) / scale, (hi - loc) / scale, loc=loc, scale=scale)

    def _to_z(self, v):
        return math.log(v) if self.kind == "lognormal" else v

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """Values at the probabilities ``u`` (in [0, 1])."""
        u = np.asarray(u, dtype=float)
        if self.kind == "uniform":
            return self.low + u * (self.high - self.low)
        if self.kind == "loguniform":
            return np.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        if self.kind == "choice":
            k = len(self.values)
            return np.array([self.values[min(int(x * k), k - 1)] for x in np.ravel(u)])
        z = self._frozen().ppf(np.clip(u, 1e-12, 1.0 - 1e-12))
        return np.exp(z) if self.kind == "lognormal" else z

    @property
    def bounds(self) -> tuple[float, float]:
        """The smallest and largest value it can give (``low`` / ``high`` where given, else
        the probabilities 1e-6 and 1 - 1e-6 of a normal or lognormal)."""
        if self.kind == "choice":
            return float(min(self.values)), float(max(self.values))
        lo, hi = self.ppf(np.array([1e-6, 1.0 - 1e-6]))
        lo = lo if self.low is None else self.low
        hi = hi if self.high is None else self.high
        return float(lo), float(hi)

    def narrowed(self, centre: float, fraction: float) -> Distribution:
        """A uniform (log-uniform for a log-scaled one) distribution of ``fraction`` of
        this one's range around ``centre``, kept inside the range (calibration rounds);
        a ``choice`` is kept as it is."""
        if self.kind == "choice":
            return self
        lo, hi = self.bounds
        log = self.kind in ("loguniform", "lognormal")
        f = math.log if log else float
        a, b, c = f(lo), f(hi), f(centre)
        half = 0.5 * fraction * (b - a)
        new_lo, new_hi = max(a, c - half), min(b, c + half)
        if log:
            new_lo, new_hi = math.exp(new_lo), math.exp(new_hi)
        return Distribution("loguniform" if log else "uniform", low=new_lo, high=new_hi)

    def to_dict(self) -> dict:
        """The distribution's kind and arguments (SI units)."""
        out = {"distribution": self.kind}
        for name in ("low", "high", "mean", "sd", "median", "sigma"):
            v = getattr(self, name)
            if v is not None:
                out[name] = v
        if self.kind == "choice":
            out["values"] = list(self.values)
        return out


def _levels(n: int) -> np.ndarray:
    return (np.arange(n) + 0.5) / n


def design(method: str, n: int, d: int, seed: int | None = None, choices=None) -> np.ndarray:
    """Points in the unit hypercube, shape ``(points, d)``, of a design (module docstring).

    ``choices``: for ``grid``, the number of values of each ``choice`` parameter by column
    (it then takes each value once instead of ``n`` levels).
    """
    from scipy.stats import qmc

    if method == "latin_hypercube":
        return qmc.LatinHypercube(d=d, seed=seed).random(n)
    if method == "sobol":
        m = int(round(math.log2(n)))
        if 2**m != n:
            raise ValueError(f"sobol needs n a power of 2 (got {n}; use {2 ** max(m, 1)})")
        return qmc.Sobol(d=d, scramble=True, seed=seed).random_base2(m)
    if method == "grid":
        axes = [_levels((choices or {}).get(j, n)) for j in range(d)]
        return np.array(list(itertools.product(*axes)), dtype=float).reshape(-1, d)
    if method == "one_at_a_time":
        rows = []
        for j in range(d):
            for u in _levels(n):
                row = np.full(d, 0.5)
                row[j] = u
                rows.append(row)
        return np.array(rows).reshape(-1, d)
    raise ValueError(f"unknown sampling method {method!r} (known: {', '.join(DESIGNS)})")
