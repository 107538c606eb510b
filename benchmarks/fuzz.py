"""Property-based fuzz harness for ``mdslip_core`` ("core under hostile input", phase 1).

The property, for every public entry below: a call either

* returns a result whose numbers are all finite, or a result that carries a
  failure code (``.ok == False`` / ``failure != 0`` / ``None`` where documented), or
* raises ``ValueError`` deliberately (a ``raise`` statement in mdslip_core, or a
  ``TerrainFileError``): a clear refusal.

Anything else is a *crash*: another exception type, a ValueError raised by accident
inside numpy/scipy/math/int() (``accidental ValueError``), an ``ok`` result with a
non-finite number, a hang (> ``TIMEOUT`` s, per-call ``SIGALRM``), or a refusal that
does not name the file/line (``CsvTerrain.from_file`` only).  Every Python/numpy
warning escaping a call is recorded with the innermost mdslip_core frame that issued it
(``warnings.simplefilter("always")`` and a ``showwarning`` hook: recorded, not raised,
so the campaign never aborts and control flow is not changed by the capture).

Design (reusable by ``test/core/test_fuzz.py`` and ``benchmarks/fuzz.py``):

* every call is generated as *code*: a template with numbered float slots, so the
  executed call and its reproducer are the same text (:meth:`Spec.code`), and the
  minimiser (:func:`minimise`) can replace slots one by one;
* one generator function per entry, ``gen_<entry>(D)``, written once against a draw
  object ``D`` that is backed either by :class:`RandomDraw` (plain random loop) or by
  :class:`HypoDraw` (``hypothesis`` ``st.data()``);
* :func:`execute` runs one spec (alarm, warning capture, classification) and returns a
  :class:`Record`; :func:`check_<entry>` decide clean / failure / non-finite;
* :func:`main` ``(n_calls, minutes=..., workers=...)`` runs the campaign (random loop +
  hypothesis), with a watchdog process for hangs inside C code, and writes JSON stats.

Run:  ``./dev python benchmarks/fuzz.py --calls 1000000`` (the full benchmark: >= 1e6 core
calls; ``--minutes`` bounds the wall time instead; prints calls, clean, failure codes,
ValueErrors and crashes per entry).
"""
from __future__ import annotations

import argparse
import collections
import json
import linecache
import math
import os
import random
import re
import shutil
import signal
import sys
import tempfile
import time
import traceback
import warnings
from dataclasses import dataclass, field, fields, is_dataclass

import numpy as np

TIMEOUT = 5.0  #: seconds per call before it counts as a hang
HARD_TIMEOUT = 60.0  #: watchdog: a worker stuck this long inside C code is killed
NAN, INF = float("nan"), float("inf")
SPECIALS = [0.0, -0.0, 5e-324, -5e-324, 1e-300, -1e-300, 1e308, -1e308, NAN, INF, -INF]
HALF_PI = math.pi / 2

#: the paper's box (and plausible boxes for the other parameters)
BOX = {
    "z": (1.01, 2.0), "ydot": (0.03, 3.2), "y": (-10.0, 10.0), "k": (15.0, 100.0),
    "c": (0.0, 2.0), "theta": (-1.5, 1.5), "C0": (-1.0, 1.0), "C1": (-1.0, 1.0),
    "alpha": (-2.0, 2.0), "r": (0.6, 1.1), "rdot": (-3.0, 0.5), "thetadot": (-4.0, 1.0),
    "t": (0.0, 1.0), "h": (-0.5, 0.5), "period": (0.5, 16.0), "amp": (0.0, 0.3),
    "phase": (0.0, 6.3), "offset": (-0.5, 0.5), "centre": (0.0, 8.0),
    "half_width": (0.05, 0.8), "mound": (-0.5, 0.5), "yk": (0.0, 8.0), "zk": (-0.5, 0.5),
    "mean": (-0.2, 0.2), "variance": (0.0, 0.01), "corner": (0.5, 4.0),
    "minwl": (0.05, 0.5), "dy": (0.005, 0.05), "bandwidth": (0.05, 1.0),
    "step": (1e-7, 1e-3), "tol": (1e-12, 1e-6), "residual": (0.0, 1e-9),
    "eig": (-2.0, 2.0), "mass": (1.0, 50.0), "rest_length": (0.3, 2.0),
    "stiffness": (1e2, 1e5), "damping": (0.0, 100.0), "gravity": (1.0, 20.0),
    "value": (-1e3, 1e3), "col": (-1e3, 1e3), "bound_lo": (1e-3, 0.5),
    "bound_hi": (0.6, 1.35), "tf": (0.05, 1.0), "cfg": (-10.0, 10.0), "ycsv": (0.0, 10.0),
    "zcsv": (-1.0, 1.0),
}
#: physically meaningful boundary values per parameter
EDGES = {
    "z": [1.0, 0.0, 1.01, 2.0, 1e-9], "ydot": [0.0, 1e-12, 0.03, 3.2, 1e-9],
    "theta": [HALF_PI, -HALF_PI, math.nextafter(HALF_PI, 0), -math.nextafter(HALF_PI, 0),
              0.0, 1.5, -1.5, math.pi],
    "k": [1e-9, 1e-10, 15.0, 100.0, 1.0], "c": [0.0, 2.0, 1e-12],
    "C1": [-1.0, 1.0, HALF_PI, -math.pi], "r": [1.0, 0.0], "thetadot": [0.0, -1e-12],
    "rdot": [0.0, -1e-12], "t": [0.0, 20.0, -1.0], "period": [1e-12, 1e12],
    "half_width": [1e-12], "variance": [0.0], "corner": [1e-12, 64.0], "step": [1e-16, 1.0],
    "tol": [0.0], "mass": [1e-300], "stiffness": [1e-300], "gravity": [1e-300],
}
NICE = {  # minimiser: a simple stand-in for each parameter
    "z": 1.2, "ydot": 1.0, "y": 0.0, "k": 36.0, "c": 0.0, "theta": 0.3, "C0": 0.0,
    "C1": 0.0, "alpha": 0.0, "r": 1.0, "rdot": -1.0, "thetadot": -1.0, "t": 0.1, "h": 0.0,
    "period": 8.0, "amp": 0.1, "phase": 0.0, "offset": 0.0, "centre": 1.0,
    "half_width": 0.5, "mound": 0.1, "yk": 1.0, "zk": 0.0, "mean": 0.0, "variance": 0.0025,
    "corner": 1.0, "minwl": 0.125, "dy": 0.0156, "bandwidth": 0.25, "step": 1e-5,
    "tol": 1e-8, "residual": 0.0, "eig": 0.5, "mass": 10.0, "rest_length": 1.0,
    "stiffness": 3531.6, "damping": 30.0, "gravity": 9.81, "value": 1.0, "col": 1.0,
    "bound_lo": 1e-3, "bound_hi": 1.35, "tf": 0.3, "cfg": 1.0, "ycsv": 1.0, "zcsv": 0.0,
}

PREAMBLE = """\
import math, pathlib, tempfile, numpy as np
from mdslip_core import (MDSLIP, SLIP, TDSLIP, ActiveSLIP, Apex, Failure, Flat, paper_terrain,
                         CsvTerrain, RandomTerrain, StanceLaw, PolarState)
from mdslip_core.batch import batch_apex_map
from mdslip_core.analysis.deadbeat import DeadbeatPlanner
from mdslip_core.analysis.fixed_points import fixed_point, FixedPoint
from mdslip_core.analysis.stability import (
    gait_stability,
    jacobian,
    spectral_measure,
    stability_at,
    stability_map,
)
from mdslip_core.models import make_model as map_model
from mdslip_core.terrain.shapes import MultiSine, Mounds, PiecewiseLinear
from mdslip_core.terrain.sampled import TerrainFileError
from mdslip_core.units import RobotParams, to_si, to_dimensionless
from mdslip_core.campaigns.runner import run_chunked
from mdslip_core.engine import mdslip_stride, batch_mdslip, run_strides, encode
from mdslip_core.engine.ode import stance as engine_stance, batch_stance
is_stable = lambda e, n: bool(spectral_measure(e, n) < 1.0)
nan, inf = float('nan'), float('inf')
"""

#: terrains used by the stride entries (each constructs; hostile-but-accepted ones too)
TERRAIN_POOL = [
    "Flat()", "Flat(0.3)", "Flat(-0.5)", "Flat(1e308)", "Flat(-1e308)", "Flat(5e-324)",
    "paper_terrain(2)", "paper_terrain(3)", "paper_terrain(4)", "paper_terrain(5)",
    "paper_terrain(6)", "paper_terrain(7)", "RandomTerrain(seed=3)",
    "RandomTerrain(variance=0.01, corner_wavelength=0.5, seed=1, spectrum='bandpass')",
    "CsvTerrain([0.0, 1.0, 2.0], [0.0, 0.2, 0.0])",
    "CsvTerrain([0.0, 0.5, 1.0], [0.0, 0.1, 0.0], outside='periodic')",
    "CsvTerrain([-1e308, 1e308], [0.0, 0.0])", "CsvTerrain([0.0, 1e-300], [0.0, 1.0])",
    "CsvTerrain([0.0, 1.0], [0.0, 1e308])", "CsvTerrain([0.0, 1.0], [-1e308, 0.0])",
    "MultiSine(1.0, [1], [1e-300])", "MultiSine(4.0, [1, 3], [0.1, 0.05])",
    "MultiSine(1e-300, [1], [0.1])", "MultiSine(1e300, [1], [1e300])",
    "Mounds(8.0, [1.0, 5.0], [0.5, 0.5], [0.3, -0.3])",
    "Mounds(1.0, [0.5], [1e-300], [0.5])",
    "PiecewiseLinear([0.0, 1.0, 2.0], [0.0, 0.5, 0.0])",
    "PiecewiseLinear([0.0, 1e-300, 1.0], [0.0, 1e300, 0.0])",
]
#: run once per process before any timed call: numba compiles (or loads from its cache)
#: every engine kernel at first use, which can take > TIMEOUT on a loaded machine; a
#: SIGALRM inside numba's compiler also leaves a half-built library behind ("no compiled
#: object yet").  Compilation is a one-time cost, not a per-call hang.
WARMUP = """
for _m in (SLIP(36.0, 0.0), SLIP(36.0, 0.2), TDSLIP(36.0, 0.1), MDSLIP(36.0, 0.1)):
    for _n in (1, 64):
        for _t in _T:
            if not isinstance(_t, BaseException):
                batch_apex_map(_m, np.full(_n, 1.2), np.full(_n, 1.0), np.full(_n, 0.3),
                               terrain=_t, work=_n == 1)
    if _m.c == 0.0 or type(_m) is not SLIP:
        fixed_point(_m, Apex(1.2, 1.0))
for _n in (1, 4):
    _a = np.full(_n, 0.3)
    for _t in _T[:13]:
        if not isinstance(_t, BaseException):
            batch_mdslip(_a + 1.0, _a, _a, terrain=_t)
            run_strides(_a + 1.0, _a, _a, 2, terrain=_t, record=_n == 1)
    batch_stance(_a, -_a, -_a, alpha=_a)
mdslip_stride(1.2, 1.0, 0.3)
engine_stance(0.3, -1.0, -1.0, alpha=0.1)
stability_at(SLIP(36.0, 0.0), Apex(1.2, 1.0))
stability_map('MD-SLIP', [1.2], [1.0], k=36.0, c=0.1, workers=1)
stability_map('TD-SLIP', [1.2], [1.0], k=36.0, c=0.1, workers=1)
"""
_NS_BASE: dict | None = None
_POOL: list | None = None


