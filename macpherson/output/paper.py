"""Reference values printed in the paper, for side-by-side comparison in reports.

Never used to tune anything: our numbers are computed from the model and reported beside
these. Sources: Table 4 (cost and minimum reliabilities), Table 5 (tolerances), section 4
text (positions of the minima).
"""

from __future__ import annotations

__all__ = ["MIN_RELIABILITY", "TABLE4", "TABLE5", "COST_CAP", "TARGET"]

#: Minimum reliability over travel, initial design: (value, travel [mm]). The text of section
#: 4 gives caster 0.996, Table 4 gives 0.995.
MIN_RELIABILITY = {"toe": (0.963, -80.0), "camber": (0.989, 90.0), "caster": (0.995, 90.0)}

#: Table 4: initial and optimal cost and minimum reliabilities.
TABLE4 = {
    "cost": (775.34, 685.78),
    "toe": (0.963, 0.997),
    "camber": (0.989, 0.997),
    "caster": (0.995, 0.997),
}

#: Table 5: initial and optimal tolerances, by our tolerance-file variable names.
TABLE5 = {
    "tie_rod_length": (0.5, 0.209),
    "lower_arm_Fx": (0.5, 0.653),
    "lower_arm_Fy": (0.5, 0.148),
    "lower_arm_Fz": (0.5, 0.768),
    "ball_B_clearance": (0.1, 0.158),
    "ball_H_clearance": (0.1, 0.131),
    "ball_T_clearance": (0.1, 0.142),
    "cyl_D_radial_clearance": (0.5, 0.464),
    "cyl_D_conical_clearance": (0.5, 0.146),
    "bush_C_radial": (300, 326.3),
    "bush_C_axial": (30, 33.08),
    "bush_C_conical": (3000, 3102.4),
    "bush_C_torsional": (300, 318.4),
    "bush_A_radial": (200, 200.7),
    "bush_A_axial": (20, 26.47),
    "bush_A_conical": (2000, 2045.1),
    "bush_A_torsional": (200, 212.3),
    "bush_G_radial": (100, 102.8),
    "bush_G_axial": (10, 27.6),
    "bush_G_conical": (1000, 1106.2),
    "bush_G_torsional": (100, 102.8),
}

#: Eq. 32: the cost cap, 690, against an initial cost of 775.34 (a ratio of 0.8899).
COST_CAP = (690.0, 775.34)
#: Target reliability: the text's 0.997 (eq. 33 prints 0.977, a misprint: the text and
#: Table 4 say 0.997, "the probability that each SDF is within mu +- 3 sigma").
TARGET = 0.997
