"""The one pyplot loader (off-screen Agg backend) and figure saver of the CLI."""
from __future__ import annotations

from pathlib import Path


def pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save(fig, path, dpi: int = 110, tight: bool = True, announce: bool = False) -> Path:
    """Write ``fig`` to ``path`` (parent folders created), close it; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if tight:
        fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    pyplot().close(fig)
    if announce:
        print(f"wrote {path}")
    return path
