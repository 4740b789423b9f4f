"""The Euclideanizing-flow velocity field of SDS-EF, for NumPy and PyTorch alike.

SDS-EF (Rana, Li, Sutanto, Mukadam & Fox, "Euclideanizing Flows:
Diffeomorphic Reduction for Learning Stable Dynamical Systems", 2020) learns
a diffeomorphism ``psi`` of the state space onto a latent space where the
motion is the gradient flow of ``|y - psi(0)|^2 / 2``, pulled back:
``zdot = s(z) J(z)^-1 (psi(0) - psi(z))``, ``J = dpsi/dz`` and ``s > 0`` a
learned speed. ``V(z) = |psi(z) - psi(0)|^2`` decreases along it at the rate
``dV/dt = -2 s V``, so every trajectory converges to ``z = 0``, whatever the
weights.

``psi`` is a stack of affine coupling layers (RealNVP) whose scale and
translation are random-Fourier-feature networks: ``y = u exp(a(u_A)) +
b(u_A)`` on the coordinates outside the layer's mask ``A``, the identity on
``A``, with ``a(u_A) = W_a cos(Omega_a u_A + c_a)`` (frequencies ``Omega`` and
phases ``c`` fixed at random, ``W`` learned) and the same for ``b``. Cosines
are bounded, so each layer and the stack are bijections of the whole space,
with bounded distortion: ``V`` grows without bound, and the convergence is
global.

Every function takes the array namespace ``xp`` (``numpy`` or ``torch``), so
the same lines fit the weights with PyTorch's gradients and evaluate the
fitted field with NumPy, without PyTorch.
"""

import numpy as np

__all__ = ["flow_velocity", "flow_with_jacobian", "init_flow_parameters", "latent_distance",
           "latent_origin", "speed_network"]

# the velocity scalar is exp(network) + min_speed; the original work adds this
SPEED_FLOOR = 1e-12
_LEAKY_SLOPE = 0.01


def init_flow_parameters(n_dims, *, n_layers, n_features, length_scale, speed_hidden,
                         random_state, min_speed=SPEED_FLOOR):
    """Random features and initial weights (the identity map, a unit speed scale).

    Parameters
    ----------
    n_dims : int
        Dimension of the state (at least 2: a coupling layer needs two groups).
    n_layers : int
        Coupling layers; the mask alternates between even and odd coordinates.
    n_features : int
        Random Fourier features of each scale and translation network.
    length_scale : float
        Length scale of the features: frequencies are ``N(0, 1) / length_scale``.
    speed_hidden : tuple of int
        Hidden layer widths of the speed network (leaky ReLU).
    random_state : numpy.random.Generator
    min_speed : float, default=SPEED_FLOOR
        Lower bound of the speed scalar (fixed, not learned): the scalar is
        ``exp(mlp(z)) + min_speed``, at least :data:`SPEED_FLOOR`.

    Returns
    -------
    params : dict of ndarray
        ``mask`` (n_layers, n_dims), ``freq_scale`` / ``freq_shift``
        (n_layers, n_features, n_dims), ``phase_scale`` / ``phase_shift``
        (n_layers, n_features), the learned ``weight_scale`` / ``weight_shift``
        (n_layers, n_dims, n_features), zero so that the flow starts as the
        identity, the speed network's ``speed_w{k}`` / ``speed_b{k}`` and the
        fixed ``min_speed`` (a 0-d array).
    """
    rng = random_state
    mask = np.array([(np.arange(n_dims) + k) % 2 for k in range(n_layers)], dtype=float)
    shape = (n_layers, n_features, n_dims)
    params = {
        "mask": mask,
        "freq_scale": rng.normal(size=shape) / length_scale,
        "freq_shift": rng.normal(size=shape) / length_scale,
        "phase_scale": rng.uniform(0, 2 * np.pi, size=shape[:2]),
        "phase_shift": rng.uniform(0, 2 * np.pi, size=shape[:2]),
        "weight_scale": np.zeros((n_layers, n_dims, n_features)),
        "weight_shift": np.zeros((n_layers, n_dims, n_features)),
        "min_speed": np.array(max(float(min_speed), SPEED_FLOOR)),
    }
    # PyTorch's default initialisation of a linear layer, U(-1, 1) / sqrt(fan_in)
    widths = [n_dims, *speed_hidden, 1]
    for k, (fan_in, fan_out) in enumerate(zip(widths[:-1], widths[1:])):
        bound = 1.0 / np.sqrt(fan_in)
        params[f"speed_w{k}"] = rng.uniform(-bound, bound, size=(fan_in, fan_out))
        params[f"speed_b{k}"] = rng.uniform(-bound, bound, size=fan_out)
    return params


