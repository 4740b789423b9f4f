"""The one place that imports scikit-learn's private helpers.

They are stable since scikit-learn 1.6 (the version pinned in pyproject.toml);
if scikit-learn moves them, only this file changes.
"""

from sklearn.base import _fit_context
from sklearn.utils._param_validation import (
    HasMethods,
    Interval,
    InvalidParameterError,
    StrOptions,
    validate_parameter_constraints,
)
from sklearn.utils.validation import check_is_fitted, validate_data

__all__ = ["HasMethods", "Interval", "InvalidParameterError", "StrOptions", "_fit_context",
           "check_is_fitted", "validate_data", "validate_parameter_constraints"]
