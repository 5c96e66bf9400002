"""Ensembles of runs on dask.distributed: hazard maps and calibration (docs/ensembles.md).

* :func:`load_ensemble` reads and checks an ensemble file (:mod:`.spec`);
* :func:`run_ensemble` runs its members on a dask cluster, one run folder each, and
  writes the exceedance-probability maps, the depth statistics, ``ensemble.csv`` and
  ``ensemble.json`` (:mod:`.runner`, :mod:`.member`, :mod:`.aggregate`);
* with an observed event, every run gets a skill score and refinement rounds narrow
  the sampling around the best (:mod:`.skill`).

``geoflow ensemble ENSEMBLE.toml`` is the same from the command line.
"""

from .runner import EnsembleResult, run_ensemble
from .spec import EnsembleSpec, load_ensemble, member_key, threshold_label

__all__ = [
    "EnsembleResult",
    "EnsembleSpec",
    "load_ensemble",
    "member_key",
    "run_ensemble",
    "threshold_label",
]
