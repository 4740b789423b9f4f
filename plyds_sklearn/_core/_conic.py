"""Conic programs in matrix form, solved by Clarabel directly or through cvxpy.

Every convex step of the package (the f-step, the V-steps) is a problem

    minimise    1/2 |F x - g|^2 + c^T x
    subject to  b - A x  in  K = K_1 x K_2 x ...

with cones ``zero`` (equalities), ``nonneg`` and ``psd`` (a symmetric matrix
stored as its upper triangle, column by column, off-diagonal entries scaled
by sqrt(2): Clarabel's ``PSDTriangleConeT`` convention).

The problems are built once as sparse matrices by :class:`ProgramBuilder`.
``solver="CLARABEL"`` hands them to Clarabel's own interface; any other name
goes through cvxpy (``cvxpy.Problem`` on the same matrices), which also solves
with Clarabel for cross-checks (``backend="cvxpy"``). The direct path exists
because cvxpy's compilation alone costs several times Clarabel's solve on
these small programs (see ``benchmarks/bench_fit_time.py``).
"""

from dataclasses import dataclass, field
from functools import lru_cache
from time import perf_counter

import numpy as np
from scipy import sparse

__all__ = [
    "check_solver",
    "ConicProgram",
    "ConicSolution",
    "default_direct_solve_method",
    "ProgramBuilder",
    "SOLVER_TOLERANCE",
    "solve_conic",
    "triangle_indices",
    "triangle_to_matrix",
]

_SQRT2 = np.sqrt(2.0)
# a least-squares factor with more nonzeros than this fraction is multiplied densely
_DENSE_FRACTION = 0.2


def triangle_indices(size):
    """Row and column of each upper-triangle entry, column by column.

    Examples
    --------
    >>> rows, cols = triangle_indices(3)
    >>> list(zip(rows.tolist(), cols.tolist()))
    [(0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2)]
    """
    cols, rows = np.nonzero(np.tril(np.ones((size, size), dtype=bool)))
    return rows, cols


def triangle_to_matrix(values, size):
    """Symmetric matrix from its (unscaled) upper-triangle entries."""
    rows, cols = triangle_indices(size)
    matrix = np.zeros((size, size))
    matrix[rows, cols] = values
    matrix[cols, rows] = values
    return matrix


def _triangle_scaling(size):
    rows, cols = triangle_indices(size)
    return np.where(rows == cols, 1.0, _SQRT2)


# Clarabel's stopping tolerances (relative gap, absolute gap, feasibility) on
# the direct path, unless solver_options set them. Clarabel's own default is
# 1e-8; every solution is verified independently with margins well above
# 1e-7 (HIGH_DEGREE_MARGIN), and the last decade of accuracy cost 14% of the
# iterations on 14 LASA motions (benchmarks/README.md, "Speed"). Tests derive
# their tolerances from this value.
SOLVER_TOLERANCE = 1e-7
_TOLERANCE_SETTINGS = ("tol_gap_rel", "tol_gap_abs", "tol_feas")

# Clarabel statuses after which a solve is retried once with more regularisation
_RETRY_STATUSES = ("NumericalError", "InsufficientProgress")
_RETRY_REGULARIZATION = 1e-7


@dataclass
class ConicProgram:
    """A conic program in the matrix form of the module docstring."""

    n_vars: int
    F: sparse.csr_matrix
    g: np.ndarray
    c: np.ndarray
    A: sparse.csc_matrix
    b: np.ndarray
    cones: list = field(default_factory=list)  # (kind, size) in row order


@dataclass
class ConicSolution:
    """What a solve returned: the point, the solver's status and timings."""

    x: np.ndarray | None
    status: str
    success: bool
    solver: str
    solve_time: float
    setup_time: float
    iterations: int | None = None
    retried: bool = False


