"""The onboard models the harness relies on agree with the plant's truth models: the flight
field model (fsw_field_eci, inclined dipole with Earth rotation) against sim's field along a
simulated orbit, through the double-precision shared object."""
from __future__ import annotations

import ctypes

import numpy as np
import pytest

from sil.transport import INPROC_LIB_DOUBLE


class Vec3(ctypes.Structure):
    _fields_ = [("v", ctypes.c_double * 3)]


class FieldConfig(ctypes.Structure):     # fsw_field_config_t (fsw/include/fsw_field.h), double build
    _fields_ = [(n, ctypes.c_double) for n in ("g10_nT", "g11_nT", "h11_nT", "r_ref_m",
                                               "earth_rot_angle0_rad", "earth_rate_rad_s")]


@pytest.mark.skipif(not INPROC_LIB_DOUBLE.exists(), reason=f"{INPROC_LIB_DOUBLE} not built (make can)")
@pytest.mark.parametrize("theta0", [0.0, 1.3])
def test_flight_field_model_equals_plant_field(theta0):
    from sim.plant import FormationPlant, PlantConfig
    lib = ctypes.CDLL(str(INPROC_LIB_DOUBLE))
    cfg = FieldConfig()
    assert lib.fsw_field_config_default(ctypes.byref(cfg)) == 0
    assert (cfg.g10_nT, cfg.g11_nT, cfg.h11_nT, cfg.r_ref_m) == (-29350.0, -1410.3, 4545.5, 6371.2e3)
    cfg.earth_rot_angle0_rad = theta0
    plant = FormationPlant(PlantConfig(earth_rot_angle0_rad=theta0), np.random.default_rng(1))
    worst = 0.0
    for _ in range(12):                                   # one orbit and a bit, every 500 s
        r, b = plant.r_eci_m[0], plant.b_eci_T[0]
        out = Vec3()
        st = lib.fsw_field_eci(ctypes.byref(cfg), ctypes.byref(Vec3((ctypes.c_double * 3)(*r))),
                               ctypes.c_double(plant.t_s), ctypes.byref(out))
        assert st == 0
        bf = np.array(out.v[:])
        worst = max(worst, np.linalg.norm(bf - b) / np.linalg.norm(b))
        for _ in range(5):
            plant.step(np.zeros((2, 3)), 100.0)
    assert worst < 1e-9
