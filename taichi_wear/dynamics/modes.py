"""Natural frequencies and mode types of the linear time-invariant model (mean mesh
stiffness), classified as in Lin & Parker (1999): rotational (central members only rotate,
all planets move alike), translational (central members only translate, frequencies
doubled), planet modes (central members at rest; exist for N >= 4)."""

from __future__ import annotations

import numpy as np
from scipy import linalg

from .model import PlanetaryModel


def natural_modes(model: PlanetaryModel, k_sp_N_per_m: float, k_rp_N_per_m: float):
    """(frequencies [Hz] ascending, mode shapes [ndof, ndof] as columns, M-normalised)."""
    K = model.stiffness_matrix(k_sp_N_per_m, k_rp_N_per_m)
    M = np.diag(model.mass_kg)
    w2, phi = linalg.eigh(K, M)
    return np.sqrt(np.clip(w2, 0, None)) / (2 * np.pi), phi


def classify(model: PlanetaryModel, phi: np.ndarray, tol: float = 1e-6) -> list[str]:
    """'rotational', 'translational' or 'planet' for each mode shape."""
    central = model.dofs.central  # sun, ring, carrier (layouts.dof_layout)
    central_t = [row for d in central for row in (d.x, d.y)]
    central_r = [d.u for d in central]
    m = model.mass_kg
    kinds = []
    for j in range(phi.shape[1]):
        v = phi[:, j]
        e = m * v**2
        et, er = e[central_t].sum() / e.sum(), e[central_r].sum() / e.sum()
        if et < tol and er < tol:
            kinds.append("planet")
        elif et < tol:
            kinds.append("rotational")
        elif er < tol:
            kinds.append("translational")
        else:
            kinds.append("mixed")
    return kinds


def mode_table(model: PlanetaryModel, k_sp_N_per_m: float, k_rp_N_per_m: float, rel_tol: float = 1e-6):
    """Distinct natural frequencies with multiplicity and type: list of dicts."""
    f, phi = natural_modes(model, k_sp_N_per_m, k_rp_N_per_m)
    out = []
    j = 0
    while j < len(f):
        k = j + 1
        while k < len(f) and abs(f[k] - f[j]) <= rel_tol * max(f[j], 1.0):
            k += 1
        # a degenerate group: classify on the group (any basis of it mixes types only if
        # the types differ, which LP1999 shows they do not)
        kinds = set(classify(model, phi[:, j:k]))
        out.append({"frequency_Hz": float(f[j]), "multiplicity": k - j,
                    "type": kinds.pop() if len(kinds) == 1 else "mixed"})
        j = k
    return out