def _coupling_terms(xp, u, mask, freq, phase, weight):
    """Output ``g(u_A) * (1 - mask)`` of one feature network and its Jacobian."""
    arg = (u * mask) @ freq.T + phase  # (n, F)
    out = (xp.cos(arg) @ weight.T) * (1 - mask)  # (n, d)
    # d out_i / d u_j = -(1 - m_i) m_j sum_f W_if sin(arg_f) Omega_fj
    # one product with the (F, d*d) table W_if Omega_fj, not an (n, d, F) array
    table = (weight.T[:, :, None] * freq[:, None, :]).reshape(freq.shape[0], -1)
    jac = -(xp.sin(arg) @ table).reshape(u.shape[0], u.shape[1], u.shape[1])
    return out, jac * (1 - mask)[None, :, None] * mask[None, None, :]


def flow_with_jacobian(xp, params, Z):
    """``psi(Z)`` and its Jacobian at each row.

    Returns
    -------
    Y : array of shape (n_samples, n_dims)
    J : array of shape (n_samples, n_dims, n_dims)
    """
    n_samples, n_dims = Z.shape
    eye = xp.eye(n_dims, dtype=Z.dtype)
    J = xp.zeros((n_samples, n_dims, n_dims), dtype=Z.dtype) + eye
    U = Z
    for k in range(params["mask"].shape[0]):
        mask = params["mask"][k]
        log_s, dlog_s = _coupling_terms(xp, U, mask, params["freq_scale"][k],
                                        params["phase_scale"][k], params["weight_scale"][k])
        shift, dshift = _coupling_terms(xp, U, mask, params["freq_shift"][k],
                                        params["phase_shift"][k], params["weight_shift"][k])
        s = xp.exp(log_s)
        scaled = U * s
        layer_jac = eye * s[:, :, None] + scaled[:, :, None] * dlog_s + dshift
        J = xp.einsum("nij,njk->nik", layer_jac, J)
        U = scaled + shift
    return U, J


def speed_network(xp, params, Z):
    """The positive speed scalar ``exp(mlp(Z)) + min_speed`` at each row.

    The network is piecewise linear, so far from the data ``exp(mlp)`` goes
    to zero in some directions; ``min_speed`` keeps the convergence rate
    ``dV/dt <= -2 min_speed V`` of the latent distance everywhere.
    """
    h = Z
    n_layers = sum(1 for key in params if key.startswith("speed_w"))
    for k in range(n_layers):
        h = h @ params[f"speed_w{k}"] + params[f"speed_b{k}"]
        if k < n_layers - 1:
            h = xp.where(h > 0, h, _LEAKY_SLOPE * h)
    floor = params["min_speed"] if "min_speed" in params else SPEED_FLOOR
    return xp.exp(h[:, 0]) + floor


def latent_origin(xp, params, n_dims, dtype):
    """``psi(0)``, the attractor's image, of shape (1, n_dims)."""
    return flow_with_jacobian(xp, params, xp.zeros((1, n_dims), dtype=dtype))[0]


def flow_velocity(xp, params, Z, origin=None):
    """The SDS-EF field ``s(z) J(z)^-1 (psi(0) - psi(z))`` at each row of ``Z``.

    Parameters
    ----------
    xp : module
        ``numpy`` or ``torch``.
    params : dict of arrays
        As :func:`init_flow_parameters` returns (arrays of ``xp``).
    Z : array of shape (n_samples, n_dims)
        Normalised positions; the attractor is the origin.
    origin : array of shape (1, n_dims), default=None
        ``psi(0)`` when already known (:func:`latent_origin`); ``None``
        computes it (training needs it from the current weights).

    Returns
    -------
    Zdot : array of shape (n_samples, n_dims)
    """
    Y, J = flow_with_jacobian(xp, params, Z)
    if origin is None:
        origin = latent_origin(xp, params, Z.shape[1], Z.dtype)
    step = xp.linalg.solve(J, (origin - Y)[:, :, None])[:, :, 0]
    return speed_network(xp, params, Z)[:, None] * step


def latent_distance(params, Z, origin=None):
    """``|psi(z) - psi(0)|^2``: the Lyapunov function of the field (NumPy)."""
    Y, _ = flow_with_jacobian(np, params, Z)
    if origin is None:
        origin = latent_origin(np, params, Z.shape[1], Z.dtype)
    return np.sum((Y - origin) ** 2, axis=1)
