"""The B-spline arc-length table's span-wise basis: the same bits as the full Cox-de Boor."""

import numpy as np
import pytest

from fabgen.geometry.curves import _sorted_basis, bspline_basis, clamped_uniform_knots


@pytest.mark.parametrize(("n_ctrl", "degree"), [(2, 1), (4, 2), (4, 3), (8, 5), (13, 6), (30, 3)])
def test_sorted_basis_has_the_bits_of_bspline_basis(n_ctrl, degree):
    knots = clamped_uniform_knots(n_ctrl, degree)
    # every span, parameters on the knots themselves and the end parameter 1
    u = np.unique(np.concatenate([np.linspace(0.0, 1.0, 4097), knots]))
    full = bspline_basis(u, knots, degree)
    fast = _sorted_basis(u, knots, degree)
    assert fast.shape == full.shape
    assert np.array_equal(fast, full)
    nonzero = full != 0
    assert full[nonzero].tobytes() == fast[nonzero].tobytes()
    assert (np.count_nonzero(fast, axis=1) <= degree + 1).all()