def base_namespace() -> dict:
    """Names visible to generated code (built once per process)."""
    global _NS_BASE, _POOL
    if _NS_BASE is None:
        ns: dict = {}
        exec(PREAMBLE, ns)
        pool = []
        with warnings.catch_warnings():  # the terrain entry records these constructors' warnings
            warnings.simplefilter("ignore")
            for code in TERRAIN_POOL:
                try:
                    pool.append(eval(code, ns))
                except Exception as exc:  # noqa: BLE001 - a pool terrain that does not build
                    pool.append(exc)
        ns["_T"] = pool
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            exec(WARMUP, dict(ns))  # noqa: S102 - fixed code
        _NS_BASE, _POOL = ns, pool
        snapshot_sources()
    return _NS_BASE


#: pool terrains with ordinary magnitudes (paper terrains, random, small CSV/sines/mounds)
BENIGN_POOL = [0, 1, 2, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 21, 24, 26]
BENIGN_ONLY = False  #: True: stride entries draw terrains from BENIGN_POOL only (box runs)


def usable_pool() -> list[int]:
    base_namespace()
    ok = [i for i, t in enumerate(_POOL) if not isinstance(t, BaseException)]
    return [i for i in ok if i in BENIGN_POOL] if BENIGN_ONLY else ok


# ----------------------------------------------------------------------------- specs
def fmt(v) -> str:
    """Exact Python literal for a generated value."""
    if isinstance(v, bool) or v is None:
        return repr(v)
    if isinstance(v, (float, np.floating)):
        v = float(v)
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, (int, np.integer)):
        return repr(int(v))
    if isinstance(v, str):
        return repr(v)
    raise TypeError(f"cannot format {v!r}")


_SLOT = re.compile(r"\x00(\d+)\x00")
_TER = re.compile(r"\x01(\d+)\x01")


@dataclass
class Spec:
    """One generated call: ``setup`` statements then the ``call`` expression (templates)."""

    entry: str
    setup: str = ""
    call: str = ""
    slots: list = field(default_factory=list)  # [name, value]
    meta: dict = field(default_factory=dict)   # entry-specific facts for the checker

    def slot(self, name, value) -> str:
        self.slots.append([name, value])
        return f"\x00{len(self.slots) - 1}\x00"

    def render(self, text: str, repro: bool) -> str:
        text = _SLOT.sub(lambda m: fmt(self.slots[int(m.group(1))][1]), text)
        if repro:
            return _TER.sub(lambda m: TERRAIN_POOL[int(m.group(1))], text)
        return _TER.sub(lambda m: f"_T[{m.group(1)}]", text)

    def code(self) -> str:
        """The exact reproducer (run after :data:`PREAMBLE`)."""
        s = self.render(self.setup, True)
        c = self.render(self.call, True)
        return (s + "\n" if s else "") + c

    def finite_inputs(self) -> bool:
        return all(not isinstance(v, float) or math.isfinite(v) for _, v in self.slots)


def terrain_ref(i: int) -> str:
    return f"\x01{i}\x01"


# ----------------------------------------------------------------------------- draws
class RandomDraw:
    """Plain random source.  ``mode``: 'box' (all reasonable), 'one' (each float hostile
    with probability 1/6), 'all' (every float from the full hostile mixture)."""

    def __init__(self, rng: random.Random, mode: str):
        self.rng, self.mode = rng, mode

    def hostile(self, name):
        r = self.rng.random()
        if r < 0.5:
            return self.rng.choice(SPECIALS)
        if r < 0.7 and name in EDGES:
            return self.rng.choice(EDGES[name])
        if r < 0.8:
            lo, hi = BOX[name]
            span = hi - lo
            return self.rng.choice([lo - span * 10 ** self.rng.uniform(-12, 3),
                                    hi + span * 10 ** self.rng.uniform(-12, 3)])
        return self.rng.choice([-1.0, 1.0]) * 10 ** self.rng.uniform(-323, 308)

    def f(self, name) -> float:
        hostile = (self.mode == "all" and self.rng.random() < 0.8) or (
            self.mode == "one" and self.rng.random() < 1 / 6)
        if hostile:
            return float(self.hostile(name))
        lo, hi = BOX[name]
        return float(self.rng.uniform(lo, hi))

    def choice(self, seq):
        return self.rng.choice(list(seq))

    def int(self, lo, hi):
        return self.rng.randint(lo, hi)

    def p(self, prob) -> bool:
        return self.rng.random() < prob


class HypoDraw:
    """Draws through ``hypothesis`` (``st.data()``); floats mix box, specials, edges, all."""

    _cache: dict = {}

    def __init__(self, data):
        from hypothesis import strategies as st
        self.data = data
        self.mode = data.draw(st.sampled_from(["box", "one", "all"]))

    @classmethod
    def box(cls, name):
        key = ("box", name)
        if key not in cls._cache:
            from hypothesis import strategies as st
            cls._cache[key] = st.floats(*BOX[name])
        return cls._cache[key]

    @classmethod
    def strategy(cls, name):
        if name not in cls._cache:
            from hypothesis import strategies as st
            lo, hi = BOX[name]
            box = st.floats(lo, hi)
            special = st.sampled_from(SPECIALS + EDGES.get(name, []))
            anything = st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True)
            cls._cache[name] = st.one_of(box, box, special, anything)
        return cls._cache[name]

    def f(self, name):
        from hypothesis import strategies as st
        if self.mode == "box" or (self.mode == "one" and self.data.draw(st.integers(0, 5))):
            return float(self.data.draw(self.box(name)))
        return float(self.data.draw(self.strategy(name)))

    def choice(self, seq):
        from hypothesis import strategies as st
        return self.data.draw(st.sampled_from(list(seq)))

    def int(self, lo, hi):
        from hypothesis import strategies as st
        return self.data.draw(st.integers(lo, hi))

    def p(self, prob):
        from hypothesis import strategies as st
        return self.data.draw(st.integers(0, 999)) < int(prob * 1000)


# ----------------------------------------------------------------------------- generators
MODELS = ("SLIP", "TDSLIP", "MDSLIP", "ActiveSLIP")
CONTROLS = {"SLIP": (), "TDSLIP": ("alpha",), "MDSLIP": ("C0", "C1"), "ActiveSLIP": ()}


def _model(S: Spec, D, names=MODELS) -> tuple[str, str]:
    name = D.choice(names)
    if name == "SLIP" and D.p(0.5):
        return name, f"SLIP(k={S.slot('k', D.f('k'))}, c=0.0)"
    return name, f"{name}(k={S.slot('k', D.f('k'))}, c={S.slot('c', D.f('c'))})"


def _controls(S: Spec, D, name) -> str:
    parts = [f"{n}={S.slot(n, D.f(n))}" for n in CONTROLS[name]]
    if D.p(0.02):
        parts.append("bogus=1.0")
    return ", ".join(parts)


def _terrain(S: Spec, D, p_flat=0.5) -> str:
    if D.p(p_flat):
        return "Flat()" if D.p(0.7) else f"Flat({S.slot('h', D.f('h'))})"
    return terrain_ref(D.choice(usable_pool()))


def _apex(S: Spec, D, with_y=True) -> str:
    y = f", y={S.slot('y', D.f('y'))}" if with_y else ""
    return f"Apex(z={S.slot('z', D.f('z'))}, ydot={S.slot('ydot', D.f('ydot'))}{y})"


def gen_apex_map(D) -> Spec:
    S = Spec("apex_map")
    name, model = _model(S, D)
    S.meta["model"] = name
    ctrl = _controls(S, D, name)
    traj = D.p(0.15)
    S.call = (f"{model}.apex_map({_apex(S, D)}, theta_td={S.slot('theta', D.f('theta'))}, "
              f"terrain={_terrain(S, D)}" + (", trajectory=True" if traj else "")
              + (", " + ctrl if ctrl else "") + ")")
    S.meta["trajectory"] = traj
    return S


def _array(S: Spec, D, name, n) -> str:
    return "np.array([" + ", ".join(S.slot(name, D.f(name)) for _ in range(n)) + "])"


