"""Independent reference integrations used by the tests (not used by the library)."""
import math

import numpy as np
from scipy.integrate import solve_ivp


def integrate_law(k, c, td, law, t_end, rtol=1e-13, atol=1e-14):
    """Integrate eqs 11-12 with (dr_act, tau) = law(t, state) evaluated on the state.

    Terminal event: leg force k(1 + dr_act - r) - c rdot returning to zero (eq 33).
    """

    def rhs(t, x):
        r, th, rd, thd = x
        dr_act, tau = law(t, x)
        return [rd, thd, r * thd**2 + k * (1 - r + dr_act) - np.cos(th) - c * rd,
                (np.sin(th) - 2 * rd * thd) / r + tau / r**2]

    def force(t, x):
        return k * (1 + law(t, x)[0] - x[0]) - c * x[2]

    force.terminal, force.direction = True, -1
    x0 = [td.r, td.theta, td.rdot, td.thetadot]
    return solve_ivp(rhs, (0, t_end), x0, method="DOP853", rtol=rtol, atol=atol,
                     events=force, dense_output=True)


def unilateral_stance(law, mu, t_end=3.0):
    """First contact event of the stance under ``law`` from its touchdown, integrated in
    Cartesian body coordinates (toe at the origin, flat ground): 'liftoff' (F = 0),
    'slip' (|T| = mu N) or 'open' (N = 0), with its time; the events' times too."""
    td = law.touchdown
    s, c = math.sin(td.theta), math.cos(td.theta)
    x0 = [-s, c, -td.rdot * s - c * td.thetadot, td.rdot * c - s * td.thetadot]

    def polar(x):
        y, z, yd, zd = x
        r = math.hypot(y, z)
        th = math.atan2(-y, z)
        ur = (-math.sin(th), math.cos(th))
        rd = yd * ur[0] + zd * ur[1]
        thd = (yd * -math.cos(th) + zd * -math.sin(th)) / r
        return r, th, rd, thd

    def ground(t, x):
        r, th, rd, thd = polar(x)
        dr_act, tau = law(float(t), (r, th, rd, thd))
        f = law.k * (1.0 + dr_act - r) - law.c * rd
        gy = -f * math.sin(th) - tau / r * math.cos(th)
        gz = f * math.cos(th) - tau / r * math.sin(th)
        return f, gy, gz

    def rhs(t, x):
        _, gy, gz = ground(t, x)
        return [x[2], x[3], gy, gz - 1.0]

    def liftoff(t, x):
        return ground(t, x)[0]

    def slip(t, x):
        _, gy, gz = ground(t, x)
        return mu * gz - abs(gy)

    def opens(t, x):
        return ground(t, x)[2]

    events = (liftoff, slip, opens)
    for ev in events:
        ev.terminal, ev.direction = False, -1
    t0 = 1e-6 * law.t_liftoff  # G(0) = 0: start just inside the stance
    x_start = solve_ivp(rhs, (0.0, t0), x0, rtol=1e-12, atol=1e-13).y[:, -1]
    sol = solve_ivp(rhs, (t0, t_end), x_start, method="DOP853", rtol=1e-11, atol=1e-12,
                    events=events)
    times = [ev[0] if ev.size else math.inf for ev in sol.t_events]
    t_lift = times[0]
    first = "liftoff"
    if times[1] < t_lift - 1e-6 or slip(t0, x_start) < 0.0:
        first = "slip"
    if times[2] < min(times[1], t_lift - 1e-6):
        first = "open"
    return first, times
