"""Test oracle: the springs-only synthesis's program solved by SLSQP over the family's null-space coordinates
(a local method on the smallest eigenvalue, which is not smooth where two eigenvalues meet), as the product
solved it before its semidefinite program (`mechsyn.synthesis.stable_states._spring_solve`)."""

from __future__ import annotations

import numpy as np

from mechsyn.synthesis.stable_states import Family, Request


def spring_solve(fam: Family, req: Request, objective: np.ndarray | None, z0: np.ndarray):
    """max t (or max objective . z with t >= margin) over z = zp + N y within the bounds, by SLSQP from z0;
    (z, smallest eigenvalue at the targets, iterations): `_spring_solve`'s interface."""
    from scipy.optimize import minimize

    N, Hs = fam.N, fam.Hs
    d = N.shape[1]
    klo, khi = req.stiffness
    llo, lhi = req.free_length
    scale = max(abs(khi), 1.0)

    def z_of(x):
        return fam.zp + N @ x[:d]

    def lam(x):
        z = z_of(x)
        return np.linalg.eigvalsh(np.einsum("c,ncjk->njk", z, Hs) + fam.Hb)[:, 0]

    cons = [
        {"type": "ineq", "fun": lambda x: np.concatenate([z_of(x)[:3] - klo, khi - z_of(x)[:3]]) / scale},
        {
            "type": "ineq",
            "fun": lambda x: np.concatenate([z_of(x)[3:] - llo * z_of(x)[:3], lhi * z_of(x)[:3] - z_of(x)[3:]]) / scale,
        },
    ]
    if objective is None:
        cons.append({"type": "ineq", "fun": lambda x: (lam(x) - x[d]) / scale})
        fun = lambda x: -x[d] / scale  # noqa: E731
    else:
        cons.append({"type": "ineq", "fun": lambda x: (lam(x) - req.margin) / scale})
        fun = lambda x: -float(objective @ z_of(x)) / scale  # noqa: E731
    y0 = np.linalg.lstsq(N, z0 - fam.zp, rcond=None)[0] if d else np.zeros(0)
    x0 = np.append(y0, float(np.min(lam(np.append(y0, 0.0)))))
    res = minimize(fun, x0, method="SLSQP", constraints=cons, options={"maxiter": 500, "ftol": 1e-14})
    z = z_of(res.x)
    return z, float(np.min(lam(res.x))), res.nit
