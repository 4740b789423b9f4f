"""Charts of the orientations around a target: rotation vectors, or Cayley's (pure functions).

Both charts are radial maps of the rotation vector ``r`` (axis times angle
``t = |r|`` of the rotation from the target): ``p = s(t) r / t``.

- ``"log"``: ``s(t) = t``, the log map itself. It covers the orientations
  less than pi from the target with the open ball ``|p| < pi``.
- ``"cayley"``: ``s(t) = 2 tan(t / 2)``, twice the Gibbs vector (the Cayley
  transform), equal to ``t`` to second order at the target. It covers the
  same orientations with all of R^3, so a field proved globally stable in
  the chart brings every orientation less than pi from the target home.

``W = J_l(r) rdot`` (:func:`~._quaternion.left_jacobian`) and ``pdot =
D(r) rdot`` with the radial map's Jacobian ``D = s'(t) u u^T + s(t) / t (I
- u u^T)``, ``u = r / t``.
"""

import numpy as np

from ._quaternion import (
    left_jacobian,
    left_jacobian_inverse,
    quaternion_conjugate,
    quaternion_exp,
    quaternion_log,
    quaternion_multiply,
)

__all__ = ["CHARTS", "chart_coordinates", "chart_velocities", "chart_orientations",
           "world_velocities"]

CHARTS = ("log", "cayley")
_SMALL = 1e-4  # angle (rad) below which the series are used


def _radial(angle, chart):
    """``(s(t) / t, s'(t))`` of the chart's radial map at angles ``t``."""
    if chart == "log":
        one = np.ones_like(angle)
        return one, one
    small = angle < _SMALL
    safe = np.where(small, 1.0, angle)
    ratio = np.where(small, 1.0 + angle**2 / 12.0, 2.0 * np.tan(0.5 * safe) / safe)
    slope = 1.0 / np.cos(0.5 * angle) ** 2
    return ratio, slope


def _radial_jacobian(r, chart, inverse=False):
    angle = np.linalg.norm(r, axis=-1)
    ratio, slope = _radial(angle, chart)
    u = r / np.where(angle < 1e-300, 1.0, angle)[..., None]
    uu = u[..., :, None] * u[..., None, :]
    if inverse:
        ratio, slope = 1.0 / ratio, 1.0 / slope
    return slope[..., None, None] * uu + ratio[..., None, None] * (np.eye(3) - uu)


def chart_coordinates(quaternions, target, chart="log"):
    """Chart coordinates ``p`` of orientations around ``target``; also returns ``r``.

    Returns
    -------
    p, r : ndarray of shape (..., 3)
        Chart coordinates and rotation vectors ``log(q * conj(target))``.
    """
    r = quaternion_log(quaternion_multiply(quaternions, quaternion_conjugate(target)))
    ratio, _ = _radial(np.linalg.norm(r, axis=-1), chart)
    return ratio[..., None] * r, r


def chart_orientations(p, target, chart="log"):
    """Orientations ``exp(r) * target`` of chart coordinates ``p`` (the inverse)."""
    p = np.asarray(p, dtype=float)
    if chart == "log":
        r = p
    else:  # |p| = 2 tan(t / 2)
        size = np.linalg.norm(p, axis=-1, keepdims=True)
        angle = 2.0 * np.arctan(0.5 * size)
        r = np.where(size < _SMALL, p * (1.0 - size**2 / 12.0),
                     p * angle / np.where(size < _SMALL, 1.0, size))
    return quaternion_multiply(quaternion_exp(r), target)


def chart_velocities(r, W, chart="log"):
    """``pdot = D(r) J_l(r)^-1 W``: the chart's velocity of angular velocity ``W``."""
    rdot = np.einsum("...ij,...j->...i", left_jacobian_inverse(r), W)
    if chart == "log":
        return rdot
    return np.einsum("...ij,...j->...i", _radial_jacobian(r, chart), rdot)


def world_velocities(r, pdot, chart="log"):
    """``W = J_l(r) D(r)^-1 pdot``: inverse of :func:`chart_velocities`."""
    if chart != "log":
        pdot = np.einsum("...ij,...j->...i", _radial_jacobian(r, chart, inverse=True), pdot)
    return np.einsum("...ij,...j->...i", left_jacobian(r), pdot)
