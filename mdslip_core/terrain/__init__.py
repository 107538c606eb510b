"""Ground profiles ``z_g(y)`` [r0]: the interface (``base``), periodic shapes (``shapes``),
the paper's terrains 1-7 (``paper``), CSV and random profiles (``sampled``) and Table 3
statistics and PSDs (``stats``)."""
from mdslip_core.terrain.base import FLAT, Flat, Terrain
from mdslip_core.terrain.paper import PAPER_PERIOD, PAPER_TABLE3, paper_terrain
from mdslip_core.terrain.sampled import CsvTerrain, RandomTerrain, TerrainFileError
from mdslip_core.terrain.shapes import (
    Mounds,
    MultiSine,
    PeriodicTerrain,
    PiecewiseLinear,
    ScaledTerrain,
)
from mdslip_core.terrain.stats import PAPER_SAMPLES, TerrainStats, terrain_psd, terrain_stats

__all__ = ["FLAT", "Flat", "Terrain", "PAPER_PERIOD", "PAPER_TABLE3", "PAPER_SAMPLES",
           "paper_terrain", "CsvTerrain", "RandomTerrain", "TerrainFileError", "Mounds",
           "MultiSine", "PeriodicTerrain", "PiecewiseLinear", "ScaledTerrain", "TerrainStats",
           "terrain_psd", "terrain_stats"]