def gen_batch(D) -> Spec:
    S = Spec("batch_apex_map")
    name, model = _model(S, D, ("SLIP", "TDSLIP", "MDSLIP", "SLIP", "TDSLIP", "MDSLIP",
                                 "ActiveSLIP"))
    n = D.int(1, 6)

    def arr(nm):
        if D.p(0.1):
            return S.slot(nm, D.f(nm))  # a scalar broadcasts
        return _array(S, D, nm, n if not D.p(0.03) else n + 1)

    args = [arr("z"), arr("ydot"), arr("theta")]
    kw = [f"terrain={_terrain(S, D)}"]
    if D.p(0.5):
        kw.append(f"y={arr('y')}")
    if D.p(0.3):
        kw.append("work=True")
    if name == "TDSLIP" and D.p(0.3):
        kw.append(f"tf_guess={arr('tf')}")
    for c in CONTROLS[name]:
        kw.append(f"{c}={arr(c)}")
    S.meta["model"] = name
    S.call = f"batch_apex_map({model}, {', '.join(args)}, {', '.join(kw)})"
    return S


def _touchdown(S: Spec, D) -> str:
    """PolarState: usually a genuine flat-ground touchdown from a box apex, else fuzzed."""
    if D.p(0.6):
        z, yd, th = (D.f("z"), D.f("ydot"), D.f("theta"))
        c = math.cos(th) if math.isfinite(th) else 1.0
        zd = -math.sqrt(2.0 * (z - c)) if (math.isfinite(z) and z > c) else -1.0
        s = math.sin(th) if math.isfinite(th) else 0.0
        yd = yd if math.isfinite(yd) else 1.0
        rd, thd = -yd * s + zd * c, -yd * c - zd * s
        return (f"PolarState({S.slot('r', 1.0)}, {S.slot('theta', th)}, "
                f"{S.slot('rdot', rd)}, {S.slot('thetadot', thd)})")
    return (f"PolarState({S.slot('r', D.f('r'))}, {S.slot('theta', D.f('theta'))}, "
            f"{S.slot('rdot', D.f('rdot'))}, {S.slot('thetadot', D.f('thetadot'))})")


def gen_stance_law(D) -> Spec:
    S = Spec("stance_law")
    name, model = _model(S, D, ("SLIP", "TDSLIP", "MDSLIP"))
    ctrl = _controls(S, D, name)
    S.meta["model"] = name
    S.call = f"{model}.stance_law({_touchdown(S, D)}" + (", " + ctrl if ctrl else "") + ")"
    return S


def gen_law_call(D) -> Spec:
    S = gen_stance_law(D)
    S.entry = "law_call"
    S.setup = "law = " + S.call
    st = ", ".join(S.slot(n, D.f(n)) for n in ("r", "theta", "rdot", "thetadot"))
    S.call = f"law({S.slot('t', D.f('t'))}, ({st}))"
    return S


def gen_law_predict(D) -> Spec:
    S = gen_stance_law(D)
    S.entry = "law_predict"
    S.setup = "law = " + S.call
    t = S.slot("t", D.f("t")) if D.p(0.5) else _array(S, D, "t", D.int(1, 5))
    S.call = f"law.predict({t})"
    return S


def gen_deadbeat(D) -> Spec:
    S = Spec("deadbeat")
    name, model = _model(S, D, ("SLIP", "TDSLIP", "MDSLIP", "MDSLIP"))
    mode = D.choice(["blind", "terrain"] * 20 + ["sideways"])
    kw = [f"terrain={_terrain(S, D, 0.3) if D.p(0.8) else 'None'}", f"mode={mode!r}"]
    if name == "MDSLIP" and D.p(0.5):
        kw.append(f"spare={D.choice(['symmetric', 'C0=0', 'C1=0', 'min-change', 'C2=0'])!r}")
    if D.p(0.15):
        kw.append(f"bounds={{'theta_td': ({S.slot('bound_lo', D.f('bound_lo'))}, "
                  f"{S.slot('bound_hi', D.f('bound_hi'))})}}")
    if D.p(0.1):
        kw.append(f"tol={S.slot('tol', D.f('tol'))}")
    S.meta["model"] = name
    S.call = (f"DeadbeatPlanner({model}, {_apex(S, D)}, {', '.join(kw)})"
              f".plan({_apex(S, D)})")
    return S


def gen_fixed_point(D) -> Spec:
    S = Spec("fixed_point")
    name = D.choice(["SLIP", "TDSLIP", "MDSLIP", "MDSLIP"])
    if name == "SLIP":
        model = (f"SLIP(k={S.slot('k', D.f('k'))}, c=0.0)" if D.p(0.9) else
                 f"SLIP(k={S.slot('k', D.f('k'))}, c={S.slot('c', D.f('c'))})")
    else:
        model = f"{name}(k={S.slot('k', D.f('k'))}, c={S.slot('c', D.f('c'))})"
    kw = ""
    if name == "MDSLIP":
        r = D.int(0, 2)
        kw = ["", f", theta_td={S.slot('theta', D.f('theta'))}",
              f", C1={S.slot('C1', D.f('C1'))}"][r]
    elif name == "TDSLIP" and D.p(0.4):
        kw = (f", guess={{'theta_td': {S.slot('theta', D.f('theta'))}, "
              f"'alpha': {S.slot('alpha', D.f('alpha'))}}}")
    elif name == "SLIP" and D.p(0.4):
        kw = f", guess={S.slot('theta', D.f('theta'))}"
    S.meta["model"] = name
    S.call = f"fixed_point({model}, {_apex(S, D, with_y=False)}{kw})"
    return S


def gen_stability(D) -> Spec:
    S = Spec("stability")
    which = D.choice(["jacobian", "jacobian", "stability_at", "gait_stability",
                      "spectral_measure", "map_model", "stability_map"])
    S.meta["fn"] = which
    if which in ("jacobian", "stability_at", "gait_stability"):
        name, model = _model(S, D, ("SLIP", "TDSLIP", "MDSLIP", "MDSLIP"))
        if name == "SLIP" and which == "stability_at":
            model = f"SLIP(k={S.slot('k', D.f('k'))}, c=0.0)"
        method = D.choice(["central", "forward", "richardson", "central", "spline"])
        ap = _apex(S, D, with_y=False)
        ctrl = "{" + ", ".join(f"'{n}': {S.slot(n, D.f(n))}" for n in CONTROLS[name]) + "}"
        if which == "jacobian":
            step = f", step={S.slot('step', D.f('step'))}" if D.p(0.5) else ""
            S.call = (f"jacobian({model}, {ap}, {S.slot('theta', D.f('theta'))}, {ctrl}, "
                      f"method={method!r}{step})")
        elif which == "stability_at":
            S.call = f"stability_at({model}, {ap}, method={method!r})"
        else:
            S.call = (f"gait_stability({model}, FixedPoint({ap}, "
                      f"{S.slot('theta', D.f('theta'))}, {ctrl}, "
                      f"{S.slot('residual', D.f('residual'))}, {D.p(0.5)}), "
                      f"method={method!r})")
    elif which == "spectral_measure":
        n = D.int(0, 3)
        eig = "np.array([" + ", ".join(
            S.slot("eig", D.f("eig")) if D.p(0.7) else
            f"complex({S.slot('eig', D.f('eig'))}, {S.slot('eig', D.f('eig'))})"
            for _ in range(n)) + "])"
        S.call = f"(spectral_measure({eig}, {D.p(0.5)}), is_stable({eig}, {D.p(0.5)}))"
    elif which == "map_model":
        nm = D.choice(["SLIP", "TD-SLIP", "MD-SLIP", "MDSLIP"])
        S.call = f"map_model({nm!r}, {S.slot('k', D.f('k'))}, {S.slot('c', D.f('c'))})"
    else:
        nm = D.choice(["SLIP", "TD-SLIP", "MD-SLIP", "MD-SLIP", "MD-SLIP"])
        nz, ny = D.int(0, 2), D.int(0, 2)
        zs = ", ".join(S.slot("z", D.f("z")) for _ in range(nz))
        ys = ", ".join(S.slot("ydot", D.f("ydot")) for _ in range(ny))
        S.meta["budget"] = max(nz * ny, 1)  # one fixed point + Jacobian per grid cell
        S.call = (f"stability_map({nm!r}, [{zs}], [{ys}], k={S.slot('k', D.f('k'))}, "
                  f"c={S.slot('c', D.f('c'))}, workers=1)")
    return S


_PROBE = ("(t.zmin, t.zmax, t.resolution, getattr(t, 'period', None), "
          "t.moments() if hasattr(t, 'moments') else None, "
          "t.height(np.array([{ys}])))")


def _probe(S: Spec, D) -> str:
    ys = ", ".join(S.slot("y", D.f("y") if D.p(0.8) else D.choice([1e308, -1e308, 5e-324]))
                   for _ in range(3))
    return _PROBE.format(ys=ys)


