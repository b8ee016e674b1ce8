"""Physical constants and the paper's Table 1 values (SI units throughout).

The constants the flight code also uses have their one definition in C (fsw/include/fsw_constants.h:
mu, R_E, the flattening, the paper's altitude; fsw_field.h: the Earth rotation rate and the onboard
dipole; fsw_igrf_table.h: the IGRF reference radius and day 0 of the onboard table); the values here
are held equal to them by tests/py/test_sim_constants.py. J2 and the paper's direct-dipole constant
are the plant's only (no flight model uses them)."""
from __future__ import annotations

import math

# Earth (WGS-84 / EGM-96 values, as used by most GNC tools).
MU_EARTH_M3_S2: float = 3.986004418e14
R_EARTH_M: float = 6378137.0            # equatorial radius: orbit altitude, J2, exponential atmosphere
J2_EARTH: float = 1.08262668e-3
WGS84_F: float = 1.0 / 298.257223563    # flattening (NRLMSIS's geodetic altitude; the onboard density proxy)
OMEGA_EARTH_RAD_S: float = 7.2921150e-5  # Earth rotation rate (interfaces.md; C: fsw_field.h)

# Geomagnetic reference (interfaces.md): IGRF-14, epoch 2025, degree 1.
IGRF_R_REF_M: float = 6371.2e3
DIPOLE_G10_T: float = -29350.0e-9
DIPOLE_G11_T: float = -1410.3e-9
DIPOLE_H11_T: float = 4545.5e-9
# The paper's direct-dipole constant mu_e = 7.812e6 km^3 kg s^-2 A^-1, in T m^3.
PAPER_MU_E_T_M3: float = 7.812e15

# Table 1 of the paper.
PAPER_ALTITUDE_M: float = 340e3
PAPER_LAUNCH_INTERVAL_S: float = 10.0
PAPER_EJECT_SPEED_M_S: float = 0.5
PAPER_EJECT_SIGMA_M_S: float = 0.015
PAPER_MASS_KG: float = 3.0
PAPER_AREA_DELTA_M2: float = 0.02       # Delta S = S_max - S_min
PAPER_AREA_MIN_M2: float = 0.01         # S_0: 10 cm x 10 cm end face of a 3U (S_max = 0.03 m^2 side)
PAPER_DRAG_COEFF: float = 2.0
PAPER_INERTIA_KG_M2: tuple[float, float, float] = (1.2e-2, 1.1e-2, 0.5e-2)
PAPER_M_MAX_AM2: float = 0.3
PAPER_MAG_SIGMA_T: float = 300e-9
PAPER_RATE0_RAD_S: float = math.radians(1.0)
PAPER_DENSITY_KG_M3: float = 1e-11

# A 3U CubeSat as a box (CubeSat Design Specification: 100 x 100 x 340.5 mm), body z = long axis.
# Its end face is the paper's S0; its side face (0.034 m^2) is larger than the paper's S_max = 0.03 m^2.
CUBESAT_3U_BOX_M: tuple[float, float, float] = (0.10, 0.10, 0.34)

# Disturbance torque cases of the paper (section "Angular Motion Equations").
DIST_GAUSSIAN_SIGMA_NM: float = 5e-7
DIST_CONST_SMALL_NM: float = 1e-7
DIST_CONST_LARGE_NM: float = 5e-7
