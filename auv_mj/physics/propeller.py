"""Open-water screw propeller: Wageningen B-series and a four-quadrant extension.

Units are SI throughout: diameter D [m], shaft speed n [rev/s], advance speed
Va [m/s], water density rho [kg/m^3], thrust T [N], torque Q [N m].

First quadrant (n > 0, 0 <= J <= J_max), open-water definitions::

    J    = Va / (n D)                     advance ratio [-]
    Va   = (1 - w) u                      u: axial speed of the screw through the water, w: wake fraction
    T    = KT rho n|n| D^4                (thrust along the screw axis)
    Q    = KQ rho n|n| D^5                (shaft torque)
    eta0 = J KT / (2 pi KQ)               open-water efficiency
    T_eff = (1 - t) T                     t: thrust deduction (hull resistance augment)

KT and KQ are the Wageningen B-series regression polynomials of Oosterveld and
van Oossanen (1975), 39 and 47 terms ``C J^s (P/D)^t (Ae/A0)^u Z^v``, as printed
by Bernitsas, Ray and Kinley (1981). Validity box of the regression:
``2 <= Z <= 7``, ``0.30 <= Ae/A0 <= 1.05``, ``0.5 <= P/D <= 1.4``, at the
reference Reynolds number Rn(0.7R) = 2e6. :func:`wageningen_b` refuses
geometry outside the box; it does not range-check J (the polynomial is raw).

Sign conventions (used by :class:`BSeriesScrew`):

* The screw axis ``x_s`` is the direction in which positive thrust pushes the
  vehicle. ``n > 0`` is the rotation sense that makes ahead thrust; its rotation
  vector is ``+x_s`` for a right-handed screw (clockwise seen from astern) and
  ``-x_s`` for a left-handed one.
* ``T > 0`` pushes the vehicle forward along ``x_s``.
* ``Q > 0`` (for ``n > 0``) is the water torque *opposing* the rotation, i.e.
  the torque the drive must supply. The water exerts ``-Q`` on the screw about
  the positive-rotation axis, and the motor reaction on the hub, duct or hull
  is also ``-Q`` about that axis (docs/physics.md 5 writes it
  ``-Qp``). Outside the first quadrant the same formulas hold with the signs of
  the four-quadrant data: e.g. crash-back (n < 0, Va = 0) gives T < 0, Q < 0.

Outside the first quadrant (n < 0, Va < 0, or J > J_max) the screw uses the
Wageningen B4-70 four-quadrant Fourier series of Roddy, Hess and Faller (2006),
in the hydrodynamic pitch angle ``beta = atan2(Va, 0.7 pi n D)``::

    CT* = T / (0.5 rho V^2 (pi/4) D^2),   CQ* = Q / (0.5 rho V^2 (pi/4) D^3),
    V^2 = Va^2 + (0.7 pi n D)^2,          KT = CT* (pi/8) (J^2 + (0.7 pi)^2)

See :class:`BSeriesScrew` for how it is joined to the B-series polynomial.

Reynolds number: the series is model scale (Rn(0.7R) = 2e6). The correction of
:func:`reynolds_correction` applies for Rn > 2e6 only. For this AUV
(D = 0.2 m, 1000 rpm) Rn(0.7R) is about 2.6e5 to 4.5e5, so it does not apply
and is off by default (docs/physics.md 1.2).

The paper's constant coefficient (Cavallo, Michelini, Filaretov 2004): their
KQ = 0.015 at P/D = 0.75, J = 0.24 is about half of any B4 value at that point
(0.0266 to 0.0323 for Ae/A0 0.30 to 1.05; docs/physics.md 0 and
1.4). The project keeps it only as an option (``kq_constant``,
``kt_constant``), not as the default.

Sources:
    M.W.C. Oosterveld, P. van Oossanen, "Further computer-analyzed data of the
    Wageningen B-screw series", Int. Shipbuilding Progress 22(251), 1975.
    M.M. Bernitsas, D. Ray, P. Kinley, "KT, KQ and efficiency curves for the
    Wageningen B-series propellers", Univ. Michigan NAME Rep. 237, 1981.
    R.F. Roddy, D.E. Hess, W. Faller, "Neural network predictions of the
    4-quadrant Wageningen propeller series", NSWCCD-50-TR-2006/004, 2006.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "B4_70_FOURIER",
    "KQ_TERMS",
    "KT_TERMS",
    "VALIDITY_BOX",
    "BSeriesScrew",
    "four_quadrant_b4_70",
    "open_water_efficiency",
    "reynolds_correction",
    "reynolds_number_07R",
    "wageningen_b",
]

# --------------------------------------------------------------------------------------
# Wageningen B-series regression (Oosterveld & van Oossanen 1975, as printed by
# Bernitsas, Ray & Kinley 1981; docs/physics.md 1.1).
# Rows: (C, s, t, u, v) for the term C * J**s * (P/D)**t * (Ae/A0)**u * Z**v.
# --------------------------------------------------------------------------------------
KT_TERMS = np.array(
    [
        (0.00880496, 0, 0, 0, 0), (-0.204554, 1, 0, 0, 0), (0.166351, 0, 1, 0, 0),
        (0.158114, 0, 2, 0, 0), (-0.147581, 2, 0, 1, 0), (-0.481497, 1, 1, 1, 0),
        (0.415437, 0, 2, 1, 0), (0.0144043, 0, 0, 0, 1), (-0.0530054, 2, 0, 0, 1),
        (0.0143481, 0, 1, 0, 1), (0.0606826, 1, 1, 0, 1), (-0.0125894, 0, 0, 1, 1),
        (0.0109689, 1, 0, 1, 1), (-0.133698, 0, 3, 0, 0), (0.00638407, 0, 6, 0, 0),
        (-0.00132718, 2, 6, 0, 0), (0.168496, 3, 0, 1, 0), (-0.0507214, 0, 0, 2, 0),
        (0.0854559, 2, 0, 2, 0), (-0.0504475, 3, 0, 2, 0), (0.010465, 1, 6, 2, 0),
        (-0.00648272, 2, 6, 2, 0), (-0.00841728, 0, 3, 0, 1), (0.0168424, 1, 3, 0, 1),
        (-0.00102296, 3, 3, 0, 1), (-0.0317791, 0, 3, 1, 1), (0.018604, 1, 0, 2, 1),
        (-0.00410798, 0, 2, 2, 1), (-0.000606848, 0, 0, 0, 2), (-0.0049819, 1, 0, 0, 2),
        (0.0025983, 2, 0, 0, 2), (-0.000560528, 3, 0, 0, 2), (-0.00163652, 1, 2, 0, 2),
        (-0.000328787, 1, 6, 0, 2), (0.000116502, 2, 6, 0, 2), (0.000690904, 0, 0, 1, 2),
        (0.00421749, 0, 3, 1, 2), (5.65229e-05, 3, 6, 1, 2), (-0.00146564, 0, 3, 2, 2),
    ]
)  # fmt: skip
KQ_TERMS = np.array(
    [
        (0.00379368, 0, 0, 0, 0), (0.00886523, 2, 0, 0, 0), (-0.032241, 1, 1, 0, 0),
        (0.00344778, 0, 2, 0, 0), (-0.0408811, 0, 1, 1, 0), (-0.108009, 1, 1, 1, 0),
        (-0.0885381, 2, 1, 1, 0), (0.188561, 0, 2, 1, 0), (-0.00370871, 1, 0, 0, 1),
        (0.00513696, 0, 1, 0, 1), (0.0209449, 1, 1, 0, 1), (0.00474319, 2, 1, 0, 1),
        (-0.00723408, 2, 0, 1, 1), (0.00438388, 1, 1, 1, 1), (-0.0269403, 0, 2, 1, 1),
        (0.0558082, 3, 0, 1, 0), (0.0161886, 0, 3, 1, 0), (0.00318086, 1, 3, 1, 0),
        (0.015896, 0, 0, 2, 0), (0.0471729, 1, 0, 2, 0), (0.0196283, 3, 0, 2, 0),
        (-0.0502782, 0, 1, 2, 0), (-0.030055, 3, 1, 2, 0), (0.0417122, 2, 2, 2, 0),
        (-0.0397722, 0, 3, 2, 0), (-0.00350024, 0, 6, 2, 0), (-0.0106854, 3, 0, 0, 1),
        (0.00110903, 3, 3, 0, 1), (-0.000313912, 0, 6, 0, 1), (0.0035985, 3, 0, 1, 1),
        (-0.00142121, 0, 6, 1, 1), (-0.00383637, 1, 0, 2, 1), (0.0126803, 0, 2, 2, 1),
        (-0.00318278, 2, 3, 2, 1), (0.00334268, 0, 6, 2, 1), (-0.00183491, 1, 1, 0, 2),
        (0.000112451, 3, 2, 0, 2), (-2.97228e-05, 3, 6, 0, 2), (0.000269551, 1, 0, 1, 2),
        (0.00083265, 2, 0, 1, 2), (0.00155334, 0, 2, 1, 2), (0.000302683, 0, 6, 1, 2),
        (-0.0001843, 0, 0, 2, 2), (-0.000425399, 0, 3, 2, 2), (8.69243e-05, 3, 3, 2, 2),
        (-0.0004659, 0, 6, 2, 2), (5.54194e-05, 1, 6, 2, 2),
    ]
)  # fmt: skip
KT_TERMS.setflags(write=False)
KQ_TERMS.setflags(write=False)

#: Validity box of the regression: name -> (min, max).
VALIDITY_BOX = {
    "blades": (2, 7),
    "blade_area_ratio": (0.30, 1.05),
    "pitch_ratio": (0.5, 1.4),
}

# --------------------------------------------------------------------------------------
# Wageningen B4-70 four-quadrant Fourier coefficients (Roddy, Hess & Faller 2006;
# docs/physics.md 1.5). Rows (k, A_T, B_T, A_Q, B_Q), with
#   CT*(beta) =  (1/100)  sum_k [A_T(k) cos(k beta) + B_T(k) sin(k beta)]
#   CQ*(beta) = -(1/1000) sum_k [A_Q(k) cos(k beta) + B_Q(k) sin(k beta)]
# --------------------------------------------------------------------------------------
_B4_70_PD10 = (
    (0, 2.6617, 0, -2.2945, 0), (1, 17.802, -74.797, -26.989, 110.38),
    (2, 1.3828, -1.3632, -1.8758, -0.52852), (3, 2.7871, 10.246, -6.3552, -16.544),
    (4, -1.624, -1.0865, 2.1668, 1.929), (5, -5.3084, 4.7346, 7.653, -8.448),
    (6, 0.1918, 1.1355, -0.56516, -0.90714), (7, 3.8318, -0.9318, -6.2654, 3.1042),
    (8, -0.22892, -0.72471, 1.9211, 0.68648), (9, -1.8656, 2.3747, 3.3456, -4.5196),
    (10, 0.349, 0.86208, -1.2956, -1.0928), (11, 2.2321, 0.0070224, -3.1294, -0.044966),
    (12, -0.35976, -0.36422, 1.2475, 0.72404), (13, 0.13606, 0.91758, -1.4351, -1.5284),
    (14, 0.47192, 0.089383, -0.83201, -0.23983), (15, 0.87235, -0.59364, 0.034868, 1.6074),
    (16, -0.35748, -0.070954, 0.89981, -0.66184), (17, 0.35955, 0.48825, -1.4247, -1.2084),
    (18, 0.52896, -0.090587, -1.1064, 0.58384), (19, 0.21045, -0.81163, 0.27359, 1.3397),
    (20, -0.27057, -0.056659, 0.6759, -0.29095), (21, 0.10509, 0.12011, -0.57328, -0.089605),
    (22, 0.27733, -0.13042, -0.22609, 0.54988), (23, -0.11596, -0.48187, 0.70691, 0.14626),
    (24, -0.1745, 0.045412, -0.030228, -0.4838), (25, 0.040782, -0.019469, -0.46043, 0.38709),
    (26, 0.099247, -0.21858, 0.25629, 0.72114), (27, -0.3465, -0.16314, 0.76092, -0.13767),
    (28, -0.12357, 0.14865, 0.0026235, -0.45823), (29, 0.063929, 0.10185, -0.19316, 0.1052),
    (30, 0.061933, -0.16735, 0.31487, 0.27547),
)  # fmt: skip
_B4_70_PD08 = (
    (0, 2.8757, 0, -2.5783, 0), (1, 13.007, -77.762, -15.727, 93.08),
    (2, 0.62869, -1.3032, -0.6896, -0.20482), (3, 2.8104, 10.58, -5.4402, -13.786),
    (4, -1.6832, -1.0413, 2.4674, 1.5588), (5, -4.4894, 4.5769, 5.0717, -6.8953),
    (6, 0.37703, 1.4296, -1.1964, -0.19773), (7, 3.1647, -0.39612, -3.1161, 3.1295),
    (8, -0.13492, -0.9917, 1.5838, -0.011366), (9, -1.9905, 2.0759, 1.4925, -4.0967),
    (10, 0.17576, 0.90153, -0.90898, -0.3281), (11, 1.975, -0.029877, -1.2135, 0.79539),
    (12, -0.11063, -0.56354, 0.50126, -0.26624), (13, -0.069828, 0.94773, -1.4143, -1.4536),
    (14, 0.25665, 0.23681, -0.18873, 0.68666), (15, 0.80681, -0.53204, 0.15422, 0.45499),
    (16, -0.18781, -0.071537, 0.17294, -0.84792), (17, 0.29821, 0.52768, -1.333, -0.15911),
    (18, 0.48643, 0.0174, -0.2262, 0.59733), (19, 0.33893, -0.68105, 0.14299, 0.25445),
    (20, -0.26851, -0.204, -0.045335, -0.21991), (21, 0.096098, 0.14086, -0.40051, 0.47535),
    (22, 0.2145, -0.057914, 0.20629, 0.15397), (23, 0.06644, -0.44898, -0.069705, -0.073692),
    (24, -0.1321, -0.11454, -0.18254, -0.022654), (25, 0.016378, -0.012005, -0.056307, 0.47256),
    (26, 0.012367, -0.11932, 0.24282, 0.13061), (27, -0.16113, -0.24427, 0.079606, -0.061311),
    (28, -0.10536, 0.049882, -0.069503, 0.0097692), (29, -0.041139, 0.063587, 0.080075, 0.13102),
    (30, -0.0089569, -0.073611, 0.042156, -0.019047),
)  # fmt: skip
_B4_70_PD06 = (
    (0, 3.8804, 0, -3.0251, 0), (1, 8.3653, -79.381, -8.3989, 73.285),
    (2, -0.85859, -1.3907, 0.71692, -0.434), (3, 2.3607, 11.251, -4.079, -10.188),
    (4, -1.0596, -0.78851, -1.1812, 1.8683), (5, -4.1596, 4.2391, 3.7134, -5.4538),
    (6, 0.46247, 0.94902, -0.05967, -0.44193), (7, 3.333, -0.43077, -1.6205, 2.4562),
    (8, -0.37098, -0.90581, 0.66419, -0.19151), (9, -1.9768, 1.6585, 0.50947, -2.8162),
    (10, -0.11972, 0.86297, -0.44153, -0.49213), (11, 1.757, -0.079001, 0.014705, 0.26996),
    (12, 0.027679, -0.60216, 0.080409, -0.066335), (13, -0.43212, 0.80185, -1.2038, -0.80036),
    (14, 0.028939, 0.34344, -0.10362, 0.51807), (15, 0.78009, -0.16327, 0.37694, -0.21008),
    (16, -0.0080617, -0.003006, -0.040115, -0.76038), (17, 0.19424, 0.44053, -0.98726, 0.24171),
    (18, 0.12056, 0.054953, 0.082172, 0.34793), (19, 0.35168, -0.40025, -0.070744, -0.26115),
    (20, -0.067099, -0.176, -0.10326, -0.013431), (21, 0.12167, 0.13029, -0.11046, 0.44147),
    (22, 0.16065, -0.0014661, 0.22583, -0.07351), (23, 0.18555, -0.30406, -0.30042, -0.17194),
    (24, -0.052739, -0.17165, -0.28688, 0.10443), (25, -0.038986, -0.031444, 0.11911, 0.45408),
    (26, -0.085151, 0.022516, 0.19927, -0.089083), (27, 0.020961, -0.10705, -0.16814, -0.015384),
    (28, -0.051549, -0.095616, 0.023093, 0.17106), (29, -0.083052, -0.071008, 0.20092, 0.0065482),
    (30, -0.038942, 0.05025, -0.028048, -0.11218),
)  # fmt: skip

#: P/D -> (31, 5) array of rows (k, A_T, B_T, A_Q, B_Q) for the B4-70 screw.
B4_70_FOURIER = {
    0.6: np.array(_B4_70_PD06),
    0.8: np.array(_B4_70_PD08),
    1.0: np.array(_B4_70_PD10),
}
for _a in B4_70_FOURIER.values():
    _a.setflags(write=False)

_FQ_PD = (0.6, 0.8, 1.0)
_FQ_K = np.arange(31, dtype=float)
_FQ_IK = 1j * _FQ_K
_SEVEN_TENTHS_PI = 0.7 * math.pi
# KT = CT* * _KFAC(J), with _KFAC(J) = (pi/8) (J^2 + (0.7 pi)^2).
_PI_8 = math.pi / 8.0
_HALF_PI = 0.5 * math.pi
_TWO_PI = 2.0 * math.pi

# Reference Reynolds number of the regression, Rn(0.7R).
RN_REFERENCE = 2.0e6


# --------------------------------------------------------------------------------------
# B-series polynomial
# --------------------------------------------------------------------------------------
def _check_geometry(pitch_ratio: float, blade_area_ratio: float, blades: float) -> None:
    """Raise ValueError if (P/D, Ae/A0, Z) is outside the regression's validity box."""
    checks = (
        ("blades Z", blades, VALIDITY_BOX["blades"]),
        ("blade area ratio Ae/A0", blade_area_ratio, VALIDITY_BOX["blade_area_ratio"]),
        ("pitch ratio P/D", pitch_ratio, VALIDITY_BOX["pitch_ratio"]),
    )
    for name, value, (lo, hi) in checks:
        value = float(value)
        if not (lo - 1e-12 <= value <= hi + 1e-12):  # also rejects NaN
            raise ValueError(
                f"Wageningen B-series: {name} = {value:g} is outside the validity box "
                f"[{lo:g}, {hi:g}] (Oosterveld & van Oossanen 1975: 2 <= Z <= 7, "
                f"0.30 <= Ae/A0 <= 1.05, 0.5 <= P/D <= 1.4)"
            )