def gen_terrain(D) -> Spec:
    S = Spec("terrain")
    kind = D.choice(["MultiSine", "Mounds", "PiecewiseLinear", "CsvTerrain", "RandomTerrain",
                     "paper_terrain"])
    S.meta["kind"] = kind
    if kind == "MultiSine":
        m = D.int(1, 3)
        harm = sorted(D.choice([1, 2, 3, 5, 11]) for _ in range(m))
        if D.p(0.05):
            harm[-1] = D.choice([0, -1, 10**6, 10**12, 2**62])
        if D.p(0.05):
            harm = [float(h) + D.choice([0.0, 0.5]) for h in harm]
        amps = ", ".join(S.slot("amp", D.f("amp")) for _ in range(m))
        ph = (", [" + ", ".join(S.slot("phase", D.f("phase")) for _ in range(m)) + "]"
              if D.p(0.6) else "")
        off = f", offset={S.slot('offset', D.f('offset'))}" if D.p(0.3) else ""
        S.setup = f"t = MultiSine({S.slot('period', D.f('period'))}, {harm!r}, [{amps}]{ph}{off})"
    elif kind == "Mounds":
        m = D.int(1, 4)
        cs = ", ".join(S.slot("centre", 2.0 * i + D.f("centre") / 8) for i in range(m))
        ws = ", ".join(S.slot("half_width", D.f("half_width")) for _ in range(m))
        hs = ", ".join(S.slot("mound", D.f("mound")) for _ in range(m))
        base = f", base={S.slot('offset', D.f('offset'))}" if D.p(0.3) else ""
        S.setup = (f"t = Mounds({S.slot('period', 2.0 * m * D.f('period') / 8 + 0.5)}, [{cs}], "
                   f"[{ws}], [{hs}]{base})")
    elif kind == "PiecewiseLinear":
        m = D.int(2, 6)
        ys = sorted(D.f("yk") for _ in range(m - 1))
        yv = [0.0] + ys
        if D.p(0.8):
            yv = sorted(set(v for v in yv if math.isfinite(v)) | {0.0})
            if len(yv) < 2:
                yv = [0.0, 1.0]
        zv = [D.f("zk") for _ in range(len(yv) - 1)]
        zv = zv + [zv[0]] if D.p(0.9) else zv + [D.f("zk")]
        yy = ", ".join(S.slot("yk", v) for v in yv)
        zz = ", ".join(S.slot("zk", v) for v in zv)
        S.setup = f"t = PiecewiseLinear([{yy}], [{zz}])"
    elif kind == "CsvTerrain":
        m = D.int(1, 6)
        yv = [D.f("ycsv") for _ in range(m)]
        if D.p(0.85):
            yv = sorted(yv, key=lambda v: (math.isnan(v), v))
        zv = [D.f("zcsv") for _ in range(m)]
        outside = D.choice(["hold", "hold", "periodic", "wrap"])
        if outside == "periodic" and D.p(0.5) and m:
            zv[-1] = zv[0]
        per = f", period={S.slot('period', D.f('period'))}" if (
            outside == "periodic" and D.p(0.4)) else ""
        yy = ", ".join(S.slot("ycsv", v) for v in yv)
        zz = ", ".join(S.slot("zcsv", v) for v in zv)
        S.setup = f"t = CsvTerrain([{yy}], [{zz}], outside={outside!r}{per})"
    elif kind == "RandomTerrain":
        kw = [f"seed={D.choice([0, 1, 7, -1, 2**40])}"]
        for nm, key, p in (("mean", "mean", 0.4), ("variance", "variance", 0.5),
                           ("corner", "corner_wavelength", 0.6), ("period", "period", 0.5),
                           ("minwl", "min_wavelength", 0.2), ("dy", "dy", 0.2),
                           ("bandwidth", "bandwidth", 0.2)):
            if D.p(p):
                kw.append(f"{key}={S.slot(nm, D.f(nm))}")
        spec = D.choice(["lowpass", "bandpass", "lowpass", "white"])
        kw.append(f"spectrum={spec!r}")
        if D.p(0.2):
            kw.append(f"order={D.choice([1, 2, 4, 0, 50, 1000])}")
        S.setup = f"t = RandomTerrain({', '.join(kw)})"
    else:
        n = D.choice([1, 2, 3, 4, 5, 6, 7, 0, 8, -1, True, 2.0, "np.int64(4)", "nan"])
        S.setup = f"t = paper_terrain({n if isinstance(n, str) else fmt(n)})"
    S.call = _probe(S, D)
    return S


# -- malformed CSV files ---------------------------------------------------------------
#: the fixed cases of the brief (+ a few): name -> (content expression, defect line or None,
#: expect: 'ok' | 'error')
CSV_CASES = {
    "empty": ("b''", None, "error"),
    "binary": ("bytes(range(256)) * 4", None, "error"),
    "binary_utf8": ("b'\\x00\\x01\\x02 garbage \\x7f\\x1b[31m\\n\\x00,\\x00\\n'", 1, "error"),
    "huge_ok": ("b''.join(b'%d,%r\\n' % (i, 0.001 * (i % 7)) for i in range(1000000))",
                None, "ok"),
    "huge_nan_last": ("b''.join(b'%d,0\\n' % i for i in range(999999)) + b'999999,nan\\n'",
                      1000000, "error"),
    "nan_value": ("b'y,z\\n0,0\\n1,nan\\n2,0\\n'", 3, "error"),
    "inf_value": ("b'0,0\\n1,0\\n2,-inf\\n'", 3, "error"),
    "overflow_literal": ("b'0,0\\n1,1e400\\n'", 2, "error"),
    "unsorted": ("b'0,0\\n2,0\\n1,0\\n'", 3, "error"),
    "duplicate": ("b'0,0\\n1,0\\n1,0.5\\n'", 3, "error"),
    "missing_column": ("b'0,0\\n1\\n2,0\\n'", 2, "error"),
    "empty_field": ("b'0,0\\n1,\\n2,0\\n'", 2, "error"),
    "extra_column": ("b'0,0,0\\n1,0,0\\n'", 1, "error"),
    "header_only": ("b'y,z\\n'", None, "error"),
    "header_one_point": ("b'y,z\\n0,0\\n'", None, "error"),
    "comments_only": ("b'# y z\\n# nothing\\n'", None, "error"),
    "second_header": ("b'y,z\\n0,0\\ny,z\\n1,0\\n'", 3, "error"),
    "formfeed_before_defect": ("b'0,0\\n# page\\x0cbreak\\n1,0\\n2,nan\\n'", 4, "error"),
    "nel_before_defect": ("'0,0\\n# a\\x85b\\n1,0\\n2,nan\\n'.encode()", 4, "error"),
    "ls_before_defect": ("'0,0\\n# a\\u2028b\\n1,0\\n0.5,0\\n'.encode()", 4, "error"),
    "nul_in_field": ("b'0,0\\n1,0\\x00\\n'", 2, "error"),
    "latin1": ("'y,z\\n0,0\\n1,0 # \\u00e9\\n'.encode('latin-1')", None, "error"),
    "quoted": ("b'\"0\",\"0\"\\n\"1\",\"0.5\"\\n'", None, "ok"),
    "crlf_bom": ("b'\\xef\\xbb\\xbfy,z\\r\\n0,0\\r\\n1,0.5\\r\\n'", None, "ok"),
    "whitespace": ("b'0 0\\n1\\t0.5\\n'", None, "ok"),
    "semicolon": ("b'0;0\\n1;0.5\\n'", 1, "error"),
    "unclosed_quote": ("b'0,\"0\\n1,0\\n'", 1, "error"),
    # documented ranges (CsvTerrain.from_file): y finite in [-1e9, 1e9] (a 1e6-digit
    # number is inf), z in [-1e3, 1e3], y steps >= 1e-9
    "long_line": ("b'0,0\\n' + b'1' * 10**6 + b',0\\n'", 2, "error"),
    "long_line_ok": ("b'0,0\\n1.' + b'0' * 10**6 + b',0\\n'", None, "ok"),
    "huge_numbers": ("b'0,1e308\\n1,-1e308\\n'", 1, "error"),
    "subnormal_steps": ("b'0,0\\n5e-324,1\\n1e-323,0\\n'", 2, "error"),
    "directory": (None, None, "error"),
    "missing_file": (None, None, "error"),
}


def _csv_line(D, S) -> str:
    y = D.f("ycsv")
    z = D.f("zcsv")
    return f"{fmt(y)},{fmt(z)}"


def gen_csv_file(D) -> Spec:
    """A CSV file for CsvTerrain.from_file: a fixed case, or a random file with <= 1 defect."""
    S = Spec("csv_file")
    if D.p(0.25):
        name = D.choice(sorted(CSV_CASES))
        content, line, expect = CSV_CASES[name]
        if name == "directory":
            S.setup = "_p = tempfile.mkdtemp()"
        elif name == "missing_file":
            S.setup = "_p = tempfile.mkdtemp() + '/no_such.csv'"
        else:
            S.setup = ("_p = tempfile.mkdtemp() + '/terrain.csv'\n"
                       f"pathlib.Path(_p).write_bytes({content})")
        S.meta.update(case=name, line=line, expect=expect)
    else:
        n = D.int(2, 12)
        ys = sorted({round(D.rng.uniform(0, 10), 3) if isinstance(D, RandomDraw)
                     else D.int(0, 1000) / 100 for _ in range(n)})
        if len(ys) < 2:
            ys = [0.0, 1.0]
        lines = [f"{y!r},{D.f('zcsv')!r}" for y in ys]
        lines = [ln.replace("nan", "nan").replace("inf", "inf") for ln in lines]
        header = D.p(0.3)
        defect = None
        bad_z = [ln for ln in lines if not _csv_values_ok(ln.split(","))]
        if not bad_z and D.p(0.6):
            i = D.int(0, len(lines) - 1)
            kind = D.choice(["nan", "unsorted", "duplicate", "missing", "text", "extra",
                             "inf"])
            y_prev = float(lines[i - 1].split(",")[0]) if i > 0 else None
            if kind == "nan":
                lines[i] = lines[i].split(",")[0] + ",nan"
            elif kind == "inf":
                lines[i] = "inf," + lines[i].split(",")[1]
            elif kind == "unsorted" and y_prev is not None:
                lines[i] = f"{y_prev - 0.5!r}," + lines[i].split(",")[1]
            elif kind == "duplicate" and y_prev is not None:
                lines[i] = f"{y_prev!r}," + lines[i].split(",")[1]
            elif kind == "missing":
                lines[i] = lines[i].split(",")[0]
            elif kind == "text":
                lines[i] = lines[i].split(",")[0] + ",abc"
            elif kind == "extra":
                lines[i] = lines[i] + ",0"
            else:
                kind = None
            if kind is not None:
                defect = i + 1 + header
        if D.p(0.2):  # a comment line
            j = D.int(0, len(lines))
            lines.insert(j, "# comment")
            if defect is not None and j + header < defect:
                defect += 1
        text = ("y,z\n" if header else "") + "\n".join(lines) + "\n"
        if defect is None and bad_z:  # first line holding a NaN/inf (no other defect)
            for no, ln in enumerate(text.split("\n"), start=1):
                vals = [v for v in ln.split(",") if _isfloat(v)]
                if not ln.startswith("#") and len(vals) == 2 and not _csv_values_ok(vals):
                    defect = no
                    break
        S.setup = "_p = tempfile.mkdtemp() + '/terrain.csv'\n" \
                  f"pathlib.Path(_p).write_bytes({text.encode()!r})"
        S.meta.update(case="random", line=defect, expect="error" if defect else "ok")
    outside = D.choice(["hold"] * 4 + ["periodic"])
    per = f", period={S.slot('period', D.f('period'))}" if outside == "periodic" and D.p(
        0.5) else ""
    S.call = (f"CsvTerrain.from_file(_p, outside={outside!r}{per})")
    S.meta["periodic"] = outside == "periodic"
    return S


