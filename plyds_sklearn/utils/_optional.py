"""Late imports of optional dependencies, with an error that names the extra."""

import importlib

__all__ = ["import_optional"]


def import_optional(name, *, extra, caller):
    """Import module ``name`` or explain which extra of plyds-sklearn provides it.

    Parameters
    ----------
    name : str
        Module to import, e.g. ``"matplotlib.pyplot"``.
    extra : str
        The optional-dependency group that installs it, e.g. ``"plot"``.
    caller : str
        What needs it, for the error message.

    Raises
    ------
    ImportError
        ``"<caller> needs <name>, which is not installed; install it with:
        pip install 'plyds-sklearn[<extra>]'"``.
    """
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        raise ImportError(
            f"{caller} needs {name}, which is not installed; install it with: "
            f"pip install 'plyds-sklearn[{extra}]'"
        ) from exc
