"""Measure of isotropy (Kim & Khosla; paper Sec. 2.1, DESIGN.md) and sigma_min / sigma_max.

The measures live in :mod:`modarm.kinematics.manipulability` (their one home, with the numba
versions and the characteristic-length scaling); this module keeps the names it always had.
"""

from modarm.kinematics.manipulability import isotropy, sigma_min, sigma_ratio

__all__ = ["isotropy", "sigma_min", "sigma_ratio"]