def _csv_values_ok(vals) -> bool:
    """A data line's (y, z) inside from_file's documented ranges (finite, |y| <= 1e9,
    |z| <= 1e3)."""
    y, z = (float(v) for v in vals)
    return abs(y) <= 1e9 and abs(z) <= 1e3


def _isfloat(s):
    try:
        float(s)
        return True
    except ValueError:
        return False


def gen_units(D) -> Spec:
    S = Spec("units")
    which = D.choice(["RobotParams", "from_dimensionless", "to_si", "to_dimensionless"])
    S.meta["fn"] = which
    props = "(p.k, p.c, p.time, p.velocity, p.force, p.energy, p.length)"
    if which == "RobotParams":
        kw = ", ".join(f"{n}={S.slot(n, D.f(n))}" for n in
                       ("mass", "rest_length", "stiffness", "damping", "gravity") if D.p(0.7))
        S.setup = f"p = RobotParams({kw})"
        S.call = props
    elif which == "from_dimensionless":
        kw = ", ".join(f"{n}={S.slot(n, D.f(n))}" for n in ("mass", "rest_length", "gravity")
                       if D.p(0.5))
        S.setup = (f"p = RobotParams.from_dimensionless({S.slot('k', D.f('k'))}, "
                   f"{S.slot('c', D.f('c'))}{', ' + kw if kw else ''})")
        S.call = props
    else:
        q = D.choice(["time", "length", "velocity", "force", "energy", "torque", "angle",
                      "angular_velocity", "acceleration", "mass"])
        kw = ", ".join(f"{n}={S.slot(n, D.f(n))}" for n in
                       ("mass", "rest_length", "stiffness", "damping", "gravity") if D.p(0.3))
        v = S.slot("value", D.f("value")) if D.p(0.7) else _array(S, D, "value", 3)
        S.setup = f"p = RobotParams({kw})"
        S.call = f"{which}({v}, {q!r}, p)"
    return S


def gen_campaign(D) -> Spec:
    S = Spec("campaign")
    n = D.int(0, 9)
    cols = {}
    for name in ("a", "b")[:D.int(1, 2)]:
        m = n if D.p(0.95) else n + 1
        cols[name] = _array(S, D, "col", m)
        if D.p(0.03):
            cols[name] = S.slot("col", D.f("col"))  # 0-d column
        if D.p(0.03):
            cols[name] = f"np.zeros(({n}, 2))"
    table = "{" + ", ".join(f"{k!r}: {v}" for k, v in cols.items()) + "}" if D.p(0.98) else "{}"
    cs = D.choice([1, 2, 3, 256, 1, 2] * 3 + ["F", 0, -1, True])
    cs = S.slot("chunk", D.hostile("period") if isinstance(D, RandomDraw) else D.f("period")) \
        if cs == "F" else fmt(cs)
    workers = D.choice([1] * 30 + [0, -1, "nan", "inf", 1.5])
    wk = f", workers={workers if isinstance(workers, str) else fmt(workers)}"
    cfg = f", config={{'x': {S.slot('cfg', D.f('cfg'))}}}" if D.p(0.4) else ""
    if D.p(0.3):
        S.setup = "_d = tempfile.mkdtemp()"
        run = f"run_chunked(dict, {table}, chunk_size={cs}{wk}{cfg}, out_dir=_d, progress=False)"
        S.call = f"({run}, {run})"
        S.meta["twice"] = True
    else:
        S.call = f"run_chunked(dict, {table}, chunk_size={cs}{wk}{cfg}, progress=False)"
        S.meta["twice"] = False
    S.meta["table"] = table
    return S


def _eng(S: Spec, D, name, n=None) -> str:
    return S.slot(name, D.f(name)) if n is None else _array(S, D, name, n)


def gen_engine(D) -> Spec:
    """The compiled engine's validated wrappers (scalar, batch, multi-stride, stance)."""
    S = Spec("engine")
    fn = D.choice(["mdslip_stride", "batch_mdslip", "run_strides", "engine_stance",
                   "batch_stance", "encode"])
    S.meta["fn"] = fn
    n = None if fn in ("mdslip_stride", "engine_stance") else D.int(1, 4)
    if fn == "encode":
        S.call = f"encode({terrain_ref(D.choice(usable_pool()))})"
        return S
    if fn in ("engine_stance", "batch_stance"):
        a = ", ".join(_eng(S, D, nm, n) for nm in ("theta", "rdot", "thetadot"))
        S.call = (f"{fn}({a}, k={_eng(S, D, 'k')}, c={_eng(S, D, 'c')}, "
                  f"alpha={_eng(S, D, 'alpha', n)}, r={_eng(S, D, 'r')})")
        return S
    a = ", ".join(_eng(S, D, nm, n) for nm in ("z", "ydot", "theta"))
    kw = (f"k={_eng(S, D, 'k')}, c={_eng(S, D, 'c')}, C0={_eng(S, D, 'C0', n)}, "
          f"C1={_eng(S, D, 'C1', n)}, y={_eng(S, D, 'y', n)}, terrain={_terrain(S, D)}")
    steps = f"{D.choice([1, 2, 5, 0, -1])}, " if fn == "run_strides" else ""
    rec = ", record=True" if fn == "run_strides" and D.p(0.5) else ""
    S.call = f"{fn}({a}, {steps}{kw}{rec})"
    return S


GENERATORS = {
    "apex_map": gen_apex_map, "batch_apex_map": gen_batch, "stance_law": gen_stance_law,
    "law_call": gen_law_call, "law_predict": gen_law_predict, "deadbeat": gen_deadbeat,
    "fixed_point": gen_fixed_point, "stability": gen_stability, "terrain": gen_terrain,
    "csv_file": gen_csv_file, "units": gen_units, "campaign": gen_campaign,
    "engine": gen_engine,
}
#: share of worker time per entry in the random loop
SHARES = {"apex_map": 0.22, "batch_apex_map": 0.14, "stance_law": 0.06, "law_call": 0.04,
          "law_predict": 0.04, "deadbeat": 0.10, "fixed_point": 0.08, "stability": 0.08,
          "terrain": 0.09, "csv_file": 0.05, "units": 0.03, "campaign": 0.07,
          "engine": 0.08}
#: hypothesis examples per round and entry (the hypothesis worker cycles the entries)
HYPO_ROUND = {"apex_map": 200, "batch_apex_map": 100, "stance_law": 100, "law_call": 100,
              "law_predict": 100, "deadbeat": 10, "fixed_point": 10, "stability": 20,
              "terrain": 100, "csv_file": 30, "units": 200, "campaign": 50, "engine": 50}


# ----------------------------------------------------------------------------- checks
def nonfinite_paths(obj, path="", out=None, depth=0):
    """Paths of every non-finite number inside ``obj`` (dataclasses, dicts, sequences, arrays)."""
    if out is None:
        out = []
    if depth > 6 or obj is None or isinstance(obj, (str, bytes, bool)):
        return out
    if isinstance(obj, (float, np.floating, complex, np.complexfloating)):
        if not np.isfinite(obj):
            out.append(f"{path}={obj!r}")
    elif isinstance(obj, (int, np.integer)):
        pass
    elif isinstance(obj, np.ndarray):
        if obj.dtype.kind in "fc" and not np.all(np.isfinite(obj)):
            bad = obj[~np.isfinite(obj)].ravel()
            out.append(f"{path}[{bad.size}/{obj.size} non-finite, e.g. {bad[0]!r}]")
    elif is_dataclass(obj) and not isinstance(obj, type):
        for f in fields(obj):
            nonfinite_paths(getattr(obj, f.name), f"{path}.{f.name}", out, depth + 1)
    elif isinstance(obj, dict):
        for k, v in obj.items():
            nonfinite_paths(v, f"{path}[{k!r}]", out, depth + 1)
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            nonfinite_paths(v, f"{path}[{i}]", out, depth + 1)
    return out


def _failure_ok(code) -> bool:
    from mdslip_core import Failure
    try:
        Failure(int(code))
        return True
    except (ValueError, TypeError):
        return False


def check_stride(res, S: Spec, ns):
    from mdslip_core.state import StrideResult
    if not isinstance(res, StrideResult):
        return "bad", [f"returned {type(res).__name__}"]
    if not _failure_ok(res.failure):
        return "bad", [f"failure={res.failure!r} is not a Failure code"]
    if bool(res.ok) != (int(res.failure) == 0):
        return "bad", [f"ok={res.ok} but failure={res.failure!r}"]
    if not res.ok:
        return "failure", []
    bad = nonfinite_paths(res, "res")
    return ("nonfinite", bad) if bad else ("clean", [])


