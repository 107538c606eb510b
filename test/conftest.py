"""Shared test set-up: plots render off-screen (Agg); the stride engine's kernels are
compiled once, before the first test (``mdslip_core.cli.warmup``; ``MDSLIP_NO_WARMUP=1``
skips it), and the summary names any test that still compiled a kernel itself.  ROS tests
set up their environment in test/ros/conftest.py."""
import os

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

_compiled_in = {}


def _reporter(config):
    return config.pluginmanager.get_plugin("terminalreporter")


def pytest_collection_finish(session):
    if os.environ.get("MDSLIP_NO_WARMUP") == "1" or session.config.option.collectonly \
            or not session.items:
        return
    from mdslip_core.cli.warmup import compile_kernels
    reporter = _reporter(session.config)
    compile_kernels(say=reporter.write_line if reporter else print)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item):
    import numba.core.event as numba_event

    from mdslip_core.cli.warmup import CompileCounter
    counter = CompileCounter()
    with numba_event.install_listener("numba:compile", counter):
        yield
    if counter.count:
        _compiled_in[item.nodeid] = (counter.count, sorted(counter.kernels))


def pytest_terminal_summary(terminalreporter):
    if _compiled_in:
        terminalreporter.write_line(
            f"kernels compiled inside tests (not by the warm-up): "
            f"{sum(n for n, _ in _compiled_in.values())} in {len(_compiled_in)} tests:")
        for nodeid, (n, kernels) in sorted(_compiled_in.items()):
            terminalreporter.write_line(f"  {nodeid}: {n} ({', '.join(kernels)})")
