"""Obstacle avoidance for fitted policies: control barrier functions, solved by OSQP.

:class:`SafetyFilter` wraps any fitted velocity field of this package and
returns, at each position, the velocity closest to the policy's that keeps
the motion outside every obstacle (:class:`Sphere`, :class:`Ellipsoid`,
:class:`Box`, in any dimension). The pure numerics (the barrier QP, its
closed form, the escape term) are in :mod:`plyds_sklearn.safety._qp`.
"""

from ._filter import SafetyFilter
from ._obstacles import Box, Ellipsoid, Obstacle, Sphere

__all__ = ["Box", "Ellipsoid", "Obstacle", "SafetyFilter", "Sphere"]
