"""The end of a plant node's run, shared by ``simulator`` and ``mujoco_driver``."""
from __future__ import annotations

from . import conversions as cv
from . import topics
from .diagnostics import OK


class PlantRun:
    """Mixin of a plant node that has ``cfg``, ``diag``, ``apexes``, ``falls``, ``done``,
    ``awaiting``, the ``finished`` future and ``reset()``."""

    def _plan_stamp(self, msg) -> int | None:
        """The stamp [ns] of an ``apex_planner/plan`` message; None (reported) if invalid."""
        try:
            return cv.from_stamp(msg.header.stamp)
        except ValueError as e:
            self.diag.bad_input(topics.PLAN, e, "plan ignored")
            return None

    def _after_fall(self):
        """A reported fall: reset to the initial apex, or end the run (``reset_on_fall``)."""
        if self.cfg["reset_on_fall"]:
            self.reset()
        else:
            self._finish("stopped after a fall (reset_on_fall is false)")

    def _finish(self, why: str):
        self.done, self.awaiting = True, None
        self.diag.report("finished", OK, f"{why}: {len(self.apexes) - 1} strides, "
                         f"{self.falls} falls", log=True)
        if not self.finished.done():
            self.finished.set_result(True)
