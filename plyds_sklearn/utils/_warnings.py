"""Warnings attributed to the user's line, not to the package's internals."""

import os
import sys
import warnings
from pathlib import Path

import sklearn

__all__ = ["warn_user"]

# frames in these folders are the package's own or scikit-learn's wrappers
# (``_fit_context``, the model-selection loops) between the user and the warning
# (with the separator: a user's "plyds_sklearn_demo/" folder is not internal)
_INTERNAL = (str(Path(__file__).resolve().parents[1]) + os.sep,
             str(Path(sklearn.__file__).resolve().parent) + os.sep)


def warn_user(message, category=UserWarning):
    """``warnings.warn`` at the first frame of the stack outside this package
    and scikit-learn: the user's call (``fit``, ``from_dict``, ...), however
    deep inside the package the warning is raised.

    Examples
    --------
    >>> import warnings
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     warn_user("a warning")
    >>> caught[0].filename.endswith("_warnings.py")
    False
    """
    frame, level = sys._getframe(0), 1
    while frame is not None and frame.f_code.co_filename.startswith(_INTERNAL):
        frame, level = frame.f_back, level + 1
    warnings.warn(message, category, stacklevel=level)
