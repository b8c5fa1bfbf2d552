"""Named layouts of the packed float arrays that the host fills, the Taichi kernels read and
the NumPy references read back: one :class:`Layout` per array, so a column can never mean
two things.  A member's value is its column; ``Layout.pack(**columns)`` builds the array
from named columns (every member given, none extra), and kernels index with the members
themselves (``par[b, SampleParam.TORQUE]``), which Taichi folds to constants.

The batch axis, where an array has one, is always first.
"""

from __future__ import annotations

import enum

import numpy as np


class Layout(enum.IntEnum):
    """Columns of a packed array (subclass with the members in column order)."""

    @classmethod
    def size(cls) -> int:
        return len(cls)

    @classmethod
    def pack(cls, dtype=np.float64, **columns) -> np.ndarray:
        """[..., len(cls)] from one array (or scalar) per member, broadcast together."""
        names = {m.name.lower() for m in cls}
        given = set(columns)
        if given != names:
            raise ValueError(f"{cls.__name__}.pack: missing {sorted(names - given)}, unknown {sorted(given - names)}")
        vals = np.broadcast_arrays(*(np.asarray(columns[m.name.lower()], dtype=dtype) for m in cls))
        return np.ascontiguousarray(np.stack(vals, axis=-1))


class SampleParam(Layout):
    """Per-sample parameters of the dynamics kernel, [B, size]."""

    TORQUE = 0      # sun input torque [N m]
    SPEED = 1       # sun speed [rad/s]
    MU = 2          # friction coefficient [-]
    INV_V0 = 3      # 1 / friction regularisation speed [s/m]
    C_SP = 4        # sun-planet mesh damping [N s/m] (Eq. 16)
    C_RP = 5        # ring-planet mesh damping [N s/m] (Eq. 16)


class MeshInfo(Layout):
    """Contact bookkeeping of the two mesh types (row 0 sun-planet, 1 ring-planet), [2, size]."""

    START = 0       # roll of gear 1 (sun / ring) where contact starts [m]
    END = 1         # roll where contact ends [m]
    PITCH = 2       # base pitch [m]
    SLOTS = 3       # pair slots (most tooth pairs in contact at once)
    TAB0 = 4        # roll of the first stiffness-table point [m]
    TAB_DX = 5      # table spacing [m]
    TAB_INV_DX = 6  # 1 / table spacing [1/m]
    INV_PITCH = 7   # 1 / base pitch [1/m]


class GeoScalar(Layout):
    """Scalars of the lumped model the dynamics kernel needs, [size]."""

    R_SUN = 0       # sun base radius [m]
    R_RING = 1      # ring base radius [m]
    R_CARRIER = 2   # carrier radius (centre distance) [m]
    R_PLANET = 3    # planet base radius [m]
    RATIO = 4       # sun / carrier speed ratio [-]
    K_PLANET = 5    # planet bearing stiffness [N/m]
    C_PLANET = 6    # planet bearing damping [N s/m]


class RowScalar(Layout):
    """Geometry scalars of the mesh rows J, G0, G1 (``PlanetaryModel.mesh_rows``), [size]."""

    SIN_A_SP = 0    # sin of the sun-planet pressure angle
    COS_A_SP = 1
    SIN_A_RP = 2    # sin of the ring-planet pressure angle
    COS_A_RP = 3
    L_SP_RP = 4     # sun-planet line of action / planet base radius [-]
    L_RP_RP = 5     # ring-planet line of action / planet base radius [-]
    INV_RS = 6      # 1 / sun base radius [1/m]
    INV_RR = 7      # 1 / ring base radius [1/m]
    INV_RP = 8      # 1 / planet base radius [1/m]


class Stat(Layout):
    """Running statistics of a recorded channel, [B, n_channels, size]."""

    SUM = 0
    SUM_SQ = 1
    MIN = 2
    MAX = 3


class Energy(Layout):
    """Work integrals over the recorded periods [J], [B, size] (fixed frame)."""

    INPUT = 0       # sun torque x sun speed
    OUTPUT = 1      # carrier load torque x carrier speed
    FRICTION = 2    # sliding friction losses
    DAMPING = 3     # mesh and bearing damping losses


class PairContact(Layout):
    """One pair slot's contact at a recorded instant, handed from the dynamics to the wear
    integrals through a per-sample scratch row [B, 2 N S size]."""

    ROLL = 0        # contact roll on gear 1 (sun / ring) [m]
    FORCE = 1       # pair load [N]
    SLIDE = 2       # sliding velocity [m/s]


class FlankGrid(Layout):
    """The wear grid of each flank (flank order of :mod:`taichi_wear.geometry`), [4, size]."""

    ROLL0 = 0       # roll distance of the first grid point [m]
    DROLL = 1       # spacing [m]
    INV_DROLL = 2   # 1 / spacing [1/m]


class HertzConst(Layout):
    """Hertz line-contact constants of the wear integrals (paper Eq. 18), [size]."""

    LINE_SP = 0     # length of the sun-planet line of action [m]
    LINE_RP = 1     # length of the ring-planet line of action [m]
    HALF_WIDTH_SQ = 2  # a^2 / (F R) = 4 / (pi B E*) [m/N]
    PEAK = 3        # p0 a / F = 2 / (pi B) [1/m]


class WearIntegral(Layout):
    """Contact integrals of every flank point over the recorded periods, [B, 4, n_prof, size]
    (``wear.kernels.func_accumulate_flank``)."""

    P_DT = 0        # int p dt [Pa s]
    DT = 1          # time inside the contact zone [s]
    SLIDE_DT = 2    # int |v_slide| dt inside the zone [m]
    PASSES = 3      # passes of the contact over the point [-]
    P0_PASSES = 4   # peak pressure x passes [Pa]
    P_SLIDE_DT = 5  # int p |v_slide| dt [Pa m]
