"""One way to build a model: the flow and its process components, in run order.

:func:`build_model` takes a grid (with ``topographic__elevation`` and the
release fields) and :class:`ModelParameters` and builds, in the canonical
order,

1. :class:`~landlab_geoflow.flow.SPHTwoPhaseFlow` (``parameters.flow``);
2. :class:`~landlab_geoflow.dewatering.Dewatering` with the two-layer closure
   ``parameters.closure`` when ``parameters.dewatering`` is true; without it,
   a ``closure`` alone switches the flow to the two-layer closure
   (:meth:`~landlab_geoflow.flow.SPHTwoPhaseFlow.set_closure`) and ``None``
   keeps the previous model;
3. :class:`~landlab_geoflow.pore_consolidation.PoreConsolidation`
   (``parameters.consolidation``, ``None``: off);
4. :class:`~landlab_geoflow.drainage_screen.DrainageScreen`
   (``parameters.screen``, ``None``: off), coupled to the consolidation.

Every case and the config path (:func:`build_components`, used by both
``geoflow run`` and ``geoflow validate``) build through it. A component that
refuses its arguments raises :class:`BuildError`, a :class:`ValueError` with
the component's own message; :func:`build_components` turns it into a
:class:`~landlab_geoflow.config.ConfigError` naming the config key, found from
the ``target`` of :data:`~landlab_geoflow.parameters.SCHEMA`.

Examples
--------
>>> from landlab import RasterModelGrid
>>> g = RasterModelGrid((5, 8), xy_spacing=1.0)
>>> _ = g.add_zeros("topographic__elevation", at="node")
>>> hs = g.add_zeros("debris_flow__release_solid_thickness", at="node")
>>> hw = g.add_zeros("debris_flow__release_water_thickness", at="node")
>>> hs[[9, 10, 11]], hw[[9, 10, 11]] = 0.6, 0.4
>>> params = ModelParameters(
...     flow={"terminal_velocity": 0.1}, closure={"min_porosity": 0.3}, dewatering=True,
...     consolidation={"oedometric_modulus": 1e6},
... )
>>> model = build_model(g, params)
>>> [type(c).__name__ for c in model.processes]
['Dewatering', 'PoreConsolidation']
>>> round(model.flow.solid_volume, 9), round(model.flow.water_volume, 9)
(1.8, 1.2)
>>> list(model.components())
['flow', 'dewatering', 'pore']
>>> build_model(g, ModelParameters(closure={"min_porosity": 0.0}, dewatering=True))
Traceback (most recent call last):
...
landlab_geoflow.model_builder.BuildError: min_porosity must be in (0, 1), got 0.0
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from landlab import FieldError

from .config import RunConfig, one_line
from .parameters import raster_fields, targets

__all__ = [
    "BuildError",
    "Model",
    "ModelParameters",
    "build_components",
    "build_model",
    "config_key",
    "model_parameters",
]

#: Builder part -> (component class name, config key blamed when no argument is named).
PARTS = {
    "flow": ("SPHTwoPhaseFlow", "material"),
    "closure": ("SPHTwoPhaseFlow", "model.closure"),
    "dewatering": ("Dewatering", "model.dewatering"),
    "consolidation": ("PoreConsolidation", "model.consolidation"),
    "screen": ("DrainageScreen", "screen.mask"),
    "entrainment": ("Entrainment", "entrainment.growth_rate"),
}


class BuildError(ValueError):
    """A component refused its arguments; ``str`` is the component's message.

    Attributes
    ----------
    part : str
        The builder part: ``flow``, ``closure``, ``dewatering``, ``consolidation``,
        ``screen`` or ``entrainment``.
    component : str
        The class name of the component that refused.
    """

    def __init__(self, part: str, message: str):
        super().__init__(message)
        self.part = part
        self.component = PARTS[part][0]


@dataclass(frozen=True)
class ModelParameters:
    """The validated arguments of the components of one model.

    Attributes
    ----------
    flow : dict
        Keyword arguments of :class:`~landlab_geoflow.flow.SPHTwoPhaseFlow`
        (omitted ones take the component's defaults).
    closure : dict or None
        ``min_porosity`` and ``upper_layer_saturation`` of the two-layer closure;
        ``None``: the flow's previous model (no porosity floor, alpha = 1).
    dewatering : bool
        Run :class:`~landlab_geoflow.dewatering.Dewatering` with ``closure``.
    consolidation : dict or None
        Keyword arguments of :class:`~landlab_geoflow.pore_consolidation.PoreConsolidation`;
        ``None``: not run.
    screen : dict or None
        Keyword arguments of :class:`~landlab_geoflow.drainage_screen.DrainageScreen`
        (the grid holds ``drainage_screen__mask``); ``None``: not run.
    entrainment : dict or None
        Keyword arguments of :class:`~landlab_geoflow.entrainment.Entrainment`;
        ``None``: not run.
    """

    flow: dict = field(default_factory=dict)
    closure: dict | None = None
    dewatering: bool = False
    consolidation: dict | None = None
    screen: dict | None = None
    entrainment: dict | None = None


@dataclass
class Model:
    """The components :func:`build_model` built; ``None`` where switched off."""

    flow: object
    dewatering: object = None
    pore: object = None
    screen: object = None
    entrainment: object = None

    @property
    def processes(self) -> list:
        """The process components in run order (after the flow, same time step)."""
        order = (self.entrainment, self.dewatering, self.pore, self.screen)
        return [c for c in order if c is not None]

    def components(self) -> dict:
        """``flow``, then ``dewatering``, ``pore``, ``screen`` where built (run order)."""
        out = {"flow": self.flow}
        for name in ("entrainment", "dewatering", "pore", "screen"):
            if getattr(self, name) is not None:
                out[name] = getattr(self, name)
        return out


def _make(part, factory, *args, **kwargs):
    try:
        return factory(*args, **kwargs)
    except (ValueError, FieldError) as e:  # FieldError: a required input field is missing
        raise BuildError(part, one_line(e)) from e


def build_model(grid, parameters: ModelParameters) -> Model:
    """Build the flow and the process components of ``parameters`` on ``grid``.

    Parameters
    ----------
    grid : RasterModelGrid
        With ``topographic__elevation``, the release fields and, for a screen,
        ``drainage_screen__mask``.
    parameters : ModelParameters

    Returns
    -------
    Model

    Raises
    ------
    BuildError
        A component refused its arguments or the grid lacks one of its input
        fields (its message, the part that refused).
    """
    from .dewatering import Dewatering
    from .drainage_screen import DrainageScreen
    from .entrainment import Entrainment
    from .flow import SPHTwoPhaseFlow
    from .pore_consolidation import PoreConsolidation

    p = parameters
    flow = _make("flow", SPHTwoPhaseFlow, grid, **p.flow)
    model = Model(flow)
    if p.entrainment is not None:
        model.entrainment = _make("entrainment", Entrainment, grid, flow=flow, **p.entrainment)
    if p.dewatering:
        model.dewatering = _make("dewatering", Dewatering, grid, flow=flow, **(p.closure or {}))
    elif p.closure is not None:
        _make("closure", flow.set_closure, True, **p.closure)
    if p.consolidation is not None:
        model.pore = _make("consolidation", PoreConsolidation, grid, flow=flow, **p.consolidation)
    if p.screen is not None:
        model.screen = _make("screen", DrainageScreen, grid, flow=flow, pore=model.pore, **p.screen)
    return model


def model_parameters(cfg: RunConfig) -> ModelParameters:
    """The builder's parameters of a loaded config (each key's ``target`` in the schema).

    ``model.closure = "previous"`` gives no closure, ``model.dewatering`` and
    ``model.consolidation`` switch those components, a ``[screen]`` with a
    mask the screen, an ``[entrainment]`` with a growth rate the entrainment.
    """
    args = {
        part: {arg: cfg.get(dotted) for arg, dotted in keys.items()}
        for part, keys in targets().items()
    }
    rasters = raster_fields()
    for part, keys in targets().items():  # a raster was read into its node field
        for arg, dotted in keys.items():
            if isinstance(args[part][arg], Path) and dotted in rasters:
                args[part][arg] = rasters[dotted]
    erode = cfg.get("entrainment.growth_rate") is not None
    return ModelParameters(
        flow=args["flow"],
        closure=args["closure"] if cfg.get("model.closure") == "two_layer" else None,
        dewatering=bool(cfg.get("model.dewatering")),
        consolidation=args["consolidation"] if cfg.get("model.consolidation") else None,
        screen=args["screen"] if cfg.get("screen.mask") is not None else None,
        entrainment=args["entrainment"] if erode else None,
    )


def config_key(part: str, message: str) -> str:
    """The config key a component's refusal is about.

    The argument whose name starts ``message`` (components name the argument
    first), else the part's switch (:data:`PARTS`).

    Examples
    --------
    >>> config_key("consolidation", "scheme must be one of ['ftcs', 'implicit']")
    'numerics.consolidation_scheme'
    >>> config_key("dewatering", "min_porosity must be in (0, 1), got 0.0")
    'material.min_porosity'
    >>> config_key("flow", "SPHTwoPhaseFlow needs square cells (dx == dy)")
    'material'
    """
    keys = targets().get("closure" if part == "dewatering" else part, {})
    for arg in sorted(keys, key=len, reverse=True):
        if message.startswith(arg) and message[len(arg) : len(arg) + 1] in (" ", ":", ""):
            return keys[arg]
    return PARTS[part][1]


def build_components(cfg: RunConfig, grid) -> dict:
    """Build the components of ``cfg`` on ``grid`` (``geoflow run`` and ``validate``).

    Returns
    -------
    dict
        ``flow`` plus, where switched on, ``dewatering``, ``pore``, ``screen``
        (insertion order = run order).

    Raises
    ------
    ConfigError
        ``FILE: KEY: CLASS rejected the parameters: why`` for a component that
        refuses its arguments.
    """
    try:
        model = build_model(grid, model_parameters(cfg))
    except BuildError as e:
        key = config_key(e.part, str(e))
        raise cfg.error(key, f"{e.component} rejected the parameters: {e}") from None
    return model.components()