def _j_polynomial(
    terms: np.ndarray, pitch_ratio, blade_area_ratio, blades
) -> np.ndarray:
    """Collapse the regression at fixed geometry into a cubic in J: coefficients c[0..3]."""
    c = terms[:, 0] * (
        pitch_ratio ** terms[:, 2]
        * blade_area_ratio ** terms[:, 3]
        * blades ** terms[:, 4]
    )
    return np.bincount(terms[:, 1].astype(int), weights=c, minlength=4)


def wageningen_b(J, pitch_ratio: float, blade_area_ratio: float, blades: float):
    """Open-water KT and KQ of a Wageningen B-series screw (raw regression).

    ``K = sum_n C_n J^s_n (P/D)^t_n (Ae/A0)^u_n Z^v_n`` with the 39 KT and 47 KQ
    terms of Oosterveld & van Oossanen (1975) (docs/physics.md 1.1), at the
    reference Reynolds number Rn(0.7R) = 2e6.

    Args:
        J: Advance ratio Va/(n D) [-], scalar or array. Not range-checked; the
            polynomial is only meaningful for 0 <= J <= J_max (KT >= 0).
        pitch_ratio: P/D [-], 0.5 to 1.4.
        blade_area_ratio: Expanded blade area ratio Ae/A0 [-], 0.30 to 1.05.
        blades: Number of blades Z, 2 to 7.

    Returns:
        (KT, KQ): thrust and torque coefficients [-], floats for scalar J,
        arrays of J's shape otherwise.

    Raises:
        ValueError: If P/D, Ae/A0 or Z is outside the validity box.
    """
    _check_geometry(pitch_ratio, blade_area_ratio, blades)
    ct = _j_polynomial(KT_TERMS, pitch_ratio, blade_area_ratio, blades)
    cq = _j_polynomial(KQ_TERMS, pitch_ratio, blade_area_ratio, blades)
    J = np.asarray(J, dtype=float)
    kt = ct[0] + J * (ct[1] + J * (ct[2] + J * ct[3]))
    kq = cq[0] + J * (cq[1] + J * (cq[2] + J * cq[3]))
    if kt.ndim == 0:
        return float(kt), float(kq)
    return kt, kq


