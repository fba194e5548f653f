# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Butcher tableaus of the fixed-step explicit Runge-Kutta schemes used by the torque-change solvers.

* ``RK4``: the classical fourth-order scheme (4 stages), used by the paper's shooting scheme
  at the sampling period (1 ms), where every step is an output sample.
* ``DOP853``: the eighth-order propagator of Dormand and Prince's DOP853 (12 stages; Hairer,
  Norsett & Wanner, Solving Ordinary Differential Equations I, 2nd ed., section II.10), used
  with coarse steps by the fast solver. Its coefficients are those of Hairer's code, as
  published with SciPy's ``DOP853``; the embedded error estimators and the dense-output
  stages are not needed with fixed steps and are left out. On the state-costate system of a
  0.5 s arm movement it reaches a relative accuracy of about 1e-6 with five steps, where RK4
  needs about forty.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ['Tableau', 'RK4', 'RK6', 'DOP853', 'TABLEAUS']


@dataclass(frozen=True, eq=False)
class Tableau:
    """
    Explicit Runge-Kutta scheme ``y+ = y + h sum_i b_i k_i``, ``k_i = f(t + c_i h, y_i)``.

    Attributes
    ----------
    name : str
        Name used by the solvers' ``integrator`` option.
    order : int
        Classical order of accuracy.
    a : ndarray, shape (s, s)
        Strictly lower-triangular stage coefficients: ``y_i = y + h sum_{j<i} a_ij k_j``.
    b : ndarray, shape (s,)
        Weights.
    c : ndarray, shape (s,)
        Nodes (fractions of the step).

    """

    name: str
    order: int
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray

    def __post_init__(self):
        """Freeze the arrays and check the tableau's consistency."""
        for name in ('a', 'b', 'c'):
            arr = np.ascontiguousarray(getattr(self, name), dtype=float)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        s = self.b.size
        if self.a.shape != (s, s) or self.c.shape != (s,) or np.any(np.triu(self.a) != 0):
            raise ValueError(f'tableau {self.name}: inconsistent shapes or not explicit')

    @property
    def stages(self) -> int:
        """Return the number of stages s (right-hand-side evaluations per step)."""
        return int(self.b.size)


def _rk4() -> Tableau:
    a = np.zeros((4, 4))
    a[1, 0] = a[2, 1] = 0.5
    a[3, 2] = 1.0
    return Tableau('rk4', 4, a, np.array([1.0, 2.0, 2.0, 1.0]) / 6.0,
                   np.array([0.0, 0.5, 0.5, 1.0]))


def _rk6() -> Tableau:
    # Butcher's seven-stage sixth-order scheme (J. C. Butcher, Numerical Methods for Ordinary
    # Differential Equations, 3rd ed., Wiley 2016, section 33; seven is the fewest stages of
    # order six).
    a = np.zeros((7, 7))
    a[1, 0] = 1.0 / 3.0
    a[2, 1] = 2.0 / 3.0
    a[3, :3] = [1.0 / 12.0, 1.0 / 3.0, -1.0 / 12.0]
    a[4, :4] = [-1.0 / 16.0, 9.0 / 8.0, -3.0 / 16.0, -3.0 / 8.0]
    a[5, :5] = [0.0, 9.0 / 8.0, -3.0 / 8.0, -3.0 / 4.0, 1.0 / 2.0]
    a[6, :6] = [9.0 / 44.0, -9.0 / 11.0, 63.0 / 44.0, 18.0 / 11.0, 0.0, -16.0 / 11.0]
    b = np.array([11.0 / 120.0, 0.0, 27.0 / 40.0, 27.0 / 40.0, -4.0 / 15.0, -4.0 / 15.0,
                  11.0 / 120.0])
    return Tableau('rk6', 6, a, b, np.array([0.0, 1.0, 2.0, 1.0, 1.5, 1.5, 3.0]) / 3.0)


