"""Test oracle: the moment about a collapsed spring's joint written out from the springs' forces (the formula the
core's collapse-coordinate system replaced): h = sum f_j rho_j x a_j, F = -sum f_j d_j, f_j = k_j (1 - L_j / l_j)."""

from __future__ import annotations

import numpy as np

from mechsyn.model.spring_rpr import SpringRPRModel

_OTHERS = np.array([[1, 2], [0, 2], [0, 1]])


def _moments(
    a: np.ndarray, dp: np.ndarray, k: np.ndarray, L: np.ndarray, c: np.ndarray, s: np.ndarray, slope: bool
) -> tuple[np.ndarray, ...]:
    """(h, F_x, F_y[, dh/dphi]) from the other springs' a_j, P_j - P_leg (..., 2 others, 2 components), k_j,
    L_j (..., 2) and cos, sin of phi, all broadcasting together with the other springs on axis 1; the sums
    run over that axis (formulas in `moment_about_b`)."""
    rx, ry = c * dp[..., 0] - s * dp[..., 1], s * dp[..., 0] + c * dp[..., 1]
    dx, dy = a[..., 0] + rx, a[..., 1] + ry
    l = np.sqrt(dx * dx + dy * dy)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = k * (1.0 - L / l)
        cross = rx * a[..., 1] - ry * a[..., 0]
        out = np.sum(f * cross, axis=1), -np.sum(f * dx, axis=1), -np.sum(f * dy, axis=1)
        if not slope:
            return out
        dl = (dy * rx - dx * ry) / l  # d . perp(rho), perp(rho) = (-ry, rx)
        return (*out, np.sum(k * L / (l * l) * dl * cross - f * (rx * a[..., 0] + ry * a[..., 1]), axis=1))


def moment_about_b(
    model: SpringRPRModel, leg: np.ndarray, phi: np.ndarray, slope: bool = False
) -> tuple[np.ndarray, ...]:
    """Moment h (n,) about B_leg and force F (n, 2) of the other two springs, with B_leg = A_leg
    (module docstring); `leg` and `phi` broadcast together.  NaN where another spring collapses too.

    With `slope`, also dh/dphi (n,): d rho_j/dphi = perp(rho_j), so d(rho_j x a_j)/dphi = -rho_j . a_j,
    dl_j/dphi = d_j . perp(rho_j) / l_j and df_j/dphi = k_j L_j / l_j^2 dl_j/dphi."""
    leg = np.asarray(leg)
    j = _OTHERS[leg]  # (n, 2)
    a = model.base[leg][:, None, :] - model.base[j]  # (n, 2, 2)
    dp = model.platform[j] - model.platform[leg][:, None, :]
    h, fx, fy, *dh = _moments(
        a, dp, model.stiffness[j], model.free_length[j], np.cos(phi)[:, None], np.sin(phi)[:, None], slope
    )
    return (h, np.column_stack([fx, fy]), *dh)