def open_water_efficiency(J, KT, KQ):
    """Open-water efficiency eta0 = J KT / (2 pi KQ) [-].

    Args:
        J: Advance ratio [-].
        KT: Thrust coefficient [-].
        KQ: Torque coefficient [-].

    Returns:
        eta0 [-]; a float for scalar inputs, else an array (numpy broadcasting).
    """
    eta = (
        np.asarray(J, dtype=float) * KT / (2.0 * math.pi * np.asarray(KQ, dtype=float))
    )
    return float(eta) if np.ndim(eta) == 0 else eta


def reynolds_correction(J, PD, AE, Z, Rn):
    """Reynolds-number corrections (dKT, dKQ) to add to the B-series KT, KQ.

    Oosterveld & van Oossanen (1975), as printed by Bernitsas et al. (1981),
    docs/physics.md 1.2, with ``x = log10(Rn) - 0.301``. In this
    form (dKT term 7 in x^2, term 9 in x) the correction is small at the
    reference Rn = 2e6 but not zero: the terms linear in J leave about
    ``-0.0022 (Ae/A0)(P/D) J`` at Z = 4. On a coarse grid of the validity box,
    max |dKT(2e6)| is 1.3e-3 for 0 <= J <= J_max, 2.6e-3 for J <= 1 and
    6.8e-3 for J <= 1.5; max |dKQ(2e6)| is 1.4e-4. The correction is to be
    added for Rn > 2e6 only. For this AUV Rn(0.7R) ~ 3e5 < 2e6, so it does
    not apply and :class:`BSeriesScrew` leaves it off by default.

    Args:
        J: Advance ratio [-] (scalar or array).
        PD: Pitch ratio P/D [-].
        AE: Blade area ratio Ae/A0 [-].
        Z: Number of blades.
        Rn: Reynolds number at 0.7R (see :func:`reynolds_number_07R`).

    Returns:
        (dKT, dKQ) [-].
    """
    x = np.log10(Rn) - 0.301
    dkt = (
        0.000353485
        - 0.00333758 * AE * J**2
        - 0.00478125 * AE * PD * J
        + 0.000257792 * x**2 * AE * J**2
        + 0.0000643192 * x * PD**6 * J**2
        - 0.0000110636 * x**2 * PD**6 * J**2
        - 0.0000276305 * x**2 * Z * AE * J**2
        + 0.0000954 * x * Z * AE * PD * J
        + 0.0000032049 * x * Z**2 * AE * PD**3 * J
    )
    dkq = (
        -0.000591412
        + 0.00696898 * PD
        - 0.0000666654 * Z * PD**6
        + 0.0160818 * AE**2
        - 0.000938091 * x * PD
        - 0.00059593 * x * PD**2
        + 0.0000782099 * x**2 * PD**2
        + 0.0000052199 * x * Z * AE * J**2
        - 0.00000088528 * x**2 * Z * AE * PD * J
        + 0.0000230171 * x * Z * PD**6
        - 0.00000184341 * x**2 * Z * PD**6
        - 0.00400252 * x * AE**2
        + 0.000220915 * x**2 * AE**2
    )
    if np.ndim(dkt) == 0:
        return float(dkt), float(dkq)
    return dkt, dkq


