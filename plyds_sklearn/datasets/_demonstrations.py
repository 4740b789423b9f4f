"""The package's dataset format, shared by every loader and generator."""

import numpy as np
from sklearn.utils import Bunch

__all__ = ["demonstrations_bunch"]


def demonstrations_bunch(demos, *, return_X_y=False, **fields):
    """Stack demonstrations into ``(data, target, groups)`` with their metadata.

    Parameters
    ----------
    demos : list of Bunch
        One per demonstration, each with ``pos`` and ``vel`` of shape
        (n_samples_i, n_dims) (and any other per-sample arrays). One with
        sample times ``t`` gets ``dt``, its own time step: the demonstrations
        of one data set need not share it, and a rollout compared with one in
        time must use it (:func:`~plyds_sklearn.metrics.reproduction_errors`).
    return_X_y : bool, default=False
        Return ``(data, target)`` only.
    **fields
        Further attributes of the Bunch (``dt``, ``name``, ``DESCR``, ...).

    Returns
    -------
    data : Bunch
        ``data`` (positions), ``target`` (velocities), ``groups``
        (demonstration index of each sample), ``demos``, ``attractor`` (the
        origin) and ``fields``.
    (data, target) : tuple of ndarray
        If ``return_X_y`` is True.
    """
    data = np.vstack([demo.pos for demo in demos])
    target = np.vstack([demo.vel for demo in demos])
    if return_X_y:
        return data, target
    for demo in demos:
        if "t" in demo:
            demo.dt = float(demo.t[1] - demo.t[0])
    groups = np.concatenate([np.full(len(demo.pos), i) for i, demo in enumerate(demos)])
    return Bunch(data=data, target=target, groups=groups, demos=list(demos),
                 attractor=np.zeros(data.shape[1]), **fields)
