"""Which part of the rough-ground failures under mu comes from the terrain's slopes? (issue 19
report, docs/contact.md; REDUCED: 15 ICs with a feasible gait per model, 20 strides, T2-T7.)

Runs the Python reference map (``apex_map_reference``) at mu 0.8 twice: with N and T in the
local slope frame (the library's contact), and with the slope replaced by 0 (a level
foothold: N vertical, as on flat ground), by swapping ``models.hopper.ground_slope`` in
this process only.  Needs ``out/contact-quick/mu0.8/open_loop.npz`` (``mdslip campaign
--table 4 --quick --workers 1 --mu 0.8 --out out/contact-quick/mu0.8``).
Usage: ``./dev python benchmarks/contact_frame.py``.
"""
import numpy as np

import mdslip_core.models.hopper as H
from mdslip_core import Apex, paper_terrain
from mdslip_core.models import paper_model

d = np.load('out/contact-quick/mu0.8/open_loop.npz')
real = H.ground_slope


def level(terrain, y):
    return 0.0


rng = np.random.default_rng(0)
out = {}
for m, name in ((0, "SLIP"), (2, "MD-SLIP")):
    model = paper_model(name)
    sel = np.flatnonzero((d['model'] == m) & (d['terrain'] == 1) & np.isfinite(d['theta_td']))
    sel = rng.choice(sel, size=min(15, sel.size), replace=False)
    for frame in ("slope", "level"):
        H.ground_slope = real if frame == "slope" else level
        fails = []
        for t in range(2, 8):
            terr = paper_terrain(t)
            for i in sel:
                a = Apex(float(d['z0'][i]), float(d['ydot0'][i]), 0.0)
                ctrl = {n: float(d[n][i]) for n in model.controls}
                f = 0
                for _ in range(20):
                    r = model.apex_map_reference(a, float(d['theta_td'][i]), terrain=terr,
                                                 mu=0.8, **ctrl)
                    if not r.ok:
                        f = int(r.failure)
                        break
                    a = r.apex
                fails.append(f)
        fails = np.array(fails)
        out[(name, frame)] = (100 * np.mean(fails != 0), 100 * np.mean(fails == 9), len(fails))
        print(name, frame, 'failed %.0f %%, TOE_SLIP %.0f %% of %d runs' % out[(name, frame)],
              flush=True)