def check_batch(res, S: Spec, ns):
    fail = np.asarray(res.failure)
    if not all(_failure_ok(c) for c in np.unique(fail)):
        return "bad", [f"failure codes {np.unique(fail).tolist()}"]
    good = fail == 0
    bad = []
    for name in ("z", "ydot", "y", "t_stance", "t_flight_down", "t_flight_up"):
        v = np.asarray(getattr(res, name))
        if v.shape != fail.shape:
            bad.append(f"res.{name}.shape={v.shape} != {fail.shape}")
        elif np.any(good & ~np.isfinite(v)):
            bad.append(f"res.{name}[ok]={v[good & ~np.isfinite(v)][0]!r}")
    for grp in ("touchdown", "liftoff", "work"):
        for key, v in getattr(res, grp).items():
            v = np.asarray(v)
            if v.shape == fail.shape and np.any(good & ~np.isfinite(v)):
                bad.append(f"res.{grp}[{key!r}][ok]={v[good & ~np.isfinite(v)][0]!r}")
    for i, v in enumerate(res.toe):
        v = np.asarray(v)
        if v.shape == fail.shape and np.any(good & ~np.isfinite(v)):
            bad.append(f"res.toe[{i}][ok]={v[good & ~np.isfinite(v)][0]!r}")
    if bad:
        return "nonfinite", bad
    return ("clean", []) if np.all(good) else ("failure", [])


def check_law(law, S: Spec, ns):
    fail = getattr(law, "failure", None)
    if fail is None or not _failure_ok(fail):
        return "bad", [f"law.failure={fail!r}"]
    if int(fail):
        return "failure", []
    vals = {"t_liftoff": law.t_liftoff}
    for n in ("A0", "A1", "B0", "B1", "C0", "C1", "tau0", "t_f"):
        if hasattr(law, n):
            vals[n] = getattr(law, n)
    bad = nonfinite_paths(vals, "law")
    if not bad and not law.t_liftoff > 0:
        bad.append(f"law.t_liftoff={law.t_liftoff!r} <= 0")
    return ("nonfinite", bad) if bad else ("clean", [])


def check_values(out, S: Spec, ns):
    bad = nonfinite_paths(out, "out")
    return ("nonfinite", bad) if bad else ("clean", [])


def check_plan(plan, S: Spec, ns):
    if not plan.ok:
        bad = nonfinite_paths(plan.predicted, "plan.predicted") if plan.predicted else []
        return ("nonfinite", bad) if bad else ("failure", [])
    bad = nonfinite_paths(plan, "plan")
    return ("nonfinite", bad) if bad else ("clean", [])


def check_fixed_point(fp, S: Spec, ns):
    if not fp.ok:
        return "failure", []
    bad = nonfinite_paths(fp, "fp")
    return ("nonfinite", bad) if bad else ("clean", [])


def check_stability(out, S: Spec, ns):
    fn = S.meta["fn"]
    if fn == "stability_at" and out is None:
        return "failure", []
    if fn in ("stability_at", "gait_stability"):
        bad = nonfinite_paths({"jac": out.jacobian, "eig": out.eigenvalues, "rho": out.rho},
                              "st")
        return ("nonfinite", bad) if bad else ("clean", [])
    if fn == "map_model":
        return "clean", []
    if fn == "stability_map":
        bad = nonfinite_paths({k: out[k] for k in ("z", "ydot")}, "map")
        return ("nonfinite", bad) if bad else ("clean", [])  # rho/theta nan = no gait
    if fn == "spectral_measure":
        bad = nonfinite_paths(out[0], "rho")
        return ("nonfinite", bad) if bad else ("clean", [])
    return check_values(out, S, ns)


def check_terrain(out, S: Spec, ns):
    zmin, zmax, res, period, mom, h = out
    bad = nonfinite_paths({"zmin": zmin, "zmax": zmax, "moments": mom, "height": h}, "t")
    if not (res > 0):  # inf allowed: constant profile (documented)
        bad.append(f"t.resolution={res!r} (must be > 0)")
    if period is not None and not (period > 0):
        bad.append(f"t.period={period!r}")
    if not bad and not (zmin <= zmax):
        bad.append(f"zmin={zmin!r} > zmax={zmax!r}")
    t = ns.get("t")
    if not bad and period is not None and not math.isfinite(period) and not (
            getattr(t, "outside", None) == "hold"):
        bad.append(f"t.period={period!r} (only hold CSV terrains are aperiodic)")
    return ("nonfinite", bad) if bad else ("clean", [])


def check_csv(t, S: Spec, ns):
    if S.meta.get("expect") == "error":
        return "bad", [f"accepted a malformed file ({S.meta.get('case')}): {t!r}"]
    bad = nonfinite_paths({"y": t.y, "z": t.z, "zmin": t.zmin, "zmax": t.zmax}, "t")
    if not (t.resolution > 0):
        bad.append(f"t.resolution={t.resolution!r}")
    return ("nonfinite", bad) if bad else ("clean", [])


def check_campaign(out, S: Spec, ns):
    outs = out if S.meta["twice"] else (out,)
    table = eval(S.render(S.meta["table"], False), ns)  # noqa: S307 - generated code
    for o in outs:
        if set(o) != set(table):
            return "bad", [f"result keys {sorted(o)} != table keys {sorted(table)}"]
        for k, v in table.items():
            if not np.array_equal(np.asarray(o[k]), np.asarray(v), equal_nan=True):
                return "bad", [f"column {k!r} changed"]
    return "clean", []


def check_engine(out, S: Spec, ns):
    """ok entries (failure == 0) must be all finite (nan marks a failed hopper)."""
    if S.meta["fn"] == "encode":  # params[2] = resolution, inf for a featureless terrain
        return check_values((out[0], np.delete(out[1], 2)), S, ns)
    fail = np.asarray(out.failure)
    if not all(_failure_ok(c) for c in np.unique(fail)):
        return "bad", [f"failure codes {np.unique(fail).tolist()}"]
    good = fail == 0
    bad = []
    values = out._asdict() if hasattr(out, "_asdict") else dict(vars(out))
    values.pop("apexes", None)  # documented: nan after a failure
    for name, v in values.items():
        v = np.asarray(v)
        # documented: t_f is nan for a passive stance (tau0 == 0)
        sel = good & (np.asarray(values["tau0"]) != 0.0) if name == "t_f" else good
        if v.dtype.kind == "f" and v.shape == good.shape and np.any(~np.isfinite(v[sel])):
            bad.append(f"out.{name}[ok]={v[sel][~np.isfinite(v[sel])].ravel()[0]!r}")
    if bad:
        return "nonfinite", bad
    return ("clean", []) if np.all(good) else ("failure", [])


CHECKS = {
    "apex_map": check_stride, "batch_apex_map": check_batch, "stance_law": check_law,
    "law_call": check_values, "law_predict": check_values, "deadbeat": check_plan,
    "fixed_point": check_fixed_point, "stability": check_stability, "terrain": check_terrain,
    "csv_file": check_csv, "units": check_values, "campaign": check_campaign,
    "engine": check_engine, "adhoc": check_values,
}


# ----------------------------------------------------------------------------- execution
class CallTimeout(BaseException):
    """Raised by SIGALRM inside a call that exceeds TIMEOUT (BaseException: not swallowed
    by ``except Exception`` in the code under test)."""


def _on_alarm(signum, frame):
    raise CallTimeout()


def _core_loc(filename: str) -> str | None:
    i = filename.rfind(os.sep + "mdslip_core" + os.sep)
    return filename[i + 1:] if i >= 0 else None


def core_frame_of_tb(tb) -> tuple[str | None, str | None, str]:
    """(innermost mdslip_core 'file:line', its function, innermost frame overall)."""
    frames = traceback.extract_tb(tb)
    core, func = None, None
    for fr in frames:
        loc = _core_loc(fr.filename)
        if loc:
            core, func = f"{loc}:{fr.lineno}", fr.name
    last = frames[-1] if frames else None
    inner = f"{last.filename}:{last.lineno} ({last.name})" if last else "?"
    return core, func, inner


def _deliberate_valueerror(exc, tb) -> bool:
    from mdslip_core.terrain.sampled import TerrainFileError
    if isinstance(exc, TerrainFileError):
        return True
    frames = traceback.extract_tb(tb)
    if not frames:
        return False
    last = frames[-1]
    if not _core_loc(last.filename):
        return False
    return _source_line(last.filename, last.lineno).startswith("raise")


_SOURCE: dict = {}


def _source_line(filename: str, lineno: int) -> str:
    """Line ``lineno`` of ``filename`` as the file was when first read (editing the tree
    during a long run must not shift the lines the classifier looks at)."""
    if filename not in _SOURCE:
        _SOURCE[filename] = linecache.getlines(filename)
    lines = _SOURCE[filename]
    return lines[lineno - 1].strip() if 0 < lineno <= len(lines) else ""


def snapshot_sources():
    """Read every loaded mdslip_core module's source now (see :func:`_source_line`)."""
    for mod in list(sys.modules.values()):
        fn = getattr(mod, "__file__", None) or ""
        if _core_loc(fn) and fn.endswith(".py"):
            _source_line(fn, 1)


@dataclass
class Record:
    entry: str
    kind: str            # clean | failure | valueerror | crash
    sig: str | None      # crash signature
    detail: str          # message / non-finite paths
    code: str            # reproducer
    seconds: float
    warns: list          # [(category, core loc, message)]
    finite_in: bool
    lines: str | None = None  # for hangs: core file:line where the alarm fired


