"""Analysis on the apex return map: fixed points (eq 37), Jacobians and stability
(eqs 38-42), the eq 43 optimisation, and the deadbeat planner (Sect. 5.2)."""
