"""Shared fixtures: LASA motions and synthetic stable systems with known fields."""

import numpy as np
import pytest

from plyds_sklearn.datasets import load_lasa

# the curvature, tube and lead-in priors off: the fit is then the paper's regression
NO_PRIORS = {"smoothing": 0.0, "tube_width": 0.0, "lead_in": 0.0, "trim_start": 0.0}


@pytest.fixture(scope="session")
def lasa():
    """Loader with a cache, so each motion is read once per session."""
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = load_lasa(name)
        return cache[name]

    return get


def simulate(field, starts, *, dt, n_steps):
    """Explicit RK4 samples of a known field: (X, Xdot, groups)."""
    X = np.array(starts, dtype=float)
    positions = []
    for _ in range(n_steps):
        positions.append(X.copy())
        k1 = field(X)
        k2 = field(X + 0.5 * dt * k1)
        k3 = field(X + 0.5 * dt * k2)
        k4 = field(X + dt * k3)
        X = X + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    P = np.stack(positions, axis=1)  # (n_starts, n_steps, n_dims)
    groups = np.repeat(np.arange(P.shape[0]), P.shape[1])
    X = P.reshape(-1, P.shape[2])
    return X, field(X), groups


@pytest.fixture(scope="session")
def spiral_demos():
    """2-D stable spiral ``xdot = A x`` from six starts (X, y, groups)."""
    A = np.array([[-1.0, 2.0], [-2.0, -1.0]])
    angles = np.linspace(0, 2 * np.pi, 6, endpoint=False)
    starts = 3.0 * np.column_stack([np.cos(angles), np.sin(angles)])
    return simulate(lambda X: X @ A.T, starts, dt=0.02, n_steps=150)
