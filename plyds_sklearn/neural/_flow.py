"""The Euclideanizing-flow velocity field of SDS-EF, for NumPy and PyTorch alike.

SDS-EF (Rana, Li, Sutanto, Mukadam & Fox, "Euclideanizing Flows:
Diffeomorphic Reduction for Learning Stable Dynamical Systems", 2020) learns
a diffeomorphism ``psi`` of the state space onto a latent space where the
motion descends a potential ``Phi`` of ``e = psi(z) - psi(0)``, pulled back:
``zdot = -s(z) J(z)^-1 grad Phi(e)``, ``J = dpsi/dz`` and ``s > 0`` a learned
speed. Two potentials:

- ``"normalized"`` (the original work's): ``grad Phi = e / sqrt(|e|^2 +
  delta^2)``, the latent motion at the constant speed ``s`` (the original's
  ``e / |e|``, smoothed within ``delta`` of the target so that the field is
  smooth there);
- ``"quadratic"``: ``grad Phi = e``, the latent motion ``ydot = -s e``, whose
  speed decays exponentially with the latent distance.

For both, ``V(z) = |psi(z) - psi(0)|^2`` decreases along the field at the
rate ``dV/dt = -2 s e . grad Phi(e)`` (``-2 s V / sqrt(V + delta^2)`` and
``-2 s V``), negative away from ``z = 0``: every trajectory converges to
``z = 0``, whatever the weights.

``psi`` is a stack of affine coupling layers (RealNVP) whose scale and
translation are random-Fourier-feature networks: ``y = u exp(a(u_A)) +
b(u_A)`` on the coordinates outside the layer's mask ``A``, the identity on
``A``, with ``a(u_A) = W_a cos(Omega_a u_A + c_a)`` (frequencies ``Omega`` and
phases ``c`` fixed at random, ``W`` learned) and the same for ``b``. Cosines
are bounded, so each layer and the stack are bijections of the whole space,
with bounded distortion: ``V`` grows without bound, and the convergence is
global.

The field is evaluated in one pass (:func:`coupling_tables`,
:func:`flow_velocity`): each layer's features once for the value and the
Jacobian, and ``J^-1 grad Phi`` by back-substitution through the layers'
triangular Jacobians (no ``n x n`` matrices multiplied, no linear solve).
The cosines and sines come from one tangent of the half angle,
``cos = 2 / (1 + h^2) - 1`` and ``sin = 2 h / (1 + h^2)`` with ``h =
tan(arg / 2)``, one transcendental call instead of two (the identities are
exact to 4e-16). How fast each is depends on the CPU: in float64, ``tan``
against ``cos`` and ``sin`` measured 0.12 ms against 2.8 ms for 80 000
arguments on a machine with AVX-512 (NumPy's vectorised ``tan``), 6.9 ms
against 9.1 ms for 400 000 on an AVX2 one. In float32 (training) NumPy vectorises
``sin`` and ``cos`` but not ``tan`` on AVX2 (0.65 ms each against 2.2-6.3
ms for 400 000 arguments), so training takes ``cos`` and ``sin`` directly
(:func:`_features_float32`). A planar flow (each layer moves one
coordinate given the other) has its own lines, on vectors for many states
and on Python floats for one (a control loop's step).

Every function takes the array namespace ``xp`` (``numpy`` or ``torch``), so
the same lines fit the weights with PyTorch's gradients and evaluate the
fitted field with NumPy, without PyTorch. In training, each layer's
features are computed by NumPy inside a ``torch.autograd.Function`` with
its own backward (:func:`_coupling_features`): an epoch measured 3x faster
than with PyTorch's own operations on this package's reference machine.
"""

import math

import numpy as np

__all__ = ["LOSSES", "POTENTIALS", "coupling_tables", "flow_forward", "flow_velocity",
           "flow_with_jacobian", "init_flow_parameters", "latent_distance", "latent_origin",
           "potential_gradient", "speed_network"]

# the velocity scalar is exp(network) + min_speed; the original work adds this
SPEED_FLOOR = 1e-12
_LEAKY_SLOPE = 0.01
POTENTIALS = ("normalized", "quadratic")
# the training losses (``plyds_sklearn.neural._training``)
LOSSES = ("squared", "smooth_l1")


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
    table = (weight.T[:, :, None] * freq[:, None, :]).reshape(freq.shape[0], -1)
    jac = -(xp.sin(arg) @ table).reshape(u.shape[0], u.shape[1], u.shape[1])
    return out, jac * (1 - mask)[None, :, None] * mask[None, None, :]


def flow_with_jacobian(xp, params, Z):
    """``psi(Z)`` and its Jacobian at each row, the full matrices.

    The reference the one-pass field (:func:`flow_velocity`) is tested
    against; the field itself never forms ``J``.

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


def _concatenate(xp, arrays, axis):
    return xp.concatenate(arrays, axis) if xp is np else xp.cat(arrays, axis)


def coupling_tables(xp, params):
    """The constant tables of each coupling layer, derived once from the weights.

    Per layer ``(freq, phase, out, bias, jac)``, both feature networks side
    by side (``2F`` features), for the half angle ``theta = arg / 2``
    through ``h = tan(theta)``: ``r = cos(theta)^2 = 1 / (1 + h^2)`` and
    ``h r = sin(theta) cos(theta)``, so that ``cos(arg) = 2 r - 1`` and
    ``sin(arg) = 2 h r`` (:func:`_features`):

    - ``freq`` (n_dims, 2F) and ``phase`` (2F,): ``theta = u @ freq +
      phase``, the rows of the transformed coordinates zero;
    - ``out`` (2F, 2 n_dims) and ``bias`` (2 n_dims,): ``[log_s, shift] =
      r @ out + bias``, zero on the layer's fixed coordinates;
    - ``jac`` (2F, 2 n_dims**2): ``[dlog_s/du, dshift/du] = (h r) @ jac``
      (row-major ``(i, j)`` blocks, nonzero only for a transformed ``i`` and
      a fixed ``j``).

    With PyTorch (training) ``freq`` and ``phase`` are NumPy arrays (the
    random features are fixed) and the others tensors, differentiable in the
    weights and rebuilt at every epoch; NumPy evaluation builds them once
    per fit.
    """
    tables = _Tables()
    n_layers, n_dims = params["mask"].shape
    for k in range(n_layers):
        fixed = params["mask"][k]  # the coordinates A the layer conditions on
        moved = 1 - fixed
        freqs, phases, outs, biases, jacs = [], [], [], [], []
        for net in ("scale", "shift"):
            freq = params[f"freq_{net}"][k] * fixed  # (F, d)
            weight = params[f"weight_{net}"][k] * moved[:, None]  # (d, F)
            freqs.append(0.5 * _as_numpy(freq).T)
            phases.append(0.5 * _as_numpy(params[f"phase_{net}"][k]))
            outs.append(2.0 * weight.T)
            biases.append(-weight.sum(1))
            # d out_i / d u_j = -sum_f W_if sin(arg_f) Omega_fj = (h r) @ (-2 W_if Omega_fj)
            jacs.append(-2.0 * (weight.T[:, :, None] * freq[:, None, :]).reshape(
                freq.shape[0], n_dims * n_dims))
        zeros_out = 0.0 * outs[0]
        zeros_jac = 0.0 * jacs[0]
        tables.append((
            np.concatenate(freqs, 1),
            np.concatenate(phases, 0),
            _concatenate(xp, [_concatenate(xp, [outs[0], zeros_out], 1),
                              _concatenate(xp, [zeros_out, outs[1]], 1)], 0),
            _concatenate(xp, biases, 0),
            _concatenate(xp, [_concatenate(xp, [jacs[0], zeros_jac], 1),
                              _concatenate(xp, [zeros_jac, jacs[1]], 1)], 0),
        ))
    return tables


class _Tables(list):
    """The layers' tables (a list), with the planar one-state form built on first use."""

    planar = None


def _planar_tables(tables):
    """Per layer of a 2-D flow: the fixed and moved coordinates ``(j, i)``, the
    fixed coordinate's row of ``freq``, ``phase``, the two used columns of
    ``out`` and ``jac`` (``(2F, 2)`` each), the two of ``bias``, and
    ``[freq_j; phase]`` (``(2, 2F)``), for :func:`_planar_velocity` and
    :func:`_planar_batch`; built once per set of tables."""
    if getattr(tables, "planar", None) is None:
        planar = []
        for freq, phase, out, bias, jac in tables:
            j = int(np.flatnonzero(np.any(freq != 0, axis=1))[0]) if np.any(freq) else 1
            i = 1 - j
            planar.append((j, i, np.ascontiguousarray(freq[j]), phase,
                           np.ascontiguousarray(out[:, [i, 2 + i]]),
                           (float(bias[i]), float(bias[2 + i])),
                           np.ascontiguousarray(jac[:, [2 * i + j, 4 + 2 * i + j]]),
                           np.vstack([freq[j], phase])))
        tables.planar = planar
    return tables.planar


def _planar_velocity(params, tables, z, origin, potential, delta):
    """:func:`flow_velocity` at one 2-D state ``z`` (shape (2,)), the 2-vectors
    as Python floats: the field of a control loop's step without NumPy's
    per-call cost on arrays of two numbers (measured 3x faster than the
    batched lines on one row)."""
    u = [float(z[0]), float(z[1])]
    layers = []
    planar = _planar_tables(tables)
    h, r = np.empty_like(planar[0][3]), np.empty_like(planar[0][3])  # this call's own
    for j, i, freq, phase, out, (bias_s, bias_t), jac, _ in planar:
        np.multiply(freq, u[j], out=h)
        h += phase
        np.tan(h, out=h)
        np.square(h, out=r)
        r += 1.0
        np.reciprocal(r, out=r)
        log_s, shift = (r @ out).tolist()
        h *= r
        dlog_s, dshift = (h @ jac).tolist()
        scale = math.exp(log_s + bias_s)
        scaled = u[i] * scale
        u[i] = scaled + shift + bias_t
        layers.append((i, j, scale, scaled * dlog_s + dshift))
    e0, e1 = u[0] - float(origin[0, 0]), u[1] - float(origin[0, 1])
    if potential == "quadratic":
        w = [e0, e1]
    else:
        norm = 1.0 / math.sqrt(e0 * e0 + e1 * e1 + delta**2)
        w = [e0 * norm, e1 * norm]
    for i, j, scale, D in reversed(layers):
        w[i] = (w[i] - D * w[j]) / scale
    speed = speed_network(np, params, np.asarray(z, dtype=float)[None])[0]
    return np.array([-speed * w[0], -speed * w[1]])


def _planar_batch(params, tables, Z, origin, potential, delta, workspace=None):
    """:func:`flow_velocity` at the rows of a 2-D ``Z``, each coordinate a
    vector: the same products as the general lines, without their (n, 2, 2)
    arrays (each layer moves one coordinate given the other) and with the
    phase in the product ``[u_j, 1] @ [freq_j; phase]`` (measured 20% faster
    on 200 rows)."""
    planar = _planar_tables(tables)
    n = Z.shape[0]
    h, r = _workspace_buffers(workspace, ("planar", n), (n, planar[0][3].shape[0]),
                              np.float64) or (None, None)
    if h is None:
        h, r = np.empty((n, planar[0][3].shape[0])), np.empty((n, planar[0][3].shape[0]))
    stacked = np.ones((n, 2))
    u = [Z[:, 0], Z[:, 1]]
    layers = []
    for j, i, _, _, out, (bias_s, bias_t), jac, freq_phase in planar:
        stacked[:, 0] = u[j]
        np.matmul(stacked, freq_phase, out=h)
        np.tan(h, out=h)
        np.square(h, out=r)
        r += 1.0
        np.reciprocal(r, out=r)
        terms = r @ out
        h *= r
        derivs = h @ jac
        scale = np.exp(terms[:, 0] + bias_s)
        scaled = u[i] * scale
        u[i] = scaled + (terms[:, 1] + bias_t)
        layers.append((i, j, scale, scaled * derivs[:, 0] + derivs[:, 1]))
    e0, e1 = u[0] - origin[0, 0], u[1] - origin[0, 1]
    if potential == "quadratic":
        w = [e0, e1]
    else:
        norm = 1.0 / np.sqrt(e0 * e0 + e1 * e1 + delta**2)
        w = [e0 * norm, e1 * norm]
    for i, j, scale, D in reversed(layers):
        w[i] = (w[i] - D * w[j]) / scale
    speed = speed_network(np, params, Z)
    return np.column_stack([-speed * w[0], -speed * w[1]])


def _as_numpy(array):
    return array if isinstance(array, np.ndarray) else array.detach().cpu().numpy()


def _features(U, freq, phase, derivative=True, buffers=None):
    """The half-angle features of :func:`coupling_tables` at ``U`` (NumPy).

    ``r = 1 / (1 + h^2)`` and ``h r`` for ``h = tan(U @ freq + phase)``
    (``h r`` is ``None`` without ``derivative``), in place: into
    ``buffers``, two arrays of shape (n, 2F), when given. Arrays of that
    size are allocated from fresh pages each time (glibc maps them): reusing
    buffers measured 2x faster on a training epoch.
    """
    if buffers is None:
        h = U @ freq
        r = np.empty_like(h)
    else:
        h, r = buffers
        np.matmul(U, freq, out=h)
    h += phase
    if h.dtype == np.float32:
        return _features_float32(h, r, derivative)
    np.tan(h, out=h)
    np.square(h, out=r)
    r += 1.0
    np.reciprocal(r, out=r)
    if not derivative:
        return r, None
    h *= r
    return r, h


def _features_float32(theta, r, derivative):
    """:func:`_features` from ``theta`` in float32 (training), in place:
    ``r = cos(theta)^2`` and ``h r = sin(theta) cos(theta)``, from NumPy's
    float32 sine and cosine (why: the module docstring)."""
    np.cos(theta, out=r)
    if not derivative:
        np.square(r, out=r)
        return r, None
    np.sin(theta, out=theta)
    theta *= r
    np.square(r, out=r)
    return r, theta


def _workspace_buffers(workspace, key, shape, dtype, count=2):
    """``count`` arrays of ``shape`` kept in the dict ``workspace`` under ``key``
    (``None`` without a workspace)."""
    if workspace is None:
        return None
    buffers = workspace.get(key)
    if buffers is None or buffers[0].shape != shape or buffers[0].dtype != dtype:
        buffers = workspace[key] = tuple(np.empty(shape, dtype) for _ in range(count))
    return buffers


_COUPLING_FEATURES = {}