class ProgramBuilder:
    """Assemble a :class:`ConicProgram` from named blocks of variables.

    Examples
    --------
    Minimise ``x0 + x1`` with ``[[x0, 1], [1, x1]]`` positive semidefinite:

    >>> builder = ProgramBuilder()
    >>> builder.add_variables("X", 3)  # triangle of a 2x2 matrix
    >>> builder.add_linear_cost("X", [1.0, 0.0, 1.0])
    >>> builder.add_equality({"X": [[0.0, 1.0, 0.0]]}, [1.0])
    >>> builder.add_psd_triangle("X", 2)
    >>> solution = solve_conic(builder.build())
    >>> round(float(solution.x[0] + solution.x[2]), 6)
    2.0
    """

    def __init__(self):
        self._blocks = {}
        self._n_vars = 0
        self._rows = []  # (kind, size, {block: matrix}, rhs)
        self._ls = []  # ({block: matrix}, target)
        self._linear = {}

    def add_variables(self, name, size):
        """Declare a block of ``size`` variables called ``name``."""
        if name in self._blocks:
            raise ValueError(f"variable block {name!r} already exists")
        self._blocks[name] = slice(self._n_vars, self._n_vars + size)
        self._n_vars += size

    def block(self, x, name):
        """The values of block ``name`` in a solution vector ``x``."""
        return x[self._blocks[name]]

    def _add_rows(self, kind, matrices, rhs):
        rhs = np.atleast_1d(np.asarray(rhs, dtype=float))
        self._rows.append((kind, rhs.size, matrices, rhs))

    def add_equality(self, matrices, rhs):
        """Constrain ``sum_b matrices[b] @ x_b == rhs``."""
        self._add_rows("zero", matrices, rhs)

    def add_inequality(self, matrices, rhs):
        """Constrain ``sum_b matrices[b] @ x_b <= rhs``."""
        self._add_rows("nonneg", matrices, rhs)

    def add_psd_triangle(self, name, size, *, shift=0.0, margin=None, margin_mask=None):
        """Constrain ``mat(x_name) - shift - diag(x_margin * margin_mask)`` to be PSD.

        ``x_name`` holds the unscaled upper triangle of a ``size x size``
        symmetric matrix, in the order of :func:`triangle_indices`. ``shift``
        is a number or one value per diagonal entry (a diagonal shift), or a
        symmetric ``size x size`` matrix; ``margin`` optionally names a
        one-variable block added to the diagonal entries where
        ``margin_mask`` is true (all by default), to maximise a margin.
        """
        scale = _triangle_scaling(size)
        rows, cols = triangle_indices(size)
        on_diagonal = rows == cols
        shift = np.asarray(shift, dtype=float)
        if shift.ndim == 2:
            shift_tri = shift[rows, cols]
        else:
            shift_tri = np.zeros(rows.size)
            shift_tri[on_diagonal] = np.broadcast_to(shift, (size,))
        # b - A x = scale * (x - shift) - x_margin * mask
        matrices = {name: -sparse.diags(scale)}
        if margin is not None:
            mask = np.ones(size) if margin_mask is None else np.asarray(margin_mask, float)
            mask_tri = np.zeros(rows.size)
            mask_tri[on_diagonal] = mask
            matrices[margin] = mask_tri[:, None]
        self._rows.append(("psd", size, matrices, -scale * shift_tri))

    def add_least_squares(self, matrices, target):
        """Add ``1/2 |sum_b matrices[b] @ x_b - target|^2`` to the objective."""
        self._ls.append((matrices, np.asarray(target, dtype=float).ravel()))

    def add_linear_cost(self, name, cost):
        """Add ``cost @ x_name`` to the objective."""
        cost = np.broadcast_to(np.asarray(cost, dtype=float), (self._size(name),))
        self._linear[name] = self._linear.get(name, 0.0) + cost

    def _size(self, name):
        block = self._blocks[name]
        return block.stop - block.start

    def _stack(self, matrices, n_rows):
        pieces = []
        for name, block in self._blocks.items():
            if name in matrices:
                m = sparse.csr_matrix(matrices[name])
                if m.shape != (n_rows, block.stop - block.start):
                    raise ValueError(
                        f"block {name!r}: matrix of shape {m.shape}, expected "
                        f"{(n_rows, block.stop - block.start)}"
                    )
                pieces.append(m)
            else:
                pieces.append(sparse.csr_matrix((n_rows, block.stop - block.start)))
        return sparse.hstack(pieces, format="csr")

    def build(self):
        """The assembled :class:`ConicProgram`."""
        A_parts, b_parts, cones = [], [], []
        for kind, size, matrices, rhs in self._rows:  # size: PSD order or rows
            A_parts.append(self._stack(matrices, rhs.size))
            b_parts.append(rhs)
            cones.append((kind, size))
        if self._ls:
            F = sparse.vstack(
                [self._stack(m, t.size) for m, t in self._ls], format="csr"
            )
            g = np.concatenate([t for _, t in self._ls])
        else:
            F, g = sparse.csr_matrix((0, self._n_vars)), np.zeros(0)
        c = np.zeros(self._n_vars)
        for name, cost in self._linear.items():
            c[self._blocks[name]] += cost
        return ConicProgram(
            n_vars=self._n_vars,
            F=F,
            g=g,
            c=c,
            A=sparse.vstack(A_parts, format="csc"),
            b=np.concatenate(b_parts),
            cones=cones,
        )


