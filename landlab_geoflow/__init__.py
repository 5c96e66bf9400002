"""landlab_geoflow: two-phase, two-layer depth-integrated SPH-FD debris flows for Landlab.

The package implements the model of Moussavi Tayyebi et al. (2022, *Land*
11:1629) as Landlab components: terrain I/O, terrain sampling at particles,
particle sets and grid transfer underneath, the components (listed in
:data:`COMPONENTS`) on top.
"""

from .bed_surface import BedSample, BedSurface
from .dewatering import Dewatering
from .drainage_screen import DrainageScreen
from .entrainment import Entrainment
from .flow import SPHTwoPhaseFlow
from .grid_transfer import (
    particle_depth_at_nodes,
    particle_totals_at_nodes,
    volume_weighted_mean_at_nodes,
)
from .particles import ParticleSet, seed_particles
from .pore_consolidation import PoreConsolidation
from .terrain_io import (
    GeoReference,
    TerrainFormatError,
    node_fields_to_dataset,
    read_dem,
    read_raster_to_field,
    write_esri_ascii,
    write_geotiff,
    write_netcdf,
)

__version__ = "0.1.0"

#: Landlab components shipped by this package (checked by tests/test_contract.py).
COMPONENTS: list[type] = [
    SPHTwoPhaseFlow,
    Dewatering,
    PoreConsolidation,
    DrainageScreen,
    Entrainment,
]

__all__ = [
    "COMPONENTS",
    "BedSample",
    "BedSurface",
    "Dewatering",
    "DrainageScreen",
    "Entrainment",
    "GeoReference",
    "ParticleSet",
    "PoreConsolidation",
    "SPHTwoPhaseFlow",
    "TerrainFormatError",
    "node_fields_to_dataset",
    "particle_depth_at_nodes",
    "particle_totals_at_nodes",
    "read_dem",
    "read_raster_to_field",
    "seed_particles",
    "volume_weighted_mean_at_nodes",
    "write_esri_ascii",
    "write_geotiff",
    "write_netcdf",
]