def reynolds_number_07R(Va, n, D, AE, Z, nu):
    """Blade-section Reynolds number at 0.7 R.

    ``Rn = c_0.7 sqrt(Va^2 + (0.7 pi n D)^2) / nu`` with the B-series chord
    ``c_0.7 = 2.073 (Ae/A0) D / Z`` (docs/physics.md 1.2).

    Args:
        Va: Advance speed [m/s].
        n: Shaft speed [rev/s].
        D: Diameter [m].
        AE: Blade area ratio Ae/A0 [-].
        Z: Number of blades.
        nu: Kinematic viscosity [m^2/s] (the vehicle's ``[water]
            kinematic_viscosity``: 1.19e-6, sea water at 15 C).

    Returns:
        Rn(0.7R) [-]. Example: D 0.2 m, 1000 rpm, Va 0.8 m/s, Ae/A0 0.40, Z 4
        gives 2.6e5.
    """
    chord = 2.073 * AE * D / Z
    return chord * np.hypot(Va, _SEVEN_TENTHS_PI * n * D) / nu


# --------------------------------------------------------------------------------------
# Four-quadrant B4-70 data
# --------------------------------------------------------------------------------------
def _four_quadrant_matrix(pitch_ratio: float) -> np.ndarray:
    """Complex (2, 31) matrix M with [CT*, CQ*] = Re(M @ exp(i k beta)) (k = 0..30).

    Row entries are (A(k) - i B(k)) times the table scale (1/100 for thrust,
    -1/1000 for torque), since Re[(A - i B) e^{i k beta}] = A cos + B sin.

    Linear interpolation of the coefficients (hence of the values) in P/D between
    the tabulated 0.6, 0.8 and 1.0, with P/D clamped to [0.6, 1.0].
    """
    pd = min(max(float(pitch_ratio), _FQ_PD[0]), _FQ_PD[-1])
    if pd <= _FQ_PD[1]:
        lo, hi = _FQ_PD[0], _FQ_PD[1]
    else:
        lo, hi = _FQ_PD[1], _FQ_PD[2]
    f = (pd - lo) / (hi - lo)
    rows = (1.0 - f) * B4_70_FOURIER[lo] + f * B4_70_FOURIER[hi]
    m = np.empty((2, 31), dtype=complex)
    m[0] = (rows[:, 1] - 1j * rows[:, 2]) / 100.0
    m[1] = -(rows[:, 3] - 1j * rows[:, 4]) / 1000.0
    return m


