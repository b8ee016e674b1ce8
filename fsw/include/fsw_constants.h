/* Physical constants of the flight library: each defined once, here or in
 * the header of the one module that owns it (the Earth rotation rate in
 * fsw_field.h, the IGRF reference radius in the generated fsw_igrf_table.h).
 * The simulator's values (sim/constants.py) are held equal to these by
 * tests/py/test_sim_constants.py, which also lists what differs on purpose.
 * J2 is the plant's only (sim/constants.py): no flight model uses it. *_VALUE: the plain number, for tools
 * that read this header. */
#ifndef FSW_CONSTANTS_H
#define FSW_CONSTANTS_H

#include "fsw_types.h"

/* Earth's gravitational parameter [m^3/s^2] (EGM96 / WGS-84). */
#define FSW_MU_EARTH_M3_S2_VALUE 3.986004418e14
#define FSW_MU_EARTH_M3_S2 FSW_C(3.986004418e14)

/* Earth's equatorial radius [m] (WGS-84): the radius altitudes are counted from,
 * as in the plant (orbit altitude, J2, exponential atmosphere). */
#define FSW_R_EARTH_M_VALUE 6378137.0

/* Earth's flattening (WGS-84): the onboard density proxy's altitude over the
 * oblate Earth (fsw_density.h), as the plant's NRLMSIS altitude. */
#define FSW_EARTH_FLATTENING_VALUE 0.0033528106647474805

/* The paper's orbit altitude [m] (Table 1): the guidance's nominal radius is
 * FSW_R_EARTH_M_VALUE + this until the first GNSS fix. */
#define FSW_PAPER_ALTITUDE_M_VALUE 340.0e3

#endif /* FSW_CONSTANTS_H */