# cvxpy solvers that handle semidefinite cones
_SDP_SOLVERS = ("CLARABEL", "SCS", "MOSEK", "CVXOPT", "COPT", "SDPA")


def check_solver(solver, solver_options=None):
    """Reject an unknown or missing solver, or unknown Clarabel settings, before any work.

    Parameters
    ----------
    solver : str
        A cvxpy solver name for semidefinite programs.
    solver_options : dict, default=None
        With ``solver="CLARABEL"`` (Clarabel's own interface) the keys must be
        Clarabel settings; other solvers take cvxpy ``solve`` keywords, which
        cvxpy checks.

    Raises
    ------
    ValueError
        The message lists what is valid.

    Examples
    --------
    >>> check_solver("CLARABEL", {"max_iter": 50})
    >>> check_solver("NO_SUCH_SOLVER")
    Traceback (most recent call last):
    ...
    ValueError: solver='NO_SUCH_SOLVER' is not a semidefinite solver cvxpy knows; ...
    """
    name = str(solver).upper()
    if name not in _SDP_SOLVERS:
        raise ValueError(
            f"solver={solver!r} is not a semidefinite solver cvxpy knows; use one of "
            f"{', '.join(_SDP_SOLVERS)} (installed here: {', '.join(_installed_sdp_solvers())})."
        )
    if name != "CLARABEL" and name not in _installed_sdp_solvers():
        raise ValueError(
            f"solver={solver!r} is not installed; installed semidefinite solvers: "
            f"{', '.join(_installed_sdp_solvers())}."
        )
    if name == "CLARABEL" and solver_options:
        import clarabel

        valid = sorted(key for key in dir(clarabel.DefaultSettings()) if not key.startswith("_")
                       and key != "default")
        unknown = sorted(set(solver_options) - set(valid))
        if unknown:
            raise ValueError(
                f"unknown Clarabel setting(s) {', '.join(map(repr, unknown))} in "
                f"solver_options; valid settings: {', '.join(valid)}."
            )


def _installed_sdp_solvers():
    import cvxpy as cp

    return [name for name in _SDP_SOLVERS if name in cp.installed_solvers()]


def solve_conic(program, solver="CLARABEL", *, backend=None, solver_options=None):
    """Solve a :class:`ConicProgram`.

    Parameters
    ----------
    program : ConicProgram
    solver : str, default="CLARABEL"
        A cvxpy solver name that handles semidefinite cones.
    backend : {"clarabel", "cvxpy"}, default=None
        ``None`` picks Clarabel's own interface for ``solver="CLARABEL"`` and
        cvxpy otherwise.
    solver_options : dict, default=None
        Keyword arguments for the solver (Clarabel settings or cvxpy's
        ``solve`` options). On Clarabel's own interface the stopping
        tolerances ``tol_gap_rel``, ``tol_gap_abs`` and ``tol_feas`` default
        to :data:`SOLVER_TOLERANCE`, and ``direct_solve_method`` to
        :func:`default_direct_solve_method`.

    Returns
    -------
    solution : ConicSolution
        ``success`` is the solver's own claim; callers verify independently.
    """
    solver = solver.upper()
    if backend is None:
        backend = "clarabel" if solver == "CLARABEL" else "cvxpy"
    options = dict(solver_options or {})
    if backend == "clarabel":
        if solver != "CLARABEL":
            raise ValueError(f"backend='clarabel' solves with CLARABEL, got {solver!r}")
        return _solve_clarabel(program, options)
    if backend == "cvxpy":
        return _solve_cvxpy(program, solver, options)
    raise ValueError(f"backend must be 'clarabel' or 'cvxpy'; got {backend!r}")


@lru_cache(maxsize=1)
def default_direct_solve_method():
    """Clarabel's KKT factorisation for these programs: ``"faer"`` when the
    installed Clarabel has it, else ``"qdldl"``.

    faer's supernodal LDL factorises the dense blocks that the Gram matrices
    put into the KKT system much faster than QDLDL (measured with
    ``benchmarks/bench_speed.py``: 1.48x on LASA Angle at the default degrees,
    4.4x on 7-D at ``alpha=2``), with the same iterates up to rounding.
    Builds without it reject the name when a solver is created.
    """
    import clarabel

    settings = clarabel.DefaultSettings()
    settings.verbose = False
    try:
        settings.direct_solve_method = "faer"
        clarabel.DefaultSolver(sparse.csc_matrix((1, 1)), np.ones(1),
                               sparse.csc_matrix(np.ones((1, 1))), np.ones(1),
                               [clarabel.NonnegativeConeT(1)], settings)
    except Exception:  # noqa: BLE001 - any refusal means the build lacks faer
        return "qdldl"
    return "faer"


