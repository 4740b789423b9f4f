"""Obstacles: barrier values, gradients, surfaces, margins, convexity, input errors."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from plyds_sklearn.safety import Box, Ellipsoid, Sphere


def _rotation(n_dims, seed=0):
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(n_dims, n_dims)))
    return q


def _obstacles(n_dims):
    R = _rotation(n_dims)
    lengths = np.linspace(1.0, 2.5, n_dims)
    return [
        Sphere(np.arange(n_dims, dtype=float), 1.5),
        Ellipsoid(np.ones(n_dims), lengths),
        Ellipsoid(-np.ones(n_dims), R @ np.diag(lengths) @ R.T),
        Box(-np.ones(n_dims), np.linspace(1.0, 3.0, n_dims)),
    ]


@pytest.mark.parametrize("n_dims", [2, 3])
@pytest.mark.parametrize("index", range(4))
def test_gradient_matches_finite_differences(n_dims, index):
    obstacle = _obstacles(n_dims)[index]
    X = obstacle.center + np.random.default_rng(1).normal(scale=3.0, size=(50, n_dims))
    for margin in (0.0, 0.3):
        _, gradient = obstacle.barrier_and_gradient(X, margin)
        step = 1e-6
        numeric = np.stack([
            (obstacle.barrier(X + step * e, margin) - obstacle.barrier(X - step * e, margin))
            / (2 * step) for e in np.eye(n_dims)], axis=1)
        assert_allclose(gradient, numeric, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("n_dims", [2, 3])
@pytest.mark.parametrize("index", range(4))
def test_barriers_are_convex(n_dims, index):
    obstacle = _obstacles(n_dims)[index]
    rng = np.random.default_rng(2)
    A = obstacle.center + rng.normal(scale=3.0, size=(200, n_dims))
    B = obstacle.center + rng.normal(scale=3.0, size=(200, n_dims))
    t = rng.uniform(size=(200, 1))
    middle = obstacle.barrier(t * A + (1 - t) * B)
    chord = t[:, 0] * obstacle.barrier(A) + (1 - t[:, 0]) * obstacle.barrier(B)
    assert np.all(middle <= chord + 1e-12)


@pytest.mark.parametrize("n_dims", [2, 3])
def test_surfaces_and_margins(n_dims):
    rng = np.random.default_rng(3)
    u = rng.normal(size=(40, n_dims))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    sphere, ellipse, rotated, box = _obstacles(n_dims)
    # points on the surfaces have h = 0
    assert_allclose(sphere.barrier(sphere.center + 1.5 * u), 0.0, atol=1e-12)
    assert_allclose(rotated.barrier(rotated.center + u @ rotated.axes), 0.0, atol=1e-12)
    # a sphere's h is the distance to its surface; a margin grows it
    X = sphere.center + 4.0 * u
    assert_allclose(sphere.barrier(X), 2.5)
    assert_allclose(sphere.barrier(X, margin=0.5), 2.0)
    assert_allclose(ellipse.barrier(ellipse.center + np.diag(ellipse.axes) * np.eye(n_dims)[0]
                                    * 2.0), ellipse.size)
    # the box's barrier contains the box and touches its corners
    inside = rng.uniform(box.lower, box.upper, size=(200, n_dims))
    assert np.all(box.contains(inside))
    corners = np.array(np.meshgrid(*zip(box.lower, box.upper))).reshape(n_dims, -1).T
    assert_allclose(box.barrier(corners), 0.0, atol=1e-12)
    outside = box.upper + 0.1 * box._half  # beyond every face's bulge
    assert not box.contains(outside[None])[0]


def test_input_errors():
    with pytest.raises(ValueError, match="radius must be a positive"):
        Sphere([0.0, 0.0], -1.0)
    with pytest.raises(ValueError, match="center must be a finite"):
        Sphere([np.nan, 0.0], 1.0)
    with pytest.raises(ValueError, match="positive definite"):
        Ellipsoid([0.0, 0.0], [[1.0, 0.0], [0.0, -1.0]])
    with pytest.raises(ValueError, match="symmetric"):
        Ellipsoid([0.0, 0.0], [[1.0, 0.5], [0.0, 1.0]])
    with pytest.raises(ValueError, match="lower < upper"):
        Box([0.0, 0.0], [1.0, 0.0])
    with pytest.raises(ValueError, match="p must be"):
        Box([0.0, 0.0], [1.0, 1.0], p=1)
    with pytest.raises(ValueError, match="lives in 2-D"):
        Sphere([0.0, 0.0], 1.0).barrier([[0.0, 0.0, 0.0]])
