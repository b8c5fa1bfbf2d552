"""Mesh stiffness of ISO 6336-1:2019, Method B (single stiffness c' and mesh stiffness
c_gamma_alpha of spur gears), a cross-check of the potential-energy TVMS.
Coefficients as restated in docs/model.md section 2.
"""

from __future__ import annotations


# ISO 6336-1, Table: q' = C1 + C2/z_n1 + C3/z_n2 + C4 x1 + C5 x1/z_n1 + C6 x2 + C7 x2/z_n2
# + C8 x1^2 + C9 x2^2  [mm um / N]
C = (0.04723, 0.15551, 0.25791, -0.00635, -0.11654, -0.00193, -0.24188, 0.00529, 0.00182)
C_M = 0.8   # theoretical-to-measured correction factor
C_R = 1.0   # solid gear blanks


def basic_rack_factor(dedendum_coefficient: float = 1.25, pressure_angle_deg: float = 20.0) -> float:
    """C_B = [1 + 0.5 (1.2 - h_fP/m)] [1 - 0.02 (20 - alpha_n)]; 0.975 for the standard rack."""
    return (1 + 0.5 * (1.2 - dedendum_coefficient)) * (1 - 0.02 * (20.0 - pressure_angle_deg))


def mesh_stiffness_N_per_m(z1: int, z2: int, internal: bool, contact_ratio: float,
                           face_width_m: float, x1: float = 0.0, x2: float = 0.0,
                           dedendum_coefficient: float = 1.25, pressure_angle_deg: float = 20.0):
    """(c' b, c_gamma_alpha b) [N/m]: single-pair and mean mesh stiffness of ISO 6336-1 B.

    For an internal gear z_n2 is taken as infinite (the C3 and C7 terms vanish), our reading
    of the standard's rule for internal gears.
    """
    inv_z2 = 0.0 if internal else 1.0 / z2
    q = (C[0] + C[1] / z1 + C[2] * inv_z2 + C[3] * x1 + C[4] * x1 / z1 + C[5] * x2
         + C[6] * x2 * inv_z2 + C[7] * x1**2 + C[8] * x2**2)
    c_th = 1.0 / q  # N/(mm um)
    c_single = c_th * C_M * C_R * basic_rack_factor(dedendum_coefficient, pressure_angle_deg)
    c_mesh = c_single * (0.75 * contact_ratio + 0.25)
    to_N_per_m = 1e9 * face_width_m  # N/(mm um) x width -> N/m
    return c_single * to_N_per_m, c_mesh * to_N_per_m
