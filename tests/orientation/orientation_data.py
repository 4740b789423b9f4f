"""Orientation demonstrations with a known geometry, made without a simulator.

A module of its own, not ``conftest``: the tests one folder up import their
helpers from their own ``conftest`` by that name.
"""

import numpy as np
from scipy.spatial.transform import Rotation

from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.orientation import angular_velocities, quaternion_exp, quaternion_multiply

# a target far from the identity (and from gripper-down), so "auto" is tested
TARGET = Rotation.from_euler("xyz", [170.0, 20.0, 45.0], degrees=True).as_quat()


def lasa_orientations(name, *, span=1.6, every=4, flip_fraction=0.3, seed=0):
    """A LASA motion as rotation vectors around ``TARGET``: list of (Q, W, dt).

    The 2-D positions, scaled to at most ``span`` rad, become the first two
    components of the rotation vector and a bend their product; a fraction
    of the samples is negated (``-q`` is ``q``), as trackers do.
    """
    motion = load_lasa(name)
    extent = np.max(np.abs(motion.data))
    rng = np.random.default_rng(seed)
    demos = []
    for demo in motion.demos:
        p = demo.pos[::every] / extent * span
        r = np.column_stack([p, 0.3 * p[:, 0] * p[:, 1] / span])
        Q = quaternion_multiply(quaternion_exp(r), TARGET)
        dt = every * demo.dt
        W = angular_velocities(Q, dt)
        Q[rng.random(len(Q)) < flip_fraction] *= -1.0
        demos.append((Q, W, dt))
    return demos


def stack(demos, indices):
    Q = np.vstack([demos[i][0] for i in indices])
    W = np.vstack([demos[i][1] for i in indices])
    groups = np.concatenate([np.full(len(demos[i][0]), i) for i in indices])
    return Q, W, groups
