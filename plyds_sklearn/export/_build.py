"""Build an exported header with the system C compiler and call it from Python.

For the tests and the benchmark of :func:`~plyds_sklearn.export.to_c`: the
header is included in a small translation unit that loops over a batch of
states, built into a shared library with strict warnings, and loaded with
:mod:`ctypes`.
"""

import ctypes
import shutil
import subprocess
from pathlib import Path

import numpy as np

__all__ = ["compiled_header", "find_compiler"]

_WRAPPER = """#include "{prefix}.h"
void batch_velocity(const double *x, double *xdot, int n)
{{ for (int s = 0; s < n; ++s) {prefix}_velocity(x + s * {n_dims}, xdot + s * {n_dims}); }}
void batch_lyapunov(const double *x, double *v, int n)
{{ for (int s = 0; s < n; ++s) v[s] = {prefix}_lyapunov(x + s * {n_dims}); }}
"""
STRICT_FLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic")


def find_compiler():
    """The system C compiler (``cc``), or None."""
    return shutil.which("cc")


def compiled_header(source, prefix, n_dims, directory, *, compiler=None):
    """Batch evaluators of an exported header, compiled in ``directory``.

    Parameters
    ----------
    source : str
        The header (:func:`~plyds_sklearn.export.to_c`).
    prefix : str
        Its prefix.
    n_dims : int
    directory : path-like
        Where the header, the wrapper and the library are written.
    compiler : str, default=None
        The compiler; ``None`` is :func:`find_compiler`.

    Returns
    -------
    velocity, lyapunov : callable
        ``velocity(X) -> Xdot`` and ``lyapunov(X) -> V`` for arrays of states.
    warnings : str
        What the compiler printed (empty for a clean build).

    Raises
    ------
    RuntimeError
        If no compiler is found or the build fails (with the compiler's output).
    """
    compiler = compiler or find_compiler()
    if compiler is None:
        raise RuntimeError("no C compiler (cc) found")
    directory = Path(directory)
    (directory / f"{prefix}.h").write_text(source)
    (directory / f"{prefix}_batch.c").write_text(_WRAPPER.format(prefix=prefix, n_dims=n_dims))
    library = directory / f"lib{prefix}_batch.so"
    done = subprocess.run(
        [compiler, *STRICT_FLAGS, "-shared", "-fPIC", "-o", str(library),
         str(directory / f"{prefix}_batch.c"), "-lm"], capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"the exported header did not build:\n{done.stderr}")
    lib = ctypes.CDLL(str(library))
    pointer = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
    for name in ("batch_velocity", "batch_lyapunov"):
        getattr(lib, name).argtypes = [pointer, pointer, ctypes.c_int]
        getattr(lib, name).restype = None

    def velocity(X):
        X = np.ascontiguousarray(X, dtype=float)
        out = np.empty_like(X)
        lib.batch_velocity(X, out, len(X))
        return out

    def lyapunov(X):
        X = np.ascontiguousarray(X, dtype=float)
        out = np.empty(len(X))
        lib.batch_lyapunov(X, out, len(X))
        return out

    return velocity, lyapunov, done.stderr