def execute(S: Spec, timeout: float = TIMEOUT) -> Record:
    """Run one spec: per-call alarm, warning capture, classification."""
    base = base_namespace()
    ns = dict(base)
    warns: list = []

    def hook(message, category, filename, lineno, file=None, line=None):
        loc = None
        f = sys._getframe(1)
        while f is not None:
            loc = _core_loc(f.f_code.co_filename)
            if loc:
                loc = f"{loc}:{f.f_lineno}"
                break
            f = f.f_back
        if loc is None:
            loc = f"{filename}:{lineno}"
        warns.append((category.__name__, loc, str(message)[:160]))

    timeout *= S.meta.get("budget", 1)  # calls that do several cells of work get more time
    setup = S.render(S.setup, False)
    call = S.render(S.call, False)
    code = S.code()
    old = signal.signal(signal.SIGALRM, _on_alarm)
    out, exc, tb = None, None, None
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = hook
        try:
            # repeating: an alarm swallowed by a gc callback ("Exception ignored in ...",
            # seen once inside hypothesis) is re-raised one second later
            signal.setitimer(signal.ITIMER_REAL, timeout, 1.0)
            try:
                if setup:
                    exec(setup, ns)  # noqa: S102 - generated code
                out = eval(call, ns)  # noqa: S307
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)
        except (KeyboardInterrupt, SystemExit):
            raise
        except BaseException as e:  # noqa: BLE001 - classification is the point
            exc, tb = e, e.__traceback__
    dt = time.perf_counter() - t0
    signal.signal(signal.SIGALRM, old)
    _cleanup(ns)
    finite_in = S.finite_inputs()
    if exc is not None:
        core, func, inner = core_frame_of_tb(tb)
        if isinstance(exc, CallTimeout):
            sig = f"Timeout(>{timeout:g}s) @ {core.rsplit(':', 1)[0] if core else '?'}:{func}"
            return Record(S.entry, "crash", sig, f"hung; alarm in {inner}", code, dt, warns,
                          finite_in, core)
        if isinstance(exc, ValueError) and _deliberate_valueerror(exc, tb):
            if S.entry == "csv_file":
                msg_problem = _csv_message_problem(str(exc), S, ns)
                if msg_problem:
                    return Record(S.entry, "crash", f"BadRefusal({msg_problem}) @ {core}",
                                  str(exc)[:300], code, dt, warns, finite_in)
            return Record(S.entry, "valueerror", None, str(exc)[:300], code, dt, warns,
                          finite_in)
        name = type(exc).__name__
        mod = type(exc).__module__
        if mod not in ("builtins",):
            name = f"{mod}.{name}"
        if isinstance(exc, ValueError):
            name = f"ValueError(accidental: {str(exc)[:40]})" if mod == "builtins" else \
                f"{name}(accidental)"
        sig = f"{name} @ {core or '<no core frame>'}"
        return Record(S.entry, "crash", sig, f"{type(exc).__name__}: {str(exc)[:300]} "
                      f"[innermost {inner}]", code, dt, warns, finite_in)
    try:
        kind, problems = CHECKS[S.entry](out, S, ns)
    except (KeyboardInterrupt, SystemExit):
        raise
    except BaseException as e:  # noqa: BLE001 - the result object itself misbehaves
        core, func, inner = core_frame_of_tb(e.__traceback__)
        return Record(S.entry, "crash", f"ResultAccess:{type(e).__name__} @ {core}",
                      f"{type(e).__name__}: {e} [innermost {inner}]", code, dt, warns,
                      finite_in)
    if kind in ("clean", "failure"):
        return Record(S.entry, kind, None, "", code, dt, warns, finite_in)
    field_ = re.sub(r"\[\d+\]|=.*|\[\d+/\d+.*", "", problems[0]) if problems else "?"
    tag = "NonFinite" if kind == "nonfinite" else "BadResult"
    sub = S.meta.get("model") or S.meta.get("fn") or S.meta.get("kind") or ""
    sig = f"{tag}[{field_}] @ {S.entry}{'[' + sub + ']' if sub else ''}" + (
        "" if finite_in else " (non-finite input)")
    return Record(S.entry, "crash", sig, "; ".join(problems)[:300], code, dt, warns, finite_in)


def _cleanup(ns):
    for key in ("_p", "_d"):
        p = ns.get(key)
        if isinstance(p, str) and p.startswith(tempfile.gettempdir()):
            d = p if os.path.isdir(p) else os.path.dirname(p)
            if d != tempfile.gettempdir() and os.path.basename(d).startswith("tmp"):
                shutil.rmtree(d, ignore_errors=True)


def _csv_message_problem(msg: str, S: Spec, ns) -> str | None:
    """A from_file refusal must name the file, and the defect's line when there is one."""
    path = ns.get("_p", "")
    if S.meta.get("case") is None:
        return None
    if path not in msg:
        return "file not named"
    line = S.meta.get("line")
    if S.meta.get("expect") == "ok" and not S.meta.get("periodic"):
        return "valid file refused"
    if line is not None and f"{path}:{line}:" not in msg:
        m = re.search(re.escape(path) + r":(\d+)", msg)
        return f"line {m.group(1)} named, defect on line {line}" if m else \
            f"no line named (defect on line {line})"
    return None


# ----------------------------------------------------------------------------- stats
class Stats:
    """Per-entry outcome counts, crash signatures and leaked warnings (JSON-able)."""

    def __init__(self):
        self.counts = collections.defaultdict(collections.Counter)
        self.sigs: dict = {}
        self.warns: dict = {}
        self.calls_with_warning = collections.Counter()
        self.seconds = collections.Counter()
        self.source = collections.Counter()

    def add(self, r: Record, source="random"):
        self.counts[r.entry][r.kind] += 1
        self.seconds[r.entry] += r.seconds
        self.source[source] += 1
        if r.sig:
            s = self.sigs.setdefault(r.sig, {"count": 0, "entries": collections.Counter(),
                                             "code": r.code, "detail": r.detail,
                                             "finite_in_count": 0, "lines": collections.Counter(),
                                             "max_seconds": 0.0})
            s["count"] += 1
            s["entries"][r.entry] += 1
            s["finite_in_count"] += r.finite_in
            s["max_seconds"] = max(s["max_seconds"], r.seconds)
            if r.lines:
                s["lines"][r.lines] += 1
            if r.finite_in and not s.get("finite_code"):
                s["finite_code"] = r.code
            if len(r.code) < len(s["code"]):
                s["code"], s["detail"] = r.code, r.detail
        if r.warns:
            returned = r.kind in ("clean", "failure")
            if returned and any(w[0] == "RuntimeWarning" for w in r.warns):
                self.calls_with_warning[r.entry] += 1
            seen = set()
            for cat, loc, msg in r.warns:
                key = f"{cat} @ {loc} | {re.sub(r'[0-9.e+-]{4,}', '#', msg)[:70]}"
                w = self.warns.setdefault(key, {"count": 0, "calls": 0, "returned_calls": 0,
                                                "entries": collections.Counter(),
                                                "code": r.code, "kinds": collections.Counter()})
                w["count"] += 1
                if key not in seen:
                    seen.add(key)
                    w["calls"] += 1
                    w["returned_calls"] += returned
                    w["entries"][r.entry] += 1
                    w["kinds"][r.kind] += 1
                    if len(r.code) < len(w["code"]):
                        w["code"] = r.code

    def to_json(self) -> dict:
        return {"counts": {k: dict(v) for k, v in self.counts.items()},
                "sigs": {k: {**v, "entries": dict(v["entries"]), "lines": dict(v["lines"])}
                         for k, v in self.sigs.items()},
                "warns": {k: {**v, "entries": dict(v["entries"]), "kinds": dict(v["kinds"])}
                          for k, v in self.warns.items()},
                "calls_with_warning": dict(self.calls_with_warning),
                "seconds": dict(self.seconds), "source": dict(self.source)}


def merge(parts: list[dict]) -> dict:
    """Merge worker JSON stats."""
    out = {"counts": {}, "sigs": {}, "warns": {}, "calls_with_warning": {}, "seconds": {},
           "source": {}}
    for p in parts:
        for e, c in p["counts"].items():
            d = out["counts"].setdefault(e, {})
            for k, v in c.items():
                d[k] = d.get(k, 0) + v
        for key in ("calls_with_warning", "seconds", "source"):
            for e, v in p.get(key, {}).items():
                out[key][e] = out[key].get(e, 0) + v
        for grp in ("sigs", "warns"):
            for k, v in p[grp].items():
                if k not in out[grp]:
                    out[grp][k] = json.loads(json.dumps(v))
                    continue
                m = out[grp][k]
                for f_ in ("count", "calls", "returned_calls", "finite_in_count"):
                    if f_ in v:
                        m[f_] = m.get(f_, 0) + v[f_]
                if "max_seconds" in v:
                    m["max_seconds"] = max(m["max_seconds"], v["max_seconds"])
                for f_ in ("entries", "lines", "kinds"):
                    if f_ in v:
                        for a, b in v[f_].items():
                            m[f_][a] = m[f_].get(a, 0) + b
                if len(v["code"]) < len(m["code"]):
                    m["code"] = v["code"]
                    if "detail" in v:
                        m["detail"] = v["detail"]
                if v.get("finite_code") and not m.get("finite_code"):
                    m["finite_code"] = v["finite_code"]
    return out


# ----------------------------------------------------------------------------- loops
def one_call(entry: str, rng: random.Random) -> Record:
    """Generate (plain random loop) and execute one call of ``entry``."""
    mode = rng.choices(["box", "one", "all"], [0.4, 0.35, 0.25])[0]
    S = GENERATORS[entry](RandomDraw(rng, mode))
    return execute(S)


MODE_WEIGHTS = (0.4, 0.35, 0.25)  #: random loop: P(box), P(one hostile float), P(all hostile)


def random_loop(stats: Stats, n_calls: int | None, deadline: float | None, rng,
                heartbeat=None, flush=None, entries=None, mode_weights=None):
    """Time-share the entries by :data:`SHARES` until ``n_calls`` or ``deadline``."""
    mode_weights = mode_weights or MODE_WEIGHTS
    entries = list(entries or GENERATORS)
    spent = {e: 1e-6 for e in entries}
    n = 0
    last = time.time()
    while (n_calls is None or n < n_calls) and (deadline is None or time.time() < deadline):
        e = min(entries, key=lambda x: spent[x] / SHARES[x])
        mode = rng.choices(["box", "one", "all"], mode_weights)[0]
        try:
            S = GENERATORS[e](RandomDraw(rng, mode))
        except Exception as exc:  # noqa: BLE001 - a generator bug must not stop the run
            stats.counts[e]["generator_error"] += 1
            spent[e] += 0.001
            print(f"generator error in {e}: {exc!r}", file=sys.stderr)
            continue
        if heartbeat:
            heartbeat(S)
        r = execute(S)
        spent[e] += max(r.seconds, 1e-4)
        stats.add(r, "random")
        n += 1
        if flush and time.time() - last > 5:
            flush()
            last = time.time()
    return n