def _dop853() -> Tableau:
    a = np.zeros((12, 12))
    a[1, 0] = 5.26001519587677318785587544488e-2
    a[2, 0] = 1.97250569845378994544595329183e-2
    a[2, 1] = 5.91751709536136983633785987549e-2
    a[3, 0] = 2.95875854768068491816892993775e-2
    a[3, 2] = 8.87627564304205475450678981324e-2
    a[4, 0] = 2.41365134159266685502369798665e-1
    a[4, 2] = -8.84549479328286085344864962717e-1
    a[4, 3] = 9.24834003261792003115737966543e-1
    a[5, 0] = 3.7037037037037037037037037037e-2
    a[5, 3] = 1.70828608729473871279604482173e-1
    a[5, 4] = 1.25467687566822425016691814123e-1
    a[6, 0] = 3.7109375e-2
    a[6, 3] = 1.70252211019544039314978060272e-1
    a[6, 4] = 6.02165389804559606850219397283e-2
    a[6, 5] = -1.7578125e-2
    a[7, 0] = 3.70920001185047927108779319836e-2
    a[7, 3] = 1.70383925712239993810214054705e-1
    a[7, 4] = 1.07262030446373284651809199168e-1
    a[7, 5] = -1.53194377486244017527936158236e-2
    a[7, 6] = 8.27378916381402288758473766002e-3
    a[8, 0] = 6.24110958716075717114429577812e-1
    a[8, 3] = -3.36089262944694129406857109825
    a[8, 4] = -8.68219346841726006818189891453e-1
    a[8, 5] = 2.75920996994467083049415600797e1
    a[8, 6] = 2.01540675504778934086186788979e1
    a[8, 7] = -4.34898841810699588477366255144e1
    a[9, 0] = 4.77662536438264365890433908527e-1
    a[9, 3] = -2.48811461997166764192642586468
    a[9, 4] = -5.90290826836842996371446475743e-1
    a[9, 5] = 2.12300514481811942347288949897e1
    a[9, 6] = 1.52792336328824235832596922938e1
    a[9, 7] = -3.32882109689848629194453265587e1
    a[9, 8] = -2.03312017085086261358222928593e-2
    a[10, 0] = -9.3714243008598732571704021658e-1
    a[10, 3] = 5.18637242884406370830023853209
    a[10, 4] = 1.09143734899672957818500254654
    a[10, 5] = -8.14978701074692612513997267357
    a[10, 6] = -1.85200656599969598641566180701e1
    a[10, 7] = 2.27394870993505042818970056734e1
    a[10, 8] = 2.49360555267965238987089396762
    a[10, 9] = -3.0467644718982195003823669022
    a[11, 0] = 2.27331014751653820792359768449
    a[11, 3] = -1.05344954667372501984066689879e1
    a[11, 4] = -2.00087205822486249909675718444
    a[11, 5] = -1.79589318631187989172765950534e1
    a[11, 6] = 2.79488845294199600508499808837e1
    a[11, 7] = -2.85899827713502369474065508674
    a[11, 8] = -8.87285693353062954433549289258
    a[11, 9] = 1.23605671757943030647266201528e1
    a[11, 10] = 6.43392746015763530355970484046e-1
    b = np.zeros(12)
    b[0] = 5.42937341165687622380535766363e-2
    b[5] = 4.45031289275240888144113950566
    b[6] = 1.89151789931450038304281599044
    b[7] = -5.8012039600105847814672114227
    b[8] = 3.1116436695781989440891606237e-1
    b[9] = -1.52160949662516078556178806805e-1
    b[10] = 2.01365400804030348374776537501e-1
    b[11] = 4.47106157277725905176885569043e-2
    c = np.array([0.0,
                  0.526001519587677318785587544488e-01,
                  0.789002279381515978178381316732e-01,
                  0.118350341907227396726757197510,
                  0.281649658092772603273242802490,
                  0.333333333333333333333333333333,
                  0.25,
                  0.307692307692307692307692307692,
                  0.651282051282051282051282051282,
                  0.6,
                  0.857142857142857142857142857142,
                  1.0])
    return Tableau('dop853', 8, a, b, c)


RK4 = _rk4()
RK6 = _rk6()
DOP853 = _dop853()
TABLEAUS = {t.name: t for t in (RK4, RK6, DOP853)}