def _coupling_features(torch):
    """A ``torch.autograd.Function`` of :func:`_layer_terms` whose features
    are computed with NumPy, forward and backward.

    PyTorch's float32 products of an (n, 2F) array with a few columns are
    slow on some CPUs (measured here: (1000, 400) @ (400, 4) 0.5 ms, 4x
    NumPy's), its ``tan`` is not vectorised and its backward of ``cos``
    computes ``sin`` again. With ``theta = U @ freq + phase``, ``r =
    cos(theta)^2`` and ``b = h r = sin(theta) cos(theta)``: ``dr/dtheta =
    -2 b`` and ``db/dtheta = 2 r - 1``.
    """
    if "function" not in _COUPLING_FEATURES:
        class CouplingFeatures(torch.autograd.Function):
            @staticmethod
            def forward(ctx, U, out, jac, freq, phase, buffers, scratch):
                U = U.detach().numpy()
                freq, phase = freq.astype(U.dtype), phase.astype(U.dtype)
                r, hr = _features(U, freq, phase, buffers=buffers)
                ctx.save_for_backward(out, jac)
                ctx.features = (r, hr, freq, scratch)
                terms = torch.from_numpy(r @ out.detach().numpy())
                derivs = torch.from_numpy(hr @ jac.detach().numpy())
                return terms, derivs

            @staticmethod
            def backward(ctx, grad_terms, grad_derivs):
                out, jac = ctx.saved_tensors
                r, hr, freq, scratch = ctx.features
                # an expanded (stride-0) gradient would leave NumPy's products off BLAS
                g1 = grad_terms.contiguous().numpy()
                g2 = grad_derivs.contiguous().numpy()
                need_U, need_out, need_jac = ctx.needs_input_grad[:3]
                grad_out = torch.from_numpy(r.T @ g1) if need_out else None
                grad_jac = torch.from_numpy(hr.T @ g2) if need_jac else None
                grad_U = None
                if need_U:
                    if scratch is None:
                        scratch = (np.empty_like(r), np.empty_like(r))
                    theta, other = scratch
                    np.matmul(g1, out.detach().numpy().T, out=theta)
                    theta *= hr
                    theta *= -2.0
                    np.matmul(g2, jac.detach().numpy().T, out=other)
                    theta -= other  # + (2 r - 1) other
                    other *= r
                    other *= 2.0
                    theta += other
                    grad_U = torch.from_numpy(theta @ freq.T)
                return grad_U, grad_out, grad_jac, None, None, None, None

        _COUPLING_FEATURES["function"] = CouplingFeatures.apply
    return _COUPLING_FEATURES["function"]


def _layer_terms(xp, U, table, derivative=True, workspace=None, layer=0):
    """``[log_s, shift]`` (n, 2 n_dims) of one coupling layer at ``U`` and,
    with ``derivative``, ``[dlog_s/du, dshift/du]`` (n, 2 n_dims**2).

    ``workspace``: a dict that keeps the (n, 2F) feature arrays from one call
    to the next (one rollout's, one fit's).
    """
    freq, phase, out, bias, jac = table
    shape = (U.shape[0], freq.shape[1])
    if xp is np:  # the features are used at once: one pair for every layer
        buffers = _workspace_buffers(workspace, ("features", shape), shape, U.dtype)
        r, hr = _features(U, freq, phase, derivative, buffers)
        return r @ out + bias, (hr @ jac if derivative else None)
    # training: each layer's features kept for the backward pass
    dtype = np.float32 if U.dtype == xp.float32 else np.float64
    buffers = _workspace_buffers(workspace, ("features", layer, shape), shape, dtype)
    scratch = _workspace_buffers(workspace, ("scratch", shape), shape, dtype)
    terms, derivs = _coupling_features(xp)(U, out, jac, freq, phase, buffers, scratch)
    return terms + bias, derivs


def flow_forward(xp, tables, Z, workspace=None):
    """``psi(Z)`` alone (no Jacobian), from :func:`coupling_tables`."""
    n_dims = Z.shape[1]
    U = Z
    for layer, table in enumerate(tables):
        terms, _ = _layer_terms(xp, U, table, False, workspace, layer)
        U = U * xp.exp(terms[:, :n_dims]) + terms[:, n_dims:]
    return U


def potential_gradient(xp, E, potential, delta):
    """``grad Phi(e)`` of the latent potential at each row of ``E = psi(z) - psi(0)``.

    ``"normalized"``: ``e / sqrt(|e|^2 + delta^2)``, the gradient of
    ``Phi = sqrt(|e|^2 + delta^2)`` (unit length beyond ``delta``);
    ``"quadratic"``: ``e``, of ``Phi = |e|^2 / 2``.
    """
    if potential == "quadratic":
        return E
    if potential != "normalized":
        raise ValueError(f"potential must be one of {POTENTIALS}; got {potential!r}.")
    return E / xp.sqrt((E * E).sum(-1) + delta**2)[:, None]


