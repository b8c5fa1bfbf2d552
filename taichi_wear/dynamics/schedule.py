"""Step boundaries of one mesh period that respect the contact events.

A pair's stiffness jumps where it enters and leaves the path of contact, and its friction
reverses at the pitch point; inside a step such a jump makes RK4 first order
(docs/model.md section 10).  These instants are kinematic: pair slot i of mesh m is at roll
START + pos + i p_b with pos = xi0_m + V t (mod p_b), the same for every sample of a batch
at one speed.  So each mesh period has one schedule, shared by the batch: a uniform grid of
M steps whose nearest node is moved onto every event (an event with no free node nearby
adds one), so the steps stay within half a step of uniform and every jump falls on a step
boundary.  The events repeat every mesh period; the schedule is built for the period that
starts at t0 and serves every period after it.
"""

from __future__ import annotations

import numpy as np

from ..layouts import MeshInfo, Node

MERGE = 1e-9  # events closer than this (fraction of a period) are one


def event_phases(info: np.ndarray, xi0: np.ndarray, pitch_roll_m: np.ndarray, roll_speed_m_per_s: float,
                 t0_s: float) -> np.ndarray:
    """Phases in [0, 1) of the mesh period starting at ``t0_s`` [s] at which a pair of any
    mesh enters or leaves the path of contact or crosses its pitch point.

    ``info`` [2, MeshInfo] of the mesh types, ``xi0`` [2N] slot-0 positions at t = 0 [m]
    (``simulate.mesh_phases``; the first half sun-planet, the second ring-planet), ``pitch_roll_m``
    [2] the pitch point's roll on gear 1, ``roll_speed_m_per_s`` V."""
    n_mesh = len(xi0)
    out = []
    for m in range(n_mesh):
        mt = 0 if m < n_mesh // 2 else 1
        start, end, pitch = info[mt, MeshInfo.START], info[mt, MeshInfo.END], info[mt, MeshInfo.PITCH]
        # slot positions: entry at pos = 0 (slot 0 at START), exit where a slot reaches END, pitch point
        targets = np.array([0.0, np.mod(end - start, pitch), np.mod(pitch_roll_m[mt] - start, pitch)])
        pos0 = np.mod(xi0[m] + roll_speed_m_per_s * t0_s, pitch)
        out.append(np.mod((targets - pos0) / pitch, 1.0))
    return np.concatenate(out) if out else np.zeros(0)


def step_schedule(steps_per_period: int, events=()) -> np.ndarray:
    """[M' + 1, Node] boundaries of one period's steps (phase 0 ... 1) for ``steps_per_period``
    M uniform steps with every phase of ``events`` on a boundary: each event takes the
    nearest interior node not yet taken (within half a step), or is added as a node of its
    own (next to the period's ends, or where two events share a nearest node)."""
    M = int(steps_per_period)
    if M < 1:
        raise ValueError(f"steps_per_period = {M}: must be at least 1")
    nodes = np.arange(M + 1) / M
    taken = np.zeros(M + 1, dtype=bool)
    extra = []
    ev = np.sort(np.mod(np.asarray(events, dtype=float), 1.0))
    if len(ev):
        ev = ev[np.r_[True, np.diff(ev) > MERGE]]
    for phi in ev:
        if phi < MERGE or phi > 1.0 - MERGE:  # on the period's own boundary
            continue
        j = int(np.rint(phi * M))
        if 0 < j < M and not taken[j]:
            nodes[j], taken[j] = phi, True
        else:
            extra.append(phi)
    phase = np.unique(np.r_[nodes, extra])
    phase = phase[np.r_[True, np.diff(phase) > MERGE]]
    phase[0], phase[-1] = 0.0, 1.0
    # the nodes an event sits on (the period's two ends are one instant, modulo the period)
    event = np.zeros(len(phase))
    for phi in ev:
        gap = np.abs(phase - phi)
        event[np.minimum(gap, 1.0 - gap) <= MERGE] = 1.0
    return Node.pack(phase=phase, cos=np.cos(2 * np.pi * phase), sin=np.sin(2 * np.pi * phase), event=event)
