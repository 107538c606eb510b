"""The end of a plant node's run, shared by ``simulator`` and ``mujoco_driver``."""
from __future__ import annotations

from .diagnostics import OK


class PlantRun:
    """Mixin of a plant node that has ``cfg``, ``diag``, ``apexes``, ``falls``, ``done``,
    ``awaiting``, the ``finished`` future and ``reset()``."""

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