def four_quadrant_b4_70(beta, pitch_ratio: float):
    """Four-quadrant thrust and torque coefficients CT*, CQ* of the B4-70 screw.

    Fourier series of Roddy, Hess & Faller (2006) (docs/physics.md 1.5)::

        CT*(beta) =  (1/100)  sum_{k=0}^{30} [A_T(k) cos(k beta) + B_T(k) sin(k beta)]
        CQ*(beta) = -(1/1000) sum_{k=0}^{30} [A_Q(k) cos(k beta) + B_Q(k) sin(k beta)]

    with ``beta = atan2(Va, 0.7 pi n D)``: 0..90 deg ahead (n > 0, Va > 0),
    90..180 deg crash-back (n < 0, Va > 0), 180..270 deg astern, 270..360 deg
    (n > 0, Va < 0). Thrust and torque follow as
    ``T = 0.5 rho CT* V^2 (pi/4) D^2``, ``Q = 0.5 rho CQ* V^2 (pi/4) D^3``,
    ``V^2 = Va^2 + (0.7 pi n D)^2``.

    Args:
        beta: Hydrodynamic pitch angle [rad], scalar or array.
        pitch_ratio: P/D [-]. The series is tabulated at 0.6, 0.8, 1.0 and is
            interpolated linearly in between; values outside are clamped.

    Returns:
        (CT*, CQ*) [-], floats for scalar beta.
    """
    m = _four_quadrant_matrix(pitch_ratio)
    b = np.asarray(beta, dtype=float)
    out = (np.exp(1j * np.multiply.outer(b, _FQ_K)) @ m.T).real
    if b.ndim == 0:
        return float(out[0]), float(out[1])
    return out[..., 0], out[..., 1]