def hypothesis_test(entry: str, stats: Stats | None = None, max_examples: int = 100,
                    raise_on_crash: bool = False, heartbeat=None, derandomize: bool = False):
    """A ``hypothesis`` test function for ``entry`` (call it to run).  With
    ``raise_on_crash`` (the pytest form) a crash, or a RuntimeWarning escaping a call that
    returned normally, fails the test, so hypothesis shrinks it."""
    from hypothesis import HealthCheck, Phase, given, settings
    from hypothesis import strategies as st

    phases = [Phase.explicit, Phase.generate] + ([Phase.shrink] if raise_on_crash else [])

    @settings(max_examples=max_examples, deadline=None, derandomize=derandomize,
              database=None, suppress_health_check=list(HealthCheck), phases=phases)
    @given(st.data())
    def test(data):
        S = GENERATORS[entry](HypoDraw(data))
        if heartbeat:
            heartbeat(S)
        r = execute(S)
        if stats is not None:
            stats.add(r, "hypothesis")
        if raise_on_crash and r.kind == "crash":
            raise AssertionError(f"{r.sig}\n{r.detail}\nreproducer:\n{r.code}")
        leaked = [w for w in r.warns if w[0] == "RuntimeWarning"]
        if raise_on_crash and r.kind in ("clean", "failure") and leaked:
            raise AssertionError(f"warning from a normal return: {leaked[0]}\n{r.code}")

    test.__name__ = f"test_fuzz_{entry}"
    return test


def hypothesis_loop(stats: Stats, deadline: float, heartbeat=None, flush=None):
    n_round = 0
    while time.time() < deadline:
        for e, n in HYPO_ROUND.items():
            if time.time() >= deadline:
                break
            try:
                hypothesis_test(e, stats, n, heartbeat=heartbeat)()
            except Exception as exc:  # noqa: BLE001
                stats.counts[e]["generator_error"] += 1
                print(f"hypothesis error in {e}: {exc!r}", file=sys.stderr)
            if flush:
                flush()
        n_round += 1


def fixed_csv_cases(stats: Stats):
    """Every fixed malformed-file case once (deterministic)."""
    for name in sorted(CSV_CASES):
        class _Fixed(RandomDraw):
            def p(self, prob, _first=[True]):  # noqa: B006 - pick the fixed branch once
                if _first[0]:
                    _first[0] = False
                    return True
                return False

            def choice(self, seq, _name=name, _done=[False]):  # noqa: B006
                seq = list(seq)
                if not _done[0] and _name in seq:
                    _done[0] = True
                    return _name
                return "hold" if "hold" in seq else seq[0]
        S = gen_csv_file(_Fixed(random.Random(0), "box"))
        stats.add(execute(S), "fixed")


# ----------------------------------------------------------------------------- campaign
def _worker(wid: int, kind: str, seconds: float, seed: int, out_dir: str, beat, cur):
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    try:
        import resource
        resource.setrlimit(resource.RLIMIT_AS, (6 << 30, 6 << 30))
    except (ImportError, ValueError, OSError):
        pass
    stats = Stats()
    path = os.path.join(out_dir, f"worker_{wid}_{seed}.json")

    def flush():
        tmp = path + ".tmp"
        with open(tmp, "w") as fh:
            json.dump(stats.to_json(), fh)
        os.replace(tmp, path)

    def heartbeat(S):
        beat.value = time.time()
        b = (S.entry + "\n" + S.code())[:65000].encode("utf-8", "replace")
        cur.value = b

    deadline = time.time() + seconds
    base_namespace()
    if kind == "hypothesis":
        hypothesis_loop(stats, deadline, heartbeat, flush)
    else:
        if wid == 0 and seed < 1000:
            fixed_csv_cases(stats)
        random_loop(stats, None, deadline, random.Random(seed), heartbeat, flush)
    flush()
    beat.value = -1.0


def main(n_calls: int | None = 2000, *, minutes: float | None = None, workers: int = 1,
         out_dir: str = os.path.join(tempfile.gettempdir(), "mdslip_fuzz"), seed: int | None = None,
         box_only: bool = False) -> dict:
    """Run the campaign and return merged stats (also written to ``out_dir/merged.json``).

    ``workers == 1``: ``n_calls`` random-loop calls in this process (plus the fixed CSV
    cases), no watchdog - the form for benchmarks.  ``workers > 1``: for ``minutes``,
    worker processes (one runs ``hypothesis``, the others the random loop) under a
    watchdog that kills a worker stuck > HARD_TIMEOUT s in C code and records it.
    """
    os.makedirs(out_dir, exist_ok=True)
    seed = random.randrange(1 << 30) if seed is None else seed
    if workers == 1:
        global BENIGN_ONLY
        BENIGN_ONLY = box_only
        stats = Stats()
        t0 = time.time()
        meta = {"seed": seed, "n_calls": n_calls, "minutes": minutes, "box_only": box_only,
                "started": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime(t0))}

        def dump(partial=True):  # partial stats every few seconds: a long run can be cut
            res = {**stats.to_json(), "meta": {**meta, "partial": partial,
                                               "elapsed_s": round(time.time() - t0, 1)}}
            tmp = os.path.join(out_dir, "merged.json.tmp")
            with open(tmp, "w") as fh:
                json.dump(res, fh, indent=1)
            os.replace(tmp, os.path.join(out_dir, "merged.json"))
            return res

        if not box_only:
            fixed_csv_cases(stats)
        dl = None if minutes is None else time.time() + 60 * minutes
        random_loop(stats, n_calls, dl, random.Random(seed), flush=dump,
                    mode_weights=(1.0, 0.0, 0.0) if box_only else None)
        return dump(partial=False)
    import multiprocessing as mp
    ctx = mp.get_context("spawn")
    seconds = 60 * (minutes or 10)
    end = time.time() + seconds
    hard: list = []
    procs = {}

    def start(wid, kind, s):
        beat, cur = ctx.Value("d", time.time()), ctx.Array("c", 65536)
        p = ctx.Process(target=_worker, args=(wid, kind, max(end - time.time(), 1), s,
                                              out_dir, beat, cur), daemon=True)
        p.start()
        procs[wid] = (p, beat, cur, kind)

    for w in range(workers):
        start(w, "hypothesis" if w == workers - 1 else "random", seed + 7919 * w)
    restarts = 0
    while procs:
        time.sleep(2)
        for wid, (p, beat, cur, kind) in list(procs.items()):
            if not p.is_alive():
                del procs[wid]
                continue
            if beat.value > 0 and time.time() - beat.value > HARD_TIMEOUT:
                text = cur.value.decode("utf-8", "replace")
                hard.append({"worker": wid, "kind": kind, "stuck_seconds": time.time() - beat.value,
                             "entry": text.split("\n", 1)[0], "code": text.split("\n", 1)[-1]})
                os.kill(p.pid, signal.SIGKILL)
                p.join()
                del procs[wid]
                restarts += 1
                if time.time() < end - 10:
                    start(wid, kind, seed + 7919 * wid + 104729 * restarts)
        with open(os.path.join(out_dir, "hard_hangs.json"), "w") as fh:
            json.dump(hard, fh, indent=1)
    parts = []
    for fn in sorted(os.listdir(out_dir)):
        if fn.startswith("worker_") and fn.endswith(".json"):
            with open(os.path.join(out_dir, fn)) as fh:
                parts.append(json.load(fh))
    res = merge(parts)
    res["hard_hangs"] = hard
    with open(os.path.join(out_dir, "merged.json"), "w") as fh:
        json.dump(res, fh, indent=1)
    return res


# ----------------------------------------------------------------------------- minimiser
def reproduce(code: str, entry: str = "adhoc", meta: dict | None = None,
              timeout: float = TIMEOUT) -> Record:
    """Execute a reproducer string (setup lines, then the call on the last line) and
    classify it; ``entry`` picks the checker (``adhoc``: finiteness of the return value)."""
    lines = code.strip().split("\n")
    S = Spec(entry, "\n".join(lines[:-1]), lines[-1], [], dict(meta or {}))
    return execute(S, timeout)


def minimise(S: Spec, sig: str, timeout: float = TIMEOUT, rounds: int = 2) -> Spec:
    """Greedy slot simplification: replace each float slot by its NICE value (then by a
    rounded value) while the crash signature stays the same."""
    def same(cand):
        return execute(cand, timeout).sig == sig

    for _ in range(rounds):
        changed = False
        for i, (name, v) in enumerate(S.slots):
            for new in (NICE.get(name, 0.0), _round3(v)):
                if new is None or fmt(new) == fmt(v):
                    continue
                cand = Spec(S.entry, S.setup, S.call, [list(s) for s in S.slots], S.meta)
                cand.slots[i][1] = new
                if same(cand):
                    S, v, changed = cand, new, True
                    break
        if not changed:
            break
    return S


def _round3(v):
    if isinstance(v, float) and math.isfinite(v) and v != 0.0:
        return float(f"{v:.3g}")
    return None


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--calls", type=int, default=None)
    ap.add_argument("--minutes", type=float, default=None)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--out", default=os.path.join(tempfile.gettempdir(), "mdslip_fuzz"))
    ap.add_argument("--seed", type=int, default=None)
    ap.add_argument("--box-only", action="store_true",
                    help="every float from the box, benign terrains (workers=1)")
    a = ap.parse_args()
    r = main(a.calls, minutes=a.minutes, workers=a.workers, out_dir=a.out, seed=a.seed,
             box_only=a.box_only)
    tot = collections.Counter()
    for e, c in sorted(r["counts"].items()):
        print(f"{e:16s} {sum(c.values()):7d} {dict(c)}")
        tot.update(c)
    print("total", sum(tot.values()), dict(tot), "signatures:", len(r["sigs"]))
