"""The classical fourth-order Runge-Kutta method (the paper's integrator, Sec. 2.1), declared
once and used by the Taichi kernel and the NumPy reference alike.

For the second-order system q' = v, v' = a(q, v, t), stage i evaluates
a(q + c_i dt k_q, v + c_i dt k_v, t + c_i dt) with (k_q, k_v) of stage i - 1 (the classical
tableau has only subdiagonal entries a_i,i-1 = c_i), and the step ends with
q += dt / B_DENOMINATOR * sum_i B_NUMERATOR_i k_q,i (likewise v).  The weights are kept as
integers over a common denominator, 1 2 2 1 / 6, so that both implementations do the same
floating-point operations.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ExplicitTableau:
    c: tuple            # stage times as fractions of the step
    b_numerator: tuple  # weights b_i = b_numerator_i / b_denominator
    b_denominator: float
    order: int
    # how far inside the step the first and last stage times are taken, as a fraction of the step:
    # a contact event on a step boundary is then seen from the step's own side (the stiffness
    # jumps there; evaluated exactly on the boundary, both steps would see the same side of it);
    # float32 times of a run (~0.1 s, ulp ~1e-8 s) need a wider inset than float64 ones
    inset: float = 1e-6
    inset_f32: float = 1e-3

    @property
    def stages(self) -> int:
        return len(self.c)

    @property
    def inset_c(self) -> tuple:
        """The stage times at which the time-dependent coefficients are taken: ``c``, with
        0 and 1 moved ``inset`` inside the step."""
        return self.stage_times(self.inset)

    def stage_times(self, inset: float) -> tuple:
        """``c`` with 0 and 1 moved ``inset`` (a fraction of the step) inside the step."""
        return tuple(inset if c == 0.0 else 1.0 - inset if c == 1.0 else c for c in self.c)

    @property
    def b(self) -> tuple:
        return tuple(n / self.b_denominator for n in self.b_numerator)


RK4 = ExplicitTableau(c=(0.0, 0.5, 0.5, 1.0), b_numerator=(1.0, 2.0, 2.0, 1.0), b_denominator=6.0, order=4)
