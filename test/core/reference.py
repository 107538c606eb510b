"""Independent reference integrations used by the tests (not used by the library)."""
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