def speed_network(xp, params, Z):
    """The positive speed scalar ``exp(mlp(Z)) + min_speed`` at each row.

    The network is piecewise linear, so far from the data ``exp(mlp)`` goes
    to zero in some directions; ``min_speed`` keeps the latent speed (the
    normalised potential) or rate (the quadratic one) at least that everywhere.
    """
    h = Z
    n_layers = sum(1 for key in params if key.startswith("speed_w"))
    for k in range(n_layers):
        h = h @ params[f"speed_w{k}"] + params[f"speed_b{k}"]
        if k < n_layers - 1:
            h = xp.where(h > 0, h, _LEAKY_SLOPE * h)
    floor = params["min_speed"] if "min_speed" in params else SPEED_FLOOR
    return xp.exp(h[:, 0]) + floor


def latent_origin(xp, params, n_dims, dtype, tables=None, workspace=None):
    """``psi(0)``, the attractor's image, of shape (1, n_dims)."""
    if tables is None:
        tables = coupling_tables(xp, params)
    return flow_forward(xp, tables, xp.zeros((1, n_dims), dtype=dtype), workspace)


def flow_velocity(xp, params, Z, origin=None, *, potential="normalized", delta=0.0,
                  tables=None, workspace=None):
    """The SDS-EF field ``-s(z) J(z)^-1 grad Phi(psi(z) - psi(0))`` at each row of ``Z``.

    One pass through the layers computes ``psi`` and each layer's triangular
    Jacobian (the identity on its fixed coordinates ``A``, ``diag(s) + D`` on
    the others, ``D`` the derivative by ``u_A``); ``J^-1 g`` is then
    back-substitution, last layer first: ``w <- (w - D w) / s``.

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
    potential : {"normalized", "quadratic"}, default="normalized"
        The latent potential (:func:`potential_gradient`).
    delta : float, default=0.0
        Smoothing radius of the normalised potential, in latent units.
    tables : list, default=None
        :func:`coupling_tables` of ``params`` when already built.
    workspace : dict, default=None
        Keeps the large temporary arrays from one call to the next (calls
        on as many rows, one at a time: a rollout's, a fit's epochs).

    Returns
    -------
    Zdot : array of shape (n_samples, n_dims)
    """
    if tables is None:
        tables = coupling_tables(xp, params)
    if origin is None:
        origin = latent_origin(xp, params, Z.shape[1], Z.dtype, tables, workspace)
    n_samples, n_dims = Z.shape
    if xp is np and n_dims == 2 and potential in POTENTIALS:
        if n_samples == 1:
            return _planar_velocity(params, tables, Z[0], origin, potential, delta)[None]
        return _planar_batch(params, tables, Z, origin, potential, delta, workspace)
    U = Z
    layers = []
    for layer, table in enumerate(tables):
        terms, derivs = _layer_terms(xp, U, table, True, workspace, layer)
        derivs = derivs.reshape(n_samples, 2, n_dims, n_dims)
        scale = xp.exp(terms[:, :n_dims])
        scaled = U * scale
        # the layer's Jacobian less diag(scale): zero on the fixed rows and moved columns
        D = scaled[:, :, None] * derivs[:, 0] + derivs[:, 1]
        layers.append((scale, D))
        U = scaled + terms[:, n_dims:]
    w = potential_gradient(xp, U - origin, potential, delta)
    for scale, D in reversed(layers):
        w = (w - (D * w[:, None, :]).sum(-1)) / scale
    return -speed_network(xp, params, Z)[:, None] * w


def latent_distance(params, Z, origin=None, tables=None):
    """``|psi(z) - psi(0)|^2``: the Lyapunov function of the field (NumPy)."""
    if tables is None:
        tables = coupling_tables(np, params)
    Y = flow_forward(np, tables, Z)
    if origin is None:
        origin = latent_origin(np, params, Z.shape[1], Z.dtype, tables)
    return np.sum((Y - origin) ** 2, axis=1)
