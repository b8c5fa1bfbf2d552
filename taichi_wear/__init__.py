"""taichi-wear: coupled wear-dynamics of planetary gear sets, batched in Taichi kernels.

Implements Chen, Dong & Min, "Study on the Coupling Relationship between Wear and Dynamics
in Planetary Gear Systems", Machines 11 (2023) 986, doi:10.3390/machines11110986.
"""

__version__ = "0.9.0"
