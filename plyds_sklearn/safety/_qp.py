"""The safety filter's numerics: the barrier QP, its closed form, the escape term.

At a state ``x`` with policy velocity ``u_ref`` and obstacles ``j`` with
barriers ``h_j`` (safe where ``h_j >= 0``), the filtered velocity solves::

    minimise |u - u_ref|^2  subject to  grad h_j(x) . u >= -gamma h_j(x)  for all j.

``u = 0`` is feasible at every safe state (the right-hand sides are
``<= 0``), so the program always has a solution. With one violated
constraint the solution is the projection onto its half-space (closed form,
vectorised over states); only states where two or more constraints bind go
to OSQP, set up once and warm-started from call to call.
"""

import numpy as np
import osqp
from scipy import sparse

from .._core._tube import perpendicular_directions

__all__ = ["BarrierQP", "escape_velocity", "filter_velocities"]

# OSQP's solution satisfies the constraints up to its tolerance; asking for
# this much more keeps the returned velocity on the safe side of each one
_TIGHTENING = 1e-9
# below this tangential share (sine of the angle) an approach counts as head-on
_HEAD_ON = 1e-3


class BarrierQP:
    """OSQP on the barrier QP for one state, structure built once.

    Parameters
    ----------
    n_dims, n_constraints : int

    Examples
    --------
    >>> import numpy as np
    >>> qp = BarrierQP(2, 2)
    >>> u = qp.solve(np.array([1.0, 1.0]), np.eye(2), np.zeros(2))
    >>> np.allclose(u, [1.0, 1.0])
    True
    """

    def __init__(self, n_dims, n_constraints):
        self.n_dims, self.n_constraints = n_dims, n_constraints
        # A dense in CSC order, every entry stored so that update(Ax=...) fits
        rows = np.tile(np.arange(n_constraints), n_dims)
        cols = np.repeat(np.arange(n_dims), n_constraints)
        A = sparse.csc_matrix((np.ones(rows.size), (rows, cols)),
                              shape=(n_constraints, n_dims))
        self._solver = osqp.OSQP()
        self._solver.setup(
            P=sparse.identity(n_dims, format="csc"), q=np.zeros(n_dims), A=A,
            l=np.full(n_constraints, -np.inf), u=np.full(n_constraints, np.inf),
            eps_abs=1e-10, eps_rel=1e-10, polishing=False, max_iter=20000,
            verbose=False, warm_starting=True,
        )

    def solve(self, u_ref, gradients, lower):
        """``argmin |u - u_ref|^2`` s.t. ``gradients @ u >= lower``.

        Parameters
        ----------
        u_ref : ndarray of shape (n_dims,)
        gradients : ndarray of shape (n_constraints, n_dims)
        lower : ndarray of shape (n_constraints,)

        Returns
        -------
        u : ndarray of shape (n_dims,)
        """
        scale = max(1.0, float(np.abs(lower).max()), float(np.linalg.norm(u_ref)))
        self._solver.update(q=-u_ref, Ax=gradients.ravel(order="F"),
                            l=lower + _TIGHTENING * scale)
        result = self._solver.solve(raise_error=False)
        u = result.x
        if u is None or not np.all(np.isfinite(u)) or np.any(gradients @ u < lower):
            # not solved to tolerance: u = 0 is always feasible (lower <= 0)
            return _feasible_fallback(u_ref, gradients, lower)
        return u


def _feasible_fallback(u_ref, gradients, lower):
    """The largest ``t * u_ref``, ``0 <= t <= 1``, that satisfies every constraint."""
    slopes = gradients @ u_ref
    t = 1.0
    for slope, bound in zip(slopes, lower):
        if slope < bound:
            t = min(t, bound / slope)  # bound <= 0 and slope < bound: 0 <= t < 1
    return max(t, 0.0) * u_ref


