"""The deviation of a flank in kernels: the same linear interpolation as
:func:`taichi_wear.deviation.deviation_at`, as a Taichi function the stiffness and dynamics
kernels share."""

from ..backend import ti
from ..layouts import FlankGrid


@ti.func
def func_deviation_at(deviation: ti.template(), grid: ti.template(), b, flank, rho):
    """Deviation [m] (relief plus wear) of ``flank`` of sample ``b`` at roll ``rho`` [m]:
    linear between grid points, zero outside; ``flank`` < 0: none.  Untyped so that the
    float32 and float64 kernels share it."""
    val = 0.0
    if flank >= 0:
        n = deviation.shape[2]
        idx = (rho - grid[flank, FlankGrid.ROLL0]) / grid[flank, FlankGrid.DROLL]
        if idx >= 0.0 and idx <= n - 1:
            i0 = ti.min(ti.max(int(ti.floor(idx)), 0), n - 2)
            f = idx - i0
            val = (1.0 - f) * deviation[b, flank, i0] + f * deviation[b, flank, i0 + 1]
    return val
