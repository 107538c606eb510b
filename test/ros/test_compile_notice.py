"""The first-run notice: one line with progress while the kernel cache fills, nothing when
the kernels are cached already."""
import io

import pytest

pytest.importorskip("rclpy")
pytestmark = pytest.mark.ros

import mdslip_core.engine  # noqa: E402,F401  (sets its cache folder once, before the patch)
from mdslip_ros import compile_notice  # noqa: E402


def test_notice_reports_progress_until_the_cache_is_quiet(tmp_path, monkeypatch):
    import numba
    cache = tmp_path / "numba-key"
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(cache))
    out = io.StringIO()
    thread = compile_notice.notice("stack", stream=out, quiet=0.5, log_every=0.0, poll=0.05)
    assert thread is not None
    cache.mkdir()
    for i in range(3):  # kernels appear as numba writes them
        (cache / f"k{i}.py311.nbi").write_bytes(b"")
    thread.join(120)  # ends by itself once no new kernel came for `quiet` s
    assert not thread.is_alive()
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("stack: first run: compiling the stride kernels")
    assert "3 kernels compiled in" in lines[-1] and len(lines) >= 2


def test_no_notice_when_the_kernels_are_cached(tmp_path, monkeypatch):
    import numba
    (tmp_path / "k.py311.nbi").write_bytes(b"")
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path))
    out = io.StringIO()
    assert compile_notice.notice("stack", stream=out) is None
    assert out.getvalue() == ""
