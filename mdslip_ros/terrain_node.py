"""``terrain``: publishes the ground profile (latched) and its RViz marker.

``terrain``: ``paper`` (``terrain_number`` 1-7, :func:`mdslip_core.terrain.paper_terrain`,
sizes in leg lengths scaled by ``rest_length``), ``flat`` (``flat_height``) or
``csv`` (``csv_path``, columns y, z in metres).  The profile is sampled every
``profile_spacing`` over ``[profile_start, profile_start + profile_length]`` and
published once as a TRANSIENT_LOCAL nav_msgs/Path; consumers hold the end
heights beyond it.  Managed node: configure builds the terrain and the profile,
activate publishes it (latched), deactivate leaves it latched.
"""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point
from visualization_msgs.msg import Marker, MarkerArray

from mdslip_core.terrain import CsvTerrain, Flat, paper_terrain

from . import conversions as cv
from . import topics
from .diagnostics import OK
from .entry import run
from .managed import ManagedNode
from .params import robot_params
from .specs import TERRAIN as SPECS


class TerrainNode(ManagedNode):
    """Publishes ``TERRAIN_PROFILE`` and ``TERRAIN_MARKERS`` once (latched)."""

    SPECS = SPECS

    def __init__(self, name: str = "terrain", **kwargs):
        self.profile = None
        super().__init__(name, **kwargs)

    def configure(self):
        self.p = robot_params(self.cfg)
        self.terrain = self.make_terrain()  # a bad CSV raises TerrainFileError (ValueError)
        y, z = self.samples()
        self.profile = cv.profile_msg(y, z, cv.from_stamp(self.get_clock().now().to_msg()),
                                      self.p)
        self.n_samples = len(y)
        self.pubs = [self.publisher(topics.TERRAIN_PROFILE), self.publisher(topics.TERRAIN_MARKERS)]

    def activate(self):
        self.pubs[0].publish(self.profile)
        self.pubs[1].publish(self.marker())
        self.diag.report("terrain", OK, f"published {self.terrain!r} ({self.n_samples} samples)")

    def health(self) -> dict:
        return {"samples": len(self.profile.poses)} if self.profile is not None else {}

    def make_terrain(self):
        """The core terrain (dimensionless) of the parameters."""
        kind = self.cfg["terrain"]
        if kind == "paper":
            return paper_terrain(self.cfg["terrain_number"])
        if kind == "flat":
            return Flat(cv.core(self.cfg["flat_height"], "length", self.p))
        src = CsvTerrain.from_file(self.cfg["csv_path"])
        return CsvTerrain(cv.core(src.y, "length", self.p), cv.core(src.z, "length", self.p),
                          source=self.cfg["csv_path"])

    def samples(self):
        """Dimensionless (y, z) samples of the profile (two for flat ground)."""
        y0 = cv.core(self.cfg["profile_start"], "length", self.p)
        y1 = y0 + cv.core(self.cfg["profile_length"], "length", self.p)
        if isinstance(self.terrain, Flat):
            y = np.array([y0, y1])
        else:
            n = int(np.ceil(self.cfg["profile_length"] / self.cfg["profile_spacing"]))
            if n + 1 > cv.PROFILE_MAX_SAMPLES:
                raise ValueError(f"profile_length / profile_spacing gives {n + 1} samples; "
                                 f"the profile holds at most {cv.PROFILE_MAX_SAMPLES}")
            y = np.linspace(y0, y1, n + 1)
        return y, np.asarray(self.terrain.height(y), float)

    def marker(self) -> MarkerArray:
        m = Marker(ns="terrain", id=0, type=Marker.LINE_STRIP, action=Marker.ADD)
        m.header = self.profile.header
        m.pose.orientation.w = 1.0
        m.scale.x = 0.01 * self.cfg["rest_length"]
        m.color.g = m.color.a = 1.0
        m.points = [Point(x=q.pose.position.x, z=q.pose.position.z) for q in self.profile.poses]
        return MarkerArray(markers=[m])


def main(args=None) -> int:
    return run(TerrainNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
