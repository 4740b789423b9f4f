import numpy as np
import pytest
from numpy.testing import assert_allclose
from sklearn.metrics import mean_squared_error

from plyds_sklearn.metrics import paper_mse


@pytest.mark.parametrize("n_dims", [1, 2, 3])
def test_paper_mse_is_half_dims_times_sklearn_mse(n_dims):
    rng = np.random.default_rng(n_dims)
    y, yhat = rng.normal(size=(100, n_dims)), rng.normal(size=(100, n_dims))
    assert_allclose(paper_mse(y, yhat), n_dims / 2 * mean_squared_error(y, yhat))


def test_paper_mse_shape_mismatch():
    with pytest.raises(ValueError, match="same shape"):
        paper_mse(np.zeros((3, 2)), np.zeros((3, 1)))