def filter_velocities(U_ref, H, G, gamma, qp=None):
    """The barrier QP's solution at each state.

    Parameters
    ----------
    U_ref : ndarray of shape (n_states, n_dims)
        The policy's velocities.
    H : ndarray of shape (n_states, n_obstacles)
        Barrier values (all ``>= 0``: the states are safe).
    G : ndarray of shape (n_states, n_obstacles, n_dims)
        Barrier gradients.
    gamma : float
        Rate of the barrier condition (``1 / time``).
    qp : BarrierQP, default=None
        Solver for states where several constraints bind (built when needed).

    Returns
    -------
    U : ndarray of shape (n_states, n_dims)
        Equal to ``U_ref`` (bit for bit) at states where it is already safe.
    n_qp : int
        How many states needed the QP.

    Examples
    --------
    >>> import numpy as np
    >>> U, n_qp = filter_velocities(np.array([[-1.0, 0.5]]), np.array([[0.0]]),
    ...                             np.array([[[1.0, 0.0]]]), gamma=1.0)
    >>> np.round(U, 6).tolist(), n_qp
    ([[0.0, 0.5]], 0)
    """
    U_ref = np.asarray(U_ref, dtype=float)
    U = U_ref.copy()
    if H.shape[1] == 0:
        return U, 0
    lower = -gamma * H
    slack = np.einsum("sjd,sd->sj", G, U_ref) - lower
    violated = slack < 0
    n_violated = violated.sum(axis=1)
    one = np.flatnonzero(n_violated == 1)
    if one.size:
        j = np.argmax(violated[one], axis=1)
        g = G[one, j]
        # onto the constraint's boundary, a hair inside (rounding could land outside)
        room = _TIGHTENING * np.maximum(1.0, np.maximum(np.abs(lower[one, j]),
                                                        np.linalg.norm(U_ref[one], axis=1)))
        step = (room - slack[one, j]) / np.einsum("sd,sd->s", g, g)
        U[one] = U_ref[one] + step[:, None] * g
        # the projection onto one half-space may break another constraint
        still = np.any(np.einsum("sjd,sd->sj", G[one], U[one]) < lower[one] - 1e-12 *
                       np.maximum(1.0, np.abs(lower[one])), axis=1)
        several = np.concatenate([np.flatnonzero(n_violated > 1), one[still]])
    else:
        several = np.flatnonzero(n_violated > 1)
    if several.size:
        if qp is None or qp.n_constraints != H.shape[1] or qp.n_dims != U.shape[1]:
            qp = BarrierQP(U.shape[1], H.shape[1])
        for s in several:
            U[s] = qp.solve(U_ref[s], G[s], lower[s])
    return U, int(several.size)


def escape_velocity(U_ref, H, G, sizes, *, gain, distance):
    """A tangential term that slides a policy blocked by an obstacle around it.

    Where the policy's velocity points into an obstacle (``cos < 0`` with the
    barrier's outward gradient) within ``distance * size`` of its surface,
    this adds ``gain * |u_ref| * (-cos) * (1 - h / (distance * size))^2``
    along the obstacle's surface: the direction of ``u_ref``'s own tangential
    part, or a fixed tangent where that part vanishes (a head-on approach,
    where the barrier alone would stop the motion). It changes only the
    reference handed to the QP, so the QP's safety guarantee is untouched;
    it is zero far from every obstacle.

    Parameters
    ----------
    U_ref : ndarray of shape (n_states, n_dims)
    H : ndarray of shape (n_states, n_obstacles)
    G : ndarray of shape (n_states, n_obstacles, n_dims)
    sizes : ndarray of shape (n_obstacles,)
        Length scale of each obstacle (its smallest half-width).
    gain, distance : float

    Returns
    -------
    E : ndarray of shape (n_states, n_dims)
    """
    n_states, n_obstacles = H.shape
    n_dims = U_ref.shape[1]
    E = np.zeros_like(U_ref)
    if gain == 0 or n_obstacles == 0 or n_dims < 2:
        return E
    speed = np.linalg.norm(U_ref, axis=1)
    for j in range(n_obstacles):
        reach = distance * sizes[j]
        g_norm = np.linalg.norm(G[:, j], axis=1)
        near = (H[:, j] < reach) & (speed > 0) & (g_norm > 0)
        if not np.any(near):
            continue
        g = G[near, j] / g_norm[near, None]
        u = U_ref[near] / speed[near, None]
        cos = np.einsum("sd,sd->s", u, g)
        opposing = cos < 0
        if not np.any(opposing):
            continue
        g, u, cos = g[opposing], u[opposing], cos[opposing]
        tangent = u - cos[:, None] * g
        fixed = perpendicular_directions(g)[:, 0]
        amount = np.linalg.norm(tangent, axis=1, keepdims=True)
        # no continuous choice of side exists (it would vanish somewhere on a
        # head-on approach): the policy's side, or a fixed one when it has none
        direction = np.where(amount > _HEAD_ON, tangent / np.maximum(amount, _HEAD_ON),
                             fixed)
        rows = np.flatnonzero(near)[opposing]
        fade = (1.0 - H[rows, j] / reach) ** 2
        E[rows] += (gain * speed[rows] * -cos * fade)[:, None] * direction
    return E
