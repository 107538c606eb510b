"""Progress bars for long CLI work (tqdm): the bar factory the core's long loops accept."""
from __future__ import annotations

import sys


def bar(total: int, initial: int = 0, desc: str = "", enabled: bool | None = None):
    """A tqdm bar (shown on a terminal, or when ``enabled``), with ``update`` and ``close``."""
    from tqdm.auto import tqdm
    disable = (not sys.stderr.isatty()) if enabled is None else not enabled
    return tqdm(total=total, initial=initial, desc=desc, disable=disable)


def factory(enabled: bool | None = None):
    """``bar`` with ``enabled`` bound, for the core's ``progress=`` arguments."""
    return lambda total, initial=0, desc="": bar(total, initial, desc, enabled)
