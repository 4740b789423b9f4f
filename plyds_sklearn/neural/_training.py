"""Fitting the SDS-EF weights with PyTorch (imported only when a fit needs it)."""

import contextlib
import threading

import numpy as np

from ._flow import LOSSES, coupling_tables, flow_velocity, latent_origin
from .._core._threads import one_blas_thread
from ..utils._optional import import_optional

__all__ = ["LOSSES", "fit_flow"]

# the weights the optimiser changes; the random features stay fixed
LEARNED = ("weight_scale", "weight_shift")


def _data_loss(torch, residual, weights, loss):
    """Weighted mean over samples of the squared error (summed over
    coordinates) or of the smooth-L1 error (PyTorch's, ``beta=1``, averaged
    over coordinates, as the original's ``nn.SmoothL1Loss``)."""
    if loss == "squared":
        per_sample = torch.sum(residual**2, dim=1)
    else:
        size = residual.abs()
        per_sample = torch.mean(torch.where(size < 1.0, 0.5 * residual**2, size - 0.5), dim=1)
    return weights @ per_sample


@contextlib.contextmanager
def _one_thread(torch):
    """PyTorch and BLAS on one thread, from the main thread (both settings are
    process-wide). An epoch's arrays are a thousand rows by a few hundred
    columns: 100 epochs on Sine took 7.3 s on one thread against 11.5 s on
    two on the idle 2-core reference machine, 7.1 s against 28 s beside a
    busy core."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        with one_blas_thread():
            yield
    finally:
        torch.set_num_threads(previous)


def fit_flow(params, Z, Zdot, weights, **options):
    """Adam on the weighted velocity error, full batch, in float32, on one
    thread (:func:`_one_thread`); the parameters as :func:`_fit_flow`'s."""
    torch = import_optional("torch", extra="neural", caller="SDSEFRegressor.fit")
    with _one_thread(torch):
        return _fit_flow(torch, params, Z, Zdot, weights, **options)


def _fit_flow(torch, params, Z, Zdot, weights, *, learning_rate, max_iter, l2, clip_value,
              n_iter_no_change, tol, potential="quadratic", delta=0.0, loss="squared"):
    """Adam on the weighted velocity error, full batch, in float32.

    Parameters
    ----------
    params : dict of ndarray
        Initial parameters (:func:`~plyds_sklearn.neural._flow.init_flow_parameters`).
    Z, Zdot : ndarray of shape (n_samples, n_dims)
        Normalised positions and velocities.
    weights : ndarray of shape (n_samples,)
        Sample weights summing to one.
    learning_rate, max_iter, l2, clip_value : float, int, float, float
        Adam's step, epochs, the L2 weight on the learned parameters, and the
        bound on each gradient entry.
    n_iter_no_change, tol : int, float
        Stop when the loss has not improved by ``tol`` (relative) for that
        many epochs.
    potential, delta : str, float
        The latent potential and its smoothing radius
        (:func:`~plyds_sklearn.neural._flow.flow_velocity`).
    loss : {"squared", "smooth_l1"}
        :func:`_data_loss`.

    Returns
    -------
    params : dict of ndarray
        The parameters of the lowest training loss seen.
    losses : ndarray
        Training loss per epoch.
    breakdown : str or None
        Why training stopped before convergence or ``max_iter``, when it did
        for a numerical reason: a non-finite loss (an exponential scale of a
        coupling layer under- or overflowing in float32); the parameters
        returned are then those of the lowest loss before it.
    """
    tensors = {key: torch.tensor(value, dtype=torch.float32) for key, value in params.items()}
    learned = [tensors[key] for key in tensors if key in LEARNED or key.startswith("speed_")]
    for tensor in learned:
        tensor.requires_grad_(True)
    Z_t = torch.tensor(Z, dtype=torch.float32)
    Zdot_t = torch.tensor(Zdot, dtype=torch.float32)
    w_t = torch.tensor(weights, dtype=torch.float32)
    optimizer = torch.optim.Adam(learned, lr=learning_rate)
    best, best_loss, stall, losses, breakdown = None, np.inf, 0, [], None
    workspace = {}  # the features' arrays, reused from epoch to epoch
    for epoch in range(max_iter):
        optimizer.zero_grad()
        tables = coupling_tables(torch, tensors)
        origin = latent_origin(torch, tensors, Z_t.shape[1], Z_t.dtype, tables, workspace)
        field = flow_velocity(torch, tensors, Z_t, origin, potential=potential, delta=delta,
                              tables=tables, workspace=workspace)
        data_loss = _data_loss(torch, field - Zdot_t, w_t, loss)
        total = data_loss + l2 * sum(torch.sum(t**2) for t in learned)
        value = float(total.detach())
        losses.append(value)
        if not np.isfinite(value):
            breakdown = f"the training loss became {value} at epoch {epoch}"
            break
        if value < best_loss * (1 - tol):
            best = {key: t.detach().clone() for key, t in tensors.items()}
            best_loss, stall = value, 0
        else:
            stall += 1
            if stall >= n_iter_no_change:
                break
        total.backward()
        torch.nn.utils.clip_grad_value_(learned, clip_value)
        optimizer.step()
    if best is None:
        best = tensors
    return ({key: t.detach().double().numpy() for key, t in best.items()},
            np.array(losses), breakdown)
