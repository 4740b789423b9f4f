"""Metrics of motion-policy evaluation (their definitions: "Evaluation metrics"
on the Theory page of the documentation).

Velocity errors with scorers for ``scoring=`` (:func:`paper_mse`,
:func:`velocity_rmse`, :func:`velocity_cosine_error`), rollout errors against
demonstrations (:func:`dtw_distance`, :func:`relative_dtw_distance`,
:func:`swept_error_area`,
:func:`final_point_error`, :func:`rollout_mse`, :func:`reproduction_errors`,
:func:`make_rollout_scorer`, with each demonstration's time step from
:func:`sample_interval`) and :func:`stability_rate`
(:func:`make_stability_scorer`).
"""

from ._scores import (
    paper_mse,
    paper_mse_scorer,
    velocity_cosine_error,
    velocity_cosine_scorer,
    velocity_rmse,
    velocity_rmse_scorer,
)
from ._trajectories import (
    dtw_distance,
    final_point_error,
    make_rollout_scorer,
    make_stability_scorer,
    path_length,
    relative_dtw_distance,
    reproduction_errors,
    rollout_mse,
    sample_interval,
    split_demonstrations,
    stability_rate,
    swept_error_area,
)

__all__ = [
    "dtw_distance",
    "final_point_error",
    "make_rollout_scorer",
    "make_stability_scorer",
    "paper_mse",
    "paper_mse_scorer",
    "path_length",
    "relative_dtw_distance",
    "reproduction_errors",
    "rollout_mse",
    "sample_interval",
    "split_demonstrations",
    "stability_rate",
    "swept_error_area",
    "velocity_cosine_error",
    "velocity_cosine_scorer",
    "velocity_rmse",
    "velocity_rmse_scorer",
]
