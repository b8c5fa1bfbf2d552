"""NumPy oracle of the Hertz-zone average of a flank's deviation: the exact segment-by-segment
integral that :func:`taichi_wear.deviation.contact_averaged_deviation_m` approximates at a
cost independent of the flank grid, the reference its test holds it to (tests/test_wear.py).
It serves the tests only: no production module imports it.

The profile e is linear between grid points, so the elliptic-pressure-weighted average over
the zone [rho - h, rho + h] (docs/model.md section 3) is integrated exactly, segment by
segment: with u = (x - rho) / h and e = alpha + beta u on a segment,
int sqrt(1 - u^2) e du = alpha [A] + beta [M] (``ellipse_area``, ``ellipse_moment``); the part
of the zone beyond the flank is left out and the weight renormalised.  Its cost grows with the
number of grid segments under the zone, 2 ceil(max h / dx) + 3 passes over the points.
"""

from __future__ import annotations

import numpy as np

from ..layouts import FlankGrid
from . import _segment_integrals, deviation_at


def contact_averaged_deviation_exact_m(profile_m, grid_row, rho_m, half_width_roll_m):
    """The exact Hertz-zone average [m] of the piecewise-linear profile ``profile_m`` [B, n_prof]
    at rolls ``rho_m`` [m] with half-widths in roll ``half_width_roll_m`` [m] (both broadcast to
    [B, n]); arguments and result as :func:`taichi_wear.deviation.contact_averaged_deviation_m`."""
    B, n = profile_m.shape
    rho = np.broadcast_to(np.asarray(rho_m, dtype=float), (B,) + np.shape(rho_m)[1:])
    h = np.broadcast_to(np.asarray(half_width_roll_m, dtype=float), rho.shape)
    x0, dx = grid_row[FlankGrid.ROLL0], grid_row[FlankGrid.DROLL]
    seg = np.floor((rho - x0) / dx).astype(np.int64)  # the segment holding the centre
    reach = int(np.ceil(np.max(h) / dx)) + 1
    rows = np.arange(B).reshape((B,) + (1,) * (rho.ndim - 1))
    num = np.zeros(rho.shape)
    den = np.zeros(rho.shape)
    with np.errstate(invalid="ignore", divide="ignore"):  # h = 0: no weight, the point value
        for k in range(-reach, reach + 1):  # every segment the zone can touch, each exactly
            num_k, den_k = _segment_integrals(profile_m, rows, rho, h, x0, dx, seg + k)
            num += num_k
            den += den_k
    point = deviation_at(profile_m, grid_row, rho)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 1e-12, num / den, point)