# --------------------------------------------------------------------------------------
# The screw
# --------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class BSeriesScrew:
    """A Wageningen B-series screw with a continuous four-quadrant extension.

    Quadrants and model used by :meth:`thrust_torque` (n [rev/s], Va [m/s]):

    1. First quadrant, ``n > 0`` and ``0 <= Va <= J_max n D``: the B-series
       polynomial (or ``kt_constant``/``kq_constant`` if set),
       ``T = KT rho n^2 D^4``, ``Q = KQ rho n^2 D^5``. ``J_max`` is the first
       zero of KT(J) (bisection at construction). It comes from the polynomial
       even when constants are set.
    2. Everywhere else (``n < 0``, ``Va < 0``, or ``J > J_max``): the B4-70
       four-quadrant series of :func:`four_quadrant_b4_70` (at this screw's P/D,
       clamped to [0.6, 1.0]), joined to quadrant 1 as follows. ``beta`` runs
       over the arc ``beta_max < beta < 360 deg`` (``beta_max`` =
       atan(J_max/(0.7 pi))), whose two ends are the quadrant-1 boundaries
       J = J_max and J = 0. With F standing for CT* or CQ*::

           F(beta) = s0 F_4Q(beta) + d1 w1(beta)
           s0 = F_B(J=0) / F_4Q(0)                    (bollard ratio, > 0)
           d1 = F_B(J_max) - s0 F_4Q(beta_max)        (gap left at J_max)
           w1 = (90 deg - beta)/(90 deg - beta_max) for beta_max <= beta < 90 deg, else 0

       ``F_B`` is the quadrant-1 value in the same normalization,
       ``F_B = K / ((pi/8)(J^2 + (0.7 pi)^2))``. So the B4-70 data are scaled by
       one factor per coefficient, the ratio (B-series / 4Q) at the bollard
       point J = 0, which makes the model continuous there. At J = J_max a
       pure ratio cannot be used for thrust (KT_B = 0 there, so the ratio is
       0), so the small remaining gap is closed by an additive patch that fades
       out linearly before n = 0 (beta = 90 deg). The patch is of the order of
       the 4Q thrust at J_max: |d1| <= 0.026 in CT* and <= 0.004 in CQ* over
       the validity box for P/D 0.6 to 1.0 (the 4Q data's zero-thrust J is
       close to the polynomial's J_max there). For P/D above 1.0 the clamped
       P/D 1.0 data fit worse: at P/D 1.4, s0 reaches 1.4 to 2.5 and d1 about
       0.17 in CT*.
    3. ``n = 0``: beta = +-90 deg, ``V^2 = Va^2``, so T and Q come from the
       scaled 4Q series with the dynamic pressure of Va alone; ``n = Va = 0``
       gives T = Q = 0. There is no division by n anywhere outside quadrant 1.

    T and Q are continuous in (n, Va) everywhere; they are smooth inside each
    region but have kinks on the boundaries.

    Limits: the reversing data are those of a B4-70 (Z = 4, Ae/A0 = 0.70) at
    P/D 0.6 to 1.0, not of the configured screw. The bollard scaling only
    corrects the overall level. Outside quadrant 1 the model is a plausible,
    continuous shape, not a prediction for this screw's Z, Ae/A0, or for
    P/D outside [0.6, 1.0].

    Attributes:
        diameter: D [m].
        pitch_ratio: P/D [-].
        blade_area_ratio: Ae/A0 [-].
        blades: Z.
        wake_fraction: w [-], Va = (1 - w) u.
        thrust_deduction: t [-], effective thrust (1 - t) T.
        kq_constant: If set, a constant KQ used in quadrant 1 instead of the
            polynomial (the paper's option, KQ = 0.015; see the module notes).
        kt_constant: If set, a constant KT used in quadrant 1.
        reynolds_number: If set (>= 2e6), the quadrant-1 polynomial includes
            :func:`reynolds_correction` at this fixed Rn(0.7R). Default None:
            no correction (Rn ~ 3e5 for this AUV, where it does not apply).
        j_max: First zero of KT(J) of the polynomial [-] (derived). KT falls
            monotonically on [0, J_max] over most of the validity box; at a few
            corners (P/D >= 1.3 with Ae/A0 <= 0.35 and Z >= 5) it first rises
            by up to 1.1e-3 near J = 0. J_max is the first zero either way.
    """

    diameter: float
    pitch_ratio: float
    blade_area_ratio: float
    blades: int
    wake_fraction: float
    thrust_deduction: float
    kq_constant: float | None = None
    kt_constant: float | None = None
    reynolds_number: float | None = None
    j_max: float = field(init=False)
    _kt_poly: tuple = field(init=False, repr=False, compare=False)
    _kq_poly: tuple = field(init=False, repr=False, compare=False)
    _fq_matrix: np.ndarray = field(init=False, repr=False, compare=False)
    _fq_terms: tuple = field(init=False, repr=False, compare=False)
    _beta_max: float = field(init=False, repr=False, compare=False)
    _s0: tuple = field(init=False, repr=False, compare=False)
    _d1: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (self.diameter > 0.0 and math.isfinite(self.diameter)):
            raise ValueError(f"diameter must be > 0 m, got {self.diameter!r}")
        if int(self.blades) != self.blades:
            raise ValueError(f"blades must be an integer, got {self.blades!r}")
        _check_geometry(self.pitch_ratio, self.blade_area_ratio, self.blades)
        for name in ("wake_fraction", "thrust_deduction"):
            value = getattr(self, name)
            if not (0.0 <= value < 1.0):
                raise ValueError(f"{name} must be in [0, 1), got {value!r}")
        for name in ("kq_constant", "kt_constant"):
            value = getattr(self, name)
            if value is not None and not (value > 0.0 and math.isfinite(value)):
                raise ValueError(
                    f"{name} must be a positive number or None, got {value!r}"
                )
        if self.reynolds_number is not None and not (
            self.reynolds_number >= RN_REFERENCE
        ):
            raise ValueError(
                "reynolds_number: the B-series correction is defined for Rn(0.7R) >= 2e6 "
                f"only, got {self.reynolds_number!r}"
            )

        pd, ae, z = (
            float(self.pitch_ratio),
            float(self.blade_area_ratio),
            float(self.blades),
        )
        ct = _j_polynomial(KT_TERMS, pd, ae, z)
        cq = _j_polynomial(KQ_TERMS, pd, ae, z)
        if self.reynolds_number is not None:
            # The correction is a quadratic in J at fixed Rn: fold it into the cubic.
            js = np.array([0.0, 1.0, -1.0])
            dkt, dkq = reynolds_correction(js, pd, ae, z, float(self.reynolds_number))
            for c, d in ((ct, dkt), (cq, dkq)):
                c[0] += d[0]
                c[1] += 0.5 * (d[1] - d[2])
                c[2] += 0.5 * (d[1] + d[2]) - d[0]
        kt_poly = tuple(float(c) for c in ct)
        kq_poly = tuple(float(c) for c in cq)
        j_max = _first_zero(kt_poly)
        object.__setattr__(self, "_kt_poly", kt_poly)
        object.__setattr__(self, "_kq_poly", kq_poly)
        object.__setattr__(self, "j_max", j_max)

        # Four-quadrant join (see the class docstring).
        m = _four_quadrant_matrix(pd)
        beta_max = math.atan2(j_max, _SEVEN_TENTHS_PI)
        f0 = (m @ _fq_basis(0.0)).real
        f1 = (m @ _fq_basis(beta_max)).real
        b0 = self._q1_star(0.0)
        b1 = self._q1_star(j_max)
        if not (f0[0] > 0.0 and f0[1] > 0.0):
            raise ValueError("four-quadrant data: CT*, CQ* at J = 0 must be positive")
        s0 = (float(b0[0] / f0[0]), float(b0[1] / f0[1]))
        d1 = (float(b1[0] - s0[0] * f1[0]), float(b1[1] - s0[1] * f1[1]))
        object.__setattr__(self, "_fq_matrix", m)
        # (Re, Im) of both rows, per harmonic, for the scalar series of _outer_star
        object.__setattr__(self, "_fq_terms", tuple(
            (k, float(m[0, k].real), float(m[0, k].imag), float(m[1, k].real),
             float(m[1, k].imag)) for k in range(m.shape[1])))
        object.__setattr__(self, "_beta_max", beta_max)
        object.__setattr__(self, "_s0", s0)
        object.__setattr__(self, "_d1", d1)

    # -- first quadrant ----------------------------------------------------------------
    def _q1_coefficients(self, J: float) -> tuple[float, float]:
        """Quadrant-1 (KT, KQ) at 0 <= J <= J_max: polynomial or constants."""
        if self.kt_constant is None:
            c = self._kt_poly
            kt = c[0] + J * (c[1] + J * (c[2] + J * c[3]))
        else:
            kt = float(self.kt_constant)
        if self.kq_constant is None:
            c = self._kq_poly
            kq = c[0] + J * (c[1] + J * (c[2] + J * c[3]))
        else:
            kq = float(self.kq_constant)
        return kt, kq

    def _q1_star(self, J: float) -> tuple[float, float]:
        """Quadrant-1 values in four-quadrant normalization (CT*, CQ*)."""
        kt, kq = self._q1_coefficients(J)
        kfac = _PI_8 * (J * J + _SEVEN_TENTHS_PI**2)
        return kt / kfac, kq / kfac

    # -- outside the first quadrant ----------------------------------------------------
    def _outer_star(self, beta: float) -> tuple[float, float]:
        """Blended (CT*, CQ*) at beta in [0, 2 pi) outside quadrant 1."""
        # F_4Q = Re(sum_k M_k exp(i k beta)) summed term by term in harmonic order, in
        # scalar arithmetic: the compiled hook and the compiled controllers
        # (_hydro_c/hydro.c outer_star) repeat this sum to the bit, which a complex
        # matrix product through BLAS would not allow.
        ct4 = cq4 = 0.0
        for k, ct_re, ct_im, cq_re, cq_im in self._fq_terms:
            arg = k * beta
            c, s = math.cos(arg), math.sin(arg)
            ct4 += ct_re * c - ct_im * s
            cq4 += cq_re * c - cq_im * s
        ct = self._s0[0] * ct4
        cq = self._s0[1] * cq4
        if self._beta_max <= beta < _HALF_PI:
            w1 = (_HALF_PI - beta) / (_HALF_PI - self._beta_max)
            ct += self._d1[0] * w1
            cq += self._d1[1] * w1
        return float(ct), float(cq)

    # -- public API --------------------------------------------------------------------
    def advance_speed(self, u_axial):
        """Advance speed Va = (1 - w) u_axial [m/s] from the axial speed through the water."""
        return (1.0 - self.wake_fraction) * u_axial

    def effective_thrust(self, T):
        """Thrust delivered to the hull, (1 - t) T [N]."""
        return (1.0 - self.thrust_deduction) * T

    def coefficients(self, J):
        """(KT, KQ) for n > 0 at any advance ratio J (scalar or array).

        ``0 <= J <= J_max``: the B-series polynomial (or constants). ``J < 0`` or
        ``J > J_max``: the blended four-quadrant model converted with
        ``K = C* (pi/8)(J^2 + (0.7 pi)^2)``. Consistent with
        :meth:`thrust_torque`: ``T = KT rho n^2 D^4`` for n > 0.
        """
        if np.ndim(J) == 0:
            return self._coefficients_scalar(float(J))
        J = np.asarray(J, dtype=float)
        out = np.array([self._coefficients_scalar(j) for j in J.ravel()])
        return out[:, 0].reshape(J.shape), out[:, 1].reshape(J.shape)

    def _coefficients_scalar(self, J: float) -> tuple[float, float]:
        if 0.0 <= J <= self.j_max:
            return self._q1_coefficients(J)
        beta = math.atan2(J, _SEVEN_TENTHS_PI)
        if beta < 0.0:
            beta += _TWO_PI
        ct, cq = self._outer_star(beta)
        kfac = _PI_8 * (J * J + _SEVEN_TENTHS_PI**2)
        return ct * kfac, cq * kfac

    def thrust_torque(self, n: float, Va: float, rho: float) -> tuple[float, float]:
        """Open-water thrust and shaft torque in all four quadrants.

        Args:
            n: Shaft speed [rev/s], positive in the ahead sense (module notes).
            Va: Advance speed [m/s] (see :meth:`advance_speed`), positive when
                the water enters the screw from ahead.
            rho: Water density [kg/m^3].

        Returns:
            (T, Q): thrust [N] (> 0 pushes the vehicle forward along the screw
            axis) and torque [N m] (> 0 opposes rotation when n > 0; the water
            torque on the screw is -Q about the positive-rotation axis).
        """
        D = self.diameter
        if n > 0.0 and 0.0 <= Va <= self.j_max * n * D:
            kt, kq = self._q1_coefficients(Va / (n * D))
            n2 = n * n
            D4 = D * D * D * D
            return kt * rho * n2 * D4, kq * rho * n2 * D4 * D
        vt = _SEVEN_TENTHS_PI * n * D
        beta = math.atan2(Va, vt)
        if beta < 0.0:
            beta += _TWO_PI
        ct, cq = self._outer_star(beta)
        # 0.5 rho V^2 (pi/4) D^2
        qa = 0.125 * math.pi * rho * (Va * Va + vt * vt) * D * D
        return ct * qa, cq * qa * D


def _fq_basis(beta: float) -> np.ndarray:
    """exp(i k beta) for k = 0..30."""
    return np.exp(_FQ_IK * beta)


def _first_zero(c: tuple) -> float:
    """First positive root of the cubic c0 + c1 J + c2 J^2 + c3 J^3 (KT = 0), by bisection."""

    def f(j: float) -> float:
        return c[0] + j * (c[1] + j * (c[2] + j * c[3]))

    if not f(0.0) > 0.0:
        raise ValueError(f"B-series KT at J = 0 is {f(0.0):g}, not positive")
    step, lo = 0.01, 0.0
    while f(lo + step) > 0.0:
        lo += step
        if lo > 5.0:
            raise ValueError("B-series KT has no zero for 0 <= J <= 5")
    hi = lo + step
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        if f(mid) > 0.0:
            lo = mid
        else:
            hi = mid
    return lo
