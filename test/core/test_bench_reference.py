"""The P1 benchmark's accuracy reference (benchmarks/bench_models.py) is the models' physics:
the solve_ivp baseline at the reference settings agrees with the MD-SLIP closed form and
with the compiled SLIP / TD-SLIP strides."""
import pytest

from benchmarks import bench_models
from mdslip_core.batch import batch_apex_map


@pytest.fixture(scope="module")
def bm():
    return bench_models


@pytest.mark.parametrize("name, tol", [("MD-SLIP", 1e-12), ("SLIP", 1e-11),
                                       ("TD-SLIP", 1e-11)])
def test_reference_agrees_with_the_model(bm, name, tol):
    model = bm.models()[name]
    inp = bm.make_inputs(name, 8, seed=3)
    ctrl = {k: v for k, v in inp.items() if k not in ("z", "ydot", "theta_td")}
    eng = batch_apex_map(model, inp["z"], inp["ydot"], inp["theta_td"], **ctrl)
    compared = 0
    for i in range(8):
        apex, c = bm.row(inp, i)
        ref = bm.baseline_stride(name, model, apex, c, tol=bm.REF)  # the integrated ODE
        if name == "MD-SLIP":
            exact = model.apex_map_reference(apex, **c)  # closed form
            want = (exact.apex.z, exact.apex.ydot) if exact.ok else None
        else:
            want = None if eng.failure[i] else (eng.z[i], eng.ydot[i])
        assert (ref is None) == (want is None)
        if ref is not None:
            assert ref == pytest.approx(want, abs=tol)
            compared += 1
    assert compared >= 4
