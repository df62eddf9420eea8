import math

import numpy as np
import pytest

from recopt import units


def test_degree_round_trip_scalar_and_array():
    assert units.deg_to_rad(180.0) == pytest.approx(math.pi, rel=1e-15)
    assert isinstance(units.deg_to_rad(10), float)
    a = np.array([0.0, 12.5, 45.0])
    np.testing.assert_allclose(units.rad_to_deg(units.deg_to_rad(a)), a, rtol=1e-15)


def test_stiffness_units_match_the_seed_numbers():
    # the seed's 0.4 N·m/deg is 0.4 * 180/π ≈ 22.918 N·m/rad
    assert units.nm_per_deg_to_nm_per_rad(0.4) == pytest.approx(22.918311805232928, rel=1e-14)
    assert units.nm_per_rad_to_nm_per_deg(units.nm_per_deg_to_nm_per_rad(0.37)) == (
        pytest.approx(0.37, rel=1e-15))
