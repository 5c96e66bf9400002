"""Built-in run configurations (``geoflow cases``, ``geoflow run --case NAME``).

Each built-in case is a TOML file in ``landlab_geoflow/cases/configs/``; its
relative paths are resolved against the repository root (the bundled ``data/``
folder of a source checkout).

Examples
--------
>>> "popocatepetl" in builtin_cases()
True
>>> case_config_path("popocatpetl")  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
KeyError: "unknown case 'popocatpetl'; did you mean 'popocatepetl'? (known: colima, ...)"
"""

from __future__ import annotations

import difflib
import tomllib
from pathlib import Path

__all__ = ["builtin_cases", "case_config_path", "case_description"]

CONFIG_DIR = Path(__file__).resolve().parent / "configs"


def builtin_cases() -> dict[str, Path]:
    """Name -> config path of every built-in case, sorted by name."""
    return {p.stem: p for p in sorted(CONFIG_DIR.glob("*.toml"))}


def case_config_path(name: str) -> Path:
    """Config file of the built-in case ``name``.

    Raises
    ------
    KeyError
        For an unknown name (the message suggests the closest one).
    """
    cases = builtin_cases()
    if name not in cases:
        close = difflib.get_close_matches(name, list(cases), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise KeyError(f"unknown case {name!r}{hint} (known: {', '.join(cases)})")
    return cases[name]


def case_description(name: str) -> str:
    """The ``description`` line of a built-in case's config."""
    with open(case_config_path(name), "rb") as f:
        text = str(tomllib.load(f).get("description", "")).strip()
    return text.splitlines()[0] if text else ""
