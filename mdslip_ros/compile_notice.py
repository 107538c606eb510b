"""A one-line notice, with progress, while the stride kernels compile on a first run.

The compiled engine (numba, ``cache=True``) compiles its kernels on first use and keeps
them in ``numba.config.CACHE_DIR`` (``mdslip_core/engine/__pycache__/numba-<hash>``); a
fresh checkout (or an edited engine: a new hash) starts with an empty folder and spends
about a minute compiling, which used to look like a hang.  :func:`notice` starts a daemon
thread when that folder holds no kernel yet: it prints one line and keeps it up to date
(kernels compiled so far, seconds) until no new kernel came for ``quiet`` seconds, then
ends it with the total.  On a terminal the line is rewritten in place; elsewhere (a log)
a line every ``log_every`` seconds and the total.
"""
from __future__ import annotations

import sys
import threading
import time
from pathlib import Path


def compiled_kernels() -> tuple[Path, int]:
    """(the engine's numba cache folder, the kernels in it: index files)."""
    import numba

    import mdslip_core.engine  # noqa: F401  (sets the keyed cache folder)
    folder = Path(numba.config.CACHE_DIR)
    return folder, sum(1 for _ in folder.rglob("*.nbi")) if folder.exists() else 0


def notice(prog: str, stream=None, quiet: float = 5.0, log_every: float = 15.0,
           poll: float = 0.5):
    """Start the progress line if no kernel is cached yet; returns the thread (or None)."""
    stream = stream or sys.stderr
    folder, n = compiled_kernels()
    if n:
        return None
    tty = getattr(stream, "isatty", lambda: False)()
    head = f"{prog}: first run: compiling the stride kernels (about a minute; cached in " \
           f"{folder} for later runs)"

    def show(text: str, end: bool = False):
        if tty:
            stream.write(f"\r{head}: {text}" + ("\n" if end else ""))
        else:
            stream.write(f"{head}: {text}\n")
        stream.flush()

    def watch():
        t0 = last_change = last_log = time.monotonic()
        count = 0
        show("0 kernels")
        while True:
            time.sleep(poll)
            now, new = time.monotonic(), compiled_kernels()[1]
            if new != count:
                count, last_change = new, now
            if count and now - last_change > quiet:
                show(f"{count} kernels compiled in {last_change - t0:.0f} s", end=True)
                return
            if tty or now - last_log >= log_every:
                last_log = now
                show(f"{count} kernels, {now - t0:.0f} s")

    thread = threading.Thread(target=watch, name="compile_notice", daemon=True)
    thread.start()
    return thread
