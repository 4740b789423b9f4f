import numpy as np
import pytest
from numpy.testing import assert_allclose

from plyds_sklearn._core._conic import (
    SOLVER_TOLERANCE,
    ProgramBuilder,
    default_direct_solve_method,
    solve_conic,
    triangle_indices,
    triangle_to_matrix,
)


def _nearest_psd_program(target):
    # min 1/2 |X - target|_F^2 over PSD X with X >= 0.1 I, written on the triangle
    n = target.shape[0]
    rows, cols = triangle_indices(n)
    weight = np.where(rows == cols, 1.0, np.sqrt(2.0))
    builder = ProgramBuilder()
    builder.add_variables("X", rows.size)
    builder.add_least_squares({"X": np.diag(weight)}, weight * target[rows, cols])
    builder.add_psd_triangle("X", n, shift=0.1)
    return builder


def test_clarabel_direct_and_cvxpy_agree_with_projection():
    rng = np.random.default_rng(0)
    M = rng.normal(size=(4, 4))
    target = (M + M.T) / 2
    builder = _nearest_psd_program(target)
    direct = solve_conic(builder.build())
    through_cvxpy = solve_conic(builder.build(), backend="cvxpy")
    assert direct.success and through_cvxpy.success
    # closed form: clip eigenvalues at 0.1
    vals, vecs = np.linalg.eigh(target)
    expected = (vecs * np.maximum(vals, 0.1)) @ vecs.T
    for solution in (direct, through_cvxpy):
        X = triangle_to_matrix(builder.block(solution.x, "X"), 4)
        assert_allclose(X, expected, atol=1e-6)


@pytest.mark.parametrize("method", ["qdldl", "faer"])
def test_kkt_factorisations_agree(method):
    # the default factorisation (faer where Clarabel has it) and the others
    # reach the same solution, to the solver's tolerance
    if method == "faer" and default_direct_solve_method() != "faer":
        pytest.skip("this Clarabel build has no faer")
    rng = np.random.default_rng(1)
    M = rng.normal(size=(6, 6))
    builder = _nearest_psd_program((M + M.T) / 2)
    default = solve_conic(builder.build())
    chosen = solve_conic(builder.build(), solver_options={"direct_solve_method": method})
    assert default.success and chosen.success
    assert_allclose(chosen.x, default.x, atol=100 * SOLVER_TOLERANCE * np.abs(default.x).max())


def test_infeasible_program_reports_failure():
    builder = ProgramBuilder()
    builder.add_variables("x", 1)
    builder.add_inequality({"x": [[1.0]]}, [-1.0])  # x <= -1
    builder.add_inequality({"x": [[-1.0]]}, [-1.0])  # x >= 1
    solution = solve_conic(builder.build())
    assert not solution.success
    assert solution.x is None
    assert "Infeasible" in solution.status


def test_builder_rejects_wrong_block_shape():
    builder = ProgramBuilder()
    builder.add_variables("x", 2)
    builder.add_equality({"x": [[1.0, 2.0, 3.0]]}, [0.0])
    with pytest.raises(ValueError, match="expected"):
        builder.build()


def test_unknown_backend():
    builder = _nearest_psd_program(np.eye(2))
    with pytest.raises(ValueError, match="backend"):
        solve_conic(builder.build(), backend="mosek-direct")


def test_a_failed_factorisation_is_retried_with_more_regularisation(monkeypatch):
    # nearly dependent constraints can make Clarabel's KKT factorisation fail
    # at its default regularisation: the solve is repeated once at 1e-7
    import clarabel

    real = clarabel.DefaultSolver
    seen = []

    class FirstSolveFails:
        def __init__(self, P, q, A, b, cones, settings):
            seen.append(settings.static_regularization_constant)
            self.solver = real(P, q, A, b, cones, settings)
            self.fail = len(seen) == 1

        def solve(self):
            result = self.solver.solve()
            if not self.fail:
                return result

            class Failed:
                status, x, solve_time, iterations = "NumericalError", None, 0.0, 0

            return Failed()

    monkeypatch.setattr(clarabel, "DefaultSolver", FirstSolveFails)
    rng = np.random.default_rng(2)
    M = rng.normal(size=(3, 3))
    solution = solve_conic(_nearest_psd_program((M + M.T) / 2).build())
    assert solution.success and solution.retried
    assert seen[1] == 1e-7 and seen[0] < seen[1]
