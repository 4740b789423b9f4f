"""Where a policy's coordinates sit in the robot's workspace.

Policies are learned in the demonstrations' units (mm, attractor at the
origin); the arm moves in metres in its base frame. A :class:`TaskSpaceMap`
is the affine map between the two: ``world = origin + scale * z @ basis``.
Positions and velocities use the same ``scale``, so a trajectory of the
policy maps to a trajectory of the arm with the same timing.
"""

import numpy as np

__all__ = ["TaskSpaceMap", "LASA_SCALE"]

# one LASA millimetre is drawn as 4 mm by the arm: the letters (about 100 mm
# across) become 40 cm gestures, well inside the Panda's reach
LASA_SCALE = 4e-3


class TaskSpaceMap:
    """Affine map from policy coordinates to the arm's workspace.

    Parameters
    ----------
    origin : array-like of shape (3,)
        World position (m) of the policy's origin, i.e. of its attractor.
    scale : float, default=1e-3
        Metres per policy unit (``1e-3`` for policies in mm).
    basis : array-like of shape (n_dims, 3), default=None
        Orthonormal rows: the world direction of each policy coordinate.
        ``None`` is the identity (a 3-D policy in the world's axes).

    Examples
    --------
    A 2-D policy drawn on the vertical plane ``x = 0.5`` m, 4 mm per mm:

    >>> import numpy as np
    >>> from plyds_sklearn.sim import TaskSpaceMap
    >>> plane = TaskSpaceMap([0.5, 0.0, 0.4], scale=4e-3, basis=[[0, 1, 0], [0, 0, 1]])
    >>> plane.to_world([[10.0, -5.0]])
    array([[0.5 , 0.04, 0.38]])
    >>> plane.to_policy(plane.to_world([[10.0, -5.0]]))
    array([[10., -5.]])
    """

    def __init__(self, origin, *, scale=1e-3, basis=None):
        origin = np.asarray(origin, dtype=float)
        if origin.shape != (3,) or not np.all(np.isfinite(origin)):
            raise ValueError(f"origin must be 3 finite coordinates (m); got {origin!r}.")
        if not (np.isfinite(scale) and scale > 0):
            raise ValueError(f"scale must be a positive number; got {scale!r}.")
        basis = np.eye(3) if basis is None else np.asarray(basis, dtype=float)
        if basis.ndim != 2 or basis.shape[1] != 3 or not 1 <= basis.shape[0] <= 3:
            raise ValueError(
                f"basis must have shape (n_dims, 3) with n_dims in 1..3; got {basis.shape}."
            )
        if not np.allclose(basis @ basis.T, np.eye(basis.shape[0]), atol=1e-9):
            raise ValueError("the rows of basis must be orthonormal directions.")
        self.origin = origin
        self.scale = float(scale)
        self.basis = basis

    @classmethod
    def lasa(cls, origin=(0.5, 0.0, 0.4)):
        """The map used for 2-D LASA policies: the vertical plane facing the arm.

        Policy ``x1`` runs along the world ``y`` axis and ``x2`` along ``z``,
        at :data:`LASA_SCALE` (4 mm per LASA mm), the target at ``origin``.
        """
        return cls(origin, scale=LASA_SCALE, basis=[[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])

    @property
    def n_dims(self):
        """Number of policy coordinates."""
        return self.basis.shape[0]

    def to_world(self, Z):
        """World positions of policy positions.

        Parameters
        ----------
        Z : array-like of shape (n_points, n_dims)
            Policy positions (policy units, e.g. mm).

        Returns
        -------
        W : ndarray of shape (n_points, 3)
            World positions (m).
        """
        return self.origin + self.scale * np.atleast_2d(Z) @ self.basis

    def to_policy(self, W):
        """Policy coordinates of world positions.

        Components off the policy's plane (for a 2-D map) are dropped.

        Parameters
        ----------
        W : array-like of shape (n_points, 3)
            World positions (m).

        Returns
        -------
        Z : ndarray of shape (n_points, n_dims)
            Policy positions (policy units).
        """
        return (np.atleast_2d(W) - self.origin) @ self.basis.T / self.scale

    def velocity_to_world(self, Zdot):
        """World velocities of policy velocities.

        Parameters
        ----------
        Zdot : array-like of shape (n_points, n_dims)
            Policy velocities (policy units per second).

        Returns
        -------
        V : ndarray of shape (n_points, 3)
            World velocities (m/s).
        """
        return self.scale * np.atleast_2d(Zdot) @ self.basis

    def __repr__(self):
        return (
            f"TaskSpaceMap(origin={self.origin.tolist()}, scale={self.scale!r}, "
            f"basis={self.basis.tolist()})"
        )
