"""The onboard density proxy (fsw/src/fsw_density.c, called through the in-process library) against
NRLMSIS 2.1 (the plant's sim.atmosphere.Msis), independent of it: along a day of a 340 km orbit at
51.6 deg, low to high solar activity, the proxy's shape takes out most of the density's change.

The claim (docs/fsw-ekf.md, "The density along the orbit"): with the flight defaults (H 45 km, bulge
0.3, lag 30 deg), the log-density left after dividing by the proxy varies less than half as much as
the log-density itself (standard deviation over the day), at every activity level here."""
from __future__ import annotations

import ctypes
import datetime as dt

import numpy as np
import pytest

from sim import atmosphere, field
from sim import constants as c
from sil.transport import INPROC_LIB

pytestmark = [pytest.mark.skipif(not INPROC_LIB.exists(), reason=f"{INPROC_LIB} not built (make can)")]

EPOCH = "2027-06-01T00:00:00"
DAY0 = dt.datetime(2025, 1, 1)
J2000_DAY0 = 9131.5


class Vec3(ctypes.Structure):
    _fields_ = [("v", ctypes.c_float * 3)]


# fsw_density_config_t stays opaque here: fsw_density_config_default writes the flight defaults into it
# and the proxy reads them, so the test does not restate the struct's layout (a buffer larger than it).
CONFIG_BYTES = 64


def _lib() -> ctypes.CDLL:
    lib = ctypes.CDLL(str(INPROC_LIB))
    lib.fsw_codec_real_bytes.restype = ctypes.c_uint8
    assert lib.fsw_codec_real_bytes() == 4, "the float build's layout is declared here"
    lib.fsw_density_config_default.argtypes = [ctypes.c_void_p]
    lib.fsw_density_bulge_axis.argtypes = [ctypes.c_void_p, ctypes.c_float, ctypes.POINTER(Vec3)]
    lib.fsw_density_factor.argtypes = [ctypes.c_void_p, ctypes.POINTER(Vec3), ctypes.POINTER(Vec3),
                                       ctypes.POINTER(ctypes.c_float)]
    for f in (lib.fsw_density_config_default, lib.fsw_density_bulge_axis, lib.fsw_density_factor):
        f.restype = ctypes.c_int
    return lib


def _proxy(lib: ctypes.CDLL, cfg: ctypes.Array, r_eci_m: np.ndarray, days: np.ndarray) -> np.ndarray:
    out = np.empty(len(days))
    ax, f = Vec3(), ctypes.c_float()
    for k, (r, d) in enumerate(zip(r_eci_m, days)):
        assert lib.fsw_density_bulge_axis(cfg, float(d), ctypes.byref(ax)) == 0
        rv = Vec3((ctypes.c_float * 3)(*r))
        assert lib.fsw_density_factor(cfg, ctypes.byref(rv), ctypes.byref(ax), ctypes.byref(f)) == 0
        out[k] = f.value
    return out


def _orbit_day(step_s: float = 120.0) -> tuple[np.ndarray, np.ndarray]:
    """A day of the 340 km, 51.6 deg circular orbit (two-body; the proxy's shape is the question)."""
    a = c.R_EARTH_M + 340e3
    n = np.sqrt(c.MU_EARTH_M3_S2 / a**3)
    t = np.arange(0.0, 86400.0, step_s)
    inc, raan = np.radians(51.6), np.radians(40.0)
    u = n * t
    p = np.array([np.cos(raan), np.sin(raan), 0.0])
    q = np.array([-np.sin(raan) * np.cos(inc), np.cos(raan) * np.cos(inc), np.sin(inc)])
    r = a * (np.cos(u)[:, None] * p + np.sin(u)[:, None] * q)
    return t, r


@pytest.mark.parametrize("f107", [70.0, 150.0, 250.0])
def test_proxy_takes_out_most_of_the_density_change_along_the_orbit(f107: float) -> None:
    lib = _lib()
    cfg = ctypes.create_string_buffer(CONFIG_BYTES)
    assert lib.fsw_density_config_default(cfg) == 0
    t, r = _orbit_day()
    msis = atmosphere.Msis(EPOCH, field.gmst_rad(EPOCH), f107, f107, 15.0)
    rho = msis.density(r, t)
    epoch_day = (dt.datetime.fromisoformat(EPOCH) - DAY0).days
    f = _proxy(lib, cfg, r, J2000_DAY0 + epoch_day + t / 86400.0)
    lr = np.log(rho)
    left = lr - np.log(f)
    print(f"F10.7 {f107:.0f}: log-density std {lr.std():.3f} (max/min {np.exp(np.ptp(lr)):.2f}), "
          f"after the proxy {left.std():.3f} (max/min {np.exp(np.ptp(left)):.2f})")
    assert left.std() < 0.5 * lr.std()
    assert np.all(np.isfinite(f)) and np.all(f > 0.0)