def _solve_clarabel(program, options):
    import clarabel

    start = perf_counter()
    options = {**dict.fromkeys(_TOLERANCE_SETTINGS, SOLVER_TOLERANCE),
               "direct_solve_method": default_direct_solve_method(), **options}
    F = program.F
    if F.nnz > _DENSE_FRACTION * F.shape[0] * F.shape[1]:
        # a dense factor (the reduced f-step's): BLAS, not a sparse product
        dense = F.toarray()
        P = sparse.triu(sparse.csc_matrix(dense.T @ dense), format="csc")
    else:
        P = sparse.triu((F.T @ F).tocsc(), format="csc")
    q = program.c - F.T @ program.g
    cone_types = {
        "zero": clarabel.ZeroConeT,
        "nonneg": clarabel.NonnegativeConeT,
        "psd": clarabel.PSDTriangleConeT,
    }
    cones = [cone_types[kind](size) for kind, size in program.cones]

    def solve(settings_options):
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        for key, value in settings_options.items():
            setattr(settings, key, value)
        solver = clarabel.DefaultSolver(P, q, program.A, program.b, cones, settings)
        return solver.solve()

    setup_time = perf_counter() - start
    result = solve(options)
    solve_time = float(result.solve_time)
    retried = False
    if (str(result.status) in _RETRY_STATUSES
            and "static_regularization_constant" not in options):
        # nearly dependent constraints (a high degree on few, thin 3-D
        # demonstrations): the KKT factorisation fails at Clarabel's default
        # regularisation (1e-8) and succeeds at 1e-7
        result = solve({**options, "static_regularization_constant": _RETRY_REGULARIZATION})
        solve_time += float(result.solve_time)
        retried = True
    status = str(result.status)
    success = status in ("Solved", "AlmostSolved")
    return ConicSolution(
        x=np.asarray(result.x) if success else None,
        status=status,
        success=success,
        solver="CLARABEL",
        solve_time=solve_time,
        setup_time=setup_time,
        iterations=int(result.iterations),
        retried=retried,
    )


def _solve_cvxpy(program, solver, options):
    import cvxpy as cp

    start = perf_counter()
    x = cp.Variable(program.n_vars)
    objective = program.c @ x
    if program.F.shape[0]:
        objective = objective + 0.5 * cp.sum_squares(program.F @ x - program.g)
    constraints = []
    offset = 0
    for kind, size in program.cones:
        n_rows = size * (size + 1) // 2 if kind == "psd" else size
        A = program.A[offset : offset + n_rows]
        b = program.b[offset : offset + n_rows]
        offset += n_rows
        if kind == "zero":
            constraints.append(A @ x == b)
        elif kind == "nonneg":
            constraints.append(A @ x <= b)
        else:
            constraints.append(_unscaled_matrix(b - A @ x, size) >> 0)
    problem = cp.Problem(cp.Minimize(objective), constraints)
    try:
        problem.solve(solver=solver, **options)
    except cp.error.SolverError as exc:
        return ConicSolution(
            x=None,
            status=f"SolverError: {exc}",
            success=False,
            solver=solver,
            solve_time=float("nan"),
            setup_time=perf_counter() - start,
        )
    total = perf_counter() - start
    stats = problem.solver_stats
    solve_time = stats.solve_time if stats and stats.solve_time else float("nan")
    success = problem.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE)
    return ConicSolution(
        x=np.asarray(x.value) if success and x.value is not None else None,
        status=str(problem.status),
        success=success and x.value is not None,
        solver=solver,
        solve_time=float(solve_time),
        setup_time=total - (solve_time if np.isfinite(solve_time) else 0.0),
        iterations=getattr(stats, "num_iters", None),
    )


def _unscaled_matrix(scaled_triangle, size):
    # vec (column-major) of the symmetric matrix whose scaled triangle is given
    import cvxpy as cp

    rows, cols = triangle_indices(size)
    scale = _triangle_scaling(size)
    n_tri = rows.size
    entries = np.concatenate([rows + size * cols, cols + size * rows])
    sources = np.concatenate([np.arange(n_tri), np.arange(n_tri)])
    weights = np.concatenate([1.0 / scale, 1.0 / scale])
    off = rows != cols
    keep = np.concatenate([np.ones(n_tri, dtype=bool), off])
    lift = sparse.csr_matrix(
        (weights[keep], (entries[keep], sources[keep])), shape=(size * size, n_tri)
    )
    return cp.reshape(lift @ scaled_triangle, (size, size), order="F")
