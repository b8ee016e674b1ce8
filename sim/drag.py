"""Geometry of the drag of a 3U CubeSat: the box's faces and its extreme drag areas.

The drag force and torque themselves (the paper's law (1), f = -1/2 Ca rho V^2 (dS sin(alpha) + S0),
and the facet model of a box of six plates) exist once, in the compiled kernel (sim/_kernels.py
aero); tests/py/reference_dynamics.py holds their numpy closed forms for the tests. Here: the face
areas and Cd x A that the plant passes to the kernel, and the drag-area extremes of the authority.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


Array = NDArray[np.float64]


# ---------------------------------------------------------------- the box (facet model)
def box_face_areas(box_size_m: ArrayLike) -> Array:
    """Areas (6,) of the faces +x, -x, +y, -y, +z, -z of a box with edges (lx, ly, lz)."""
    lx, ly, lz = np.asarray(box_size_m, dtype=float)
    return np.array([ly * lz, ly * lz, lx * lz, lx * lz, lx * ly, lx * ly])


def box_face_cda(box_size_m: ArrayLike, cd_faces: ArrayLike) -> Array:
    """Cd_i A_i (6,) of the six faces."""
    return box_face_areas(box_size_m) * np.broadcast_to(np.asarray(cd_faces, dtype=float), (6,))


def box_cda_extremes(box_size_m: ArrayLike, cd_faces: ArrayLike) -> tuple[float, float]:
    """(min, max) over all attitudes of the drag area sum_i Cd_i A_i max(0, n_i . u) of a convex box.

    In an octant of flow directions the lit faces are fixed, the drag area is c . |u| with
    c = (Cd A of the lit x, y and z faces): its maximum over unit u is |c| and its minimum is
    the smallest component (flow along that face's normal)."""
    cda = box_face_cda(box_size_m, cd_faces).reshape(3, 2)      # rows x, y, z; columns +, -
    hi = max(float(np.linalg.norm([cda[0, i], cda[1, j], cda[2, k]]))
             for i in (0, 1) for j in (0, 1) for k in (0, 1))
    return float(cda.min()), hi