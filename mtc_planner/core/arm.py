# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Planar n-link arm: parameters, kinematics, dynamics and analytic partial derivatives.

Conventions (Uno, Kawato & Suzuki 1989, Fig. 2): the shoulder is at the origin, theta_1 is
measured from +X towards +Y and theta_i (i > 1) relative to link i-1. In the horizontal plane
X points to the side (right) and Y forward; in the vertical plane of Fig. 7 Y points down, so
gravity is the plane vector (0, +9.81) m/s^2. The inertia I_i of link i is about its PROXIMAL
joint (Table 1). The actuator torque obeys eq. 3.1 generalised to n links::

    z = M(q) qdd + h(q, qd) + B qd + g(q) - J(q)^T F(p, v, t)

with M the inertia matrix, h the Coriolis/centripetal torque, B = diag(b) the joint
viscosity, g the gravity torque and F the external hand force. The state of the torque-change
model (eqs. 5.1-5.3) is X = (q, qd, z), length 3n, with control u = dz/dt.

Derivation used throughout. With absolute link angles phi = T q (T lower-triangular ones),
the kinetic energy is ``phid^T D(phi) phid / 2`` with ``D_jk = c_jk cos(phi_j - phi_k)``,
``c_jj = I_j + L_j^2 sum_{l>j} M_l`` and ``c_jk = L_min(j,k) beta_max(j,k)`` (j != k), where
``beta_k = M_k S_k + L_k sum_{l>k} M_l`` is the first mass moment of links k..n about joint k.
Lagrange's equations in phi read ``D phidd + S phid^2 = Q`` with ``S_jk = c_jk sin(phi_j -
phi_k)``, and joint torques are ``T^T Q``. So ``M = T^T D T``, ``h = T^T S phid^2``, and the
gravity potential is ``V = -sum_j beta_j g . e(phi_j)`` with ``e(a) = (cos a, sin a)``.

Every method accepts a single sample (shape (n,)) or a batch over time (shape (N, n)); the
outputs gain the same leading axis.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Mapping, Optional

import numpy as np

from mtc_planner.core.forces import Environment, HandForce, Spring

__all__ = ['ArmParams', 'Arm', 'joint_names', 'link_count']

_PARAM_FIELDS = ('mass', 'length', 'com', 'inertia', 'viscosity')
# Names of the first joints; joints beyond them are numbered (joint4, joint5, ...).
_NAMED_JOINTS = ('shoulder', 'elbow', 'wrist')
_UNITS = {'mass': 'kg', 'length': 'm', 'com': 'm', 'inertia': 'kg m^2',
          'viscosity': 'N m s/rad'}

# Slack on the parallel-axis check I >= M S^2, relative to I, so that values rounded to the
# printed precision (or folded payloads) are not rejected by round-off.
_PARALLEL_AXIS_RTOL = 1e-9
# Slack on |cos(theta_2)| <= 1 in inverse kinematics: targets this close to the workspace
# boundary are treated as on it rather than unreachable.
_IK_COS_TOL = 1e-12


def joint_names(n: int) -> tuple:
    """
    Return the joint names of an n-link arm, shoulder outwards (the order of every array).

    ``shoulder``, ``elbow``, ``wrist``, then ``joint4``, ``joint5``, ... for n > 3. These are
    the names of ``joint_states``, of every ``JointTrajectory`` and ``PlanResult`` and of the
    revolute joints of the arm's URDF.

    Raises
    ------
    ValueError
        If n is not a non-negative integer (0 gives no names: an answer without samples).

    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ValueError(f'n must be a non-negative integer, got {n!r}')
    numbered = (f'joint{k + 1}' for k in range(len(_NAMED_JOINTS), n))
    return tuple(_NAMED_JOINTS[:n]) + tuple(numbered)


def link_count(sizes, default: int = 2) -> int:
    """
    Return the number of links n that per-joint arrays of the given sizes describe.

    n is the size most of the arrays share, among sizes of at least 2; ties go to `default`
    if it is among them, else to the smallest. Without any array of 2 or more entries it is
    `default`. An array of another size is then the one to name in an error: a three-entry
    ``mass`` among two-entry arrays is the odd one out, as is a two-entry ``mass`` among
    three-entry ones.

    Parameters
    ----------
    sizes : iterable of int
        Entries of each array (``mass``, ``length``, ...).
    default : int
        The arm's number of links when the sizes do not say.

    """
    counts = {}
    for size in sizes:
        if size >= 2:
            counts[size] = counts.get(size, 0) + 1
    if not counts:
        return int(default)
    most = max(counts.values())
    tied = sorted(size for size, count in counts.items() if count == most)
    return int(default) if default in tied else tied[0]


@dataclass(frozen=True, eq=False)
class ArmParams:
    """
    Physical parameters of a planar n-link arm, one entry per link (shoulder first).

    Parameters
    ----------
    mass : array_like, shape (n,)
        Link masses M_i, kg.
    length : array_like, shape (n,)
        Link lengths L_i (joint to next joint), m.
    com : array_like, shape (n,)
        Distance S_i from the proximal joint to the link's centre of mass, m.
    inertia : array_like, shape (n,)
        Rotary inertia I_i of link i about its proximal joint, kg m^2. Must satisfy the
        parallel-axis bound I_i >= M_i S_i^2.
    viscosity : array_like, shape (n,)
        Joint viscosity b_i, N m s/rad (= kg m^2/s).

    """

    mass: np.ndarray
    length: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    viscosity: np.ndarray

    def __post_init__(self):
        """Convert to read-only float arrays and validate shapes, signs and physics."""
        arrays = {}
        for name in _PARAM_FIELDS:
            arr = np.array(getattr(self, name), dtype=float)
            if arr.ndim != 1 or arr.size == 0:
                raise ValueError(f'{name} must be a non-empty 1-D array, got shape {arr.shape}')
            if not np.all(np.isfinite(arr)):
                raise ValueError(f'{name} must be finite, got {arr.tolist()}')
            arrays[name] = arr
        n = arrays['mass'].size
        for name, arr in arrays.items():
            if arr.size != n:
                raise ValueError(f'{name} must have shape ({n},) like mass, got {arr.shape}')
            if name != 'com' and np.any(arr < 0):
                raise ValueError(f'{name} must be >= 0 {_UNITS[name]}, got {arr.tolist()}')
        central = arrays['inertia'] - arrays['mass'] * arrays['com'] ** 2
        if np.any(central < -_PARALLEL_AXIS_RTOL * arrays['inertia']):
            raise ValueError('inertia (about the proximal joint) must be >= mass * com^2 '
                             f'(parallel-axis theorem), got inertia={arrays["inertia"].tolist()}'
                             f', mass * com^2={(arrays["mass"] * arrays["com"] ** 2).tolist()}')
        for name, arr in arrays.items():
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        # Value semantics at the cost of one bytes comparison (kernel caches look arms up by
        # value on every request); adding 0.0 makes -0.0 and 0.0 one key.
        object.__setattr__(self, '_key', b''.join((arrays[f] + 0.0).tobytes()
                                                  for f in _PARAM_FIELDS))

    @classmethod
    def uno1989(cls) -> 'ArmParams':
        """
        Return the two-link arm of Uno, Kawato & Suzuki (1989), Table 1.

        Link 1 is the upper arm (shoulder joint), link 2 the forearm (elbow joint).
        """
        # Table 1 of Uno et al. (1989); the single source of these numbers in the project.
        return cls(mass=(0.9, 1.1),          # kg
                   length=(0.25, 0.35),      # m
                   com=(0.11, 0.15),         # m, joint to centre of mass
                   inertia=(0.065, 0.100),   # kg m^2, about the proximal joint
                   viscosity=(0.08, 0.08))   # kg m^2/s

    @classmethod
    def uno1989_with_hand(cls) -> 'ArmParams':
        """
        Return a redundant three-link arm: Table 1's two links and a light hand.

        Hand link 0.12 m, 0.4 kg, centre of mass 0.06 m from the wrist, 0.003 kg m^2 about
        the wrist, wrist viscosity 0.05 N m s/rad (not from the paper: a plausible hand for
        the redundant-arm examples and tests).
        """
        table1 = cls.uno1989()
        return cls(mass=(*table1.mass, 0.4), length=(*table1.length, 0.12),
                   com=(*table1.com, 0.06), inertia=(*table1.inertia, 0.003),
                   viscosity=(*table1.viscosity, 0.05))

    @property
    def n(self) -> int:
        """Return the number of links (and joints)."""
        return int(self.mass.size)

    def with_payload(self, mass) -> 'ArmParams':
        """
        Return the parameters with a point mass at the hand folded into the last link.

        Parameters
        ----------
        mass : float
            Payload mass, kg (>= 0), located at the distal end of the last link.

        Returns
        -------
        ArmParams
            Last link with mass M + m, centre of mass (M S + m L) / (M + m) and inertia
            I + m L^2 about its proximal joint.

        """
        m = float(mass)
        if not np.isfinite(m) or m < 0:
            raise ValueError(f'payload mass must be finite and >= 0 kg, got {mass!r}')
        if m == 0.0:
            return self
        mass_, com, inertia = self.mass.copy(), self.com.copy(), self.inertia.copy()
        length = self.length[-1]
        total = mass_[-1] + m
        com[-1] = (mass_[-1] * com[-1] + m * length) / total
        inertia[-1] = inertia[-1] + m * length ** 2
        mass_[-1] = total
        return ArmParams(mass=mass_, length=self.length, com=com, inertia=inertia,
                         viscosity=self.viscosity)

    def to_dict(self) -> dict:
        """Return the parameters as a dict of lists (for YAML and message parameters)."""
        return {name: getattr(self, name).tolist() for name in _PARAM_FIELDS}

    @classmethod
    def from_dict(cls, data: Mapping) -> 'ArmParams':
        """Build parameters from a mapping with exactly the keys of :meth:`to_dict`."""
        if not isinstance(data, Mapping):
            raise ValueError(f'arm params must be a mapping, got {type(data).__name__}')
        unknown = sorted(set(data) - set(_PARAM_FIELDS))
        if unknown:
            raise ValueError(f'unknown arm params field(s) {unknown}; '
                             f'expected {list(_PARAM_FIELDS)}')
        missing = [name for name in _PARAM_FIELDS if name not in data]
        if missing:
            raise ValueError(f'missing arm params field(s) {missing}')
        return cls(**{name: data[name] for name in _PARAM_FIELDS})

    def __eq__(self, other):
        """Compare by value."""
        if not isinstance(other, ArmParams):
            return NotImplemented
        return self._key == other._key

    def __hash__(self):
        """Hash by value."""
        return hash(self._key)

    def __repr__(self):
        """Show the parameters as lists."""
        body = ', '.join(f'{f}={getattr(self, f).tolist()}' for f in _PARAM_FIELDS)
        return f'ArmParams({body})'


def _tt_a_t(a: np.ndarray) -> np.ndarray:
    """
    Return ``T^T A T`` for ``A`` of shape (..., n, n), T lower-triangular ones.

    ``(T^T A T)_ik = sum_{a>=i, b>=k} A_ab``: reversed cumulative sums over both axes.
    """
    a = np.flip(np.cumsum(np.flip(a, axis=-1), axis=-1), axis=-1)
    return np.flip(np.cumsum(np.flip(a, axis=-2), axis=-2), axis=-2)


def _tt_w(w: np.ndarray) -> np.ndarray:
    """Return ``T^T w`` for ``w`` of shape (..., n): reversed cumulative sum."""
    return np.flip(np.cumsum(np.flip(w, axis=-1), axis=-1), axis=-1)


def _solve(m: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Solve ``m x = r`` for ``m`` (..., n, n) and ``r`` (..., n) or (..., n, k)."""
    vec = r.ndim == m.ndim - 1
    rhs = r[..., None] if vec else r
    if m.shape[-1] == 2:
        # Closed-form 2x2 inverse: several times cheaper than LAPACK for tiny systems.
        a, b = m[..., 0, 0, None], m[..., 0, 1, None]
        c, d = m[..., 1, 0, None], m[..., 1, 1, None]
        det = a * d - b * c
        x0 = (d * rhs[..., 0, :] - b * rhs[..., 1, :]) / det
        x1 = (a * rhs[..., 1, :] - c * rhs[..., 0, :]) / det
        out = np.stack([x0, x1], axis=-2)
    else:
        out = np.linalg.solve(m, rhs)
    return out[..., 0] if vec else out


class Arm:
    """
    Immutable planar-arm model: parameters plus environment.

    Parameters
    ----------
    params : ArmParams, optional
        Link parameters; :meth:`ArmParams.uno1989` by default.
    gravity : array_like, shape (2,)
        Gravity as a plane vector, m/s^2; ``(0, 0)`` for the horizontal plane.
    payload_mass : float
        Point mass held in the hand, kg; folded into the last link.
    hand_force : HandForce, optional
        External force on the hand (e.g. :class:`~mtc_planner.core.forces.Spring`).

    Notes
    -----
    All methods taking joint arrays accept shape (n,) or (N, n) (N samples in time, axis 0)
    and return arrays with the same leading axis. Joint angles in rad, velocities in rad/s,
    accelerations in rad/s^2, torques in N m. For a two-link arm, single samples (scalar t) of
    :meth:`inverse_dynamics`, :meth:`forward_dynamics` and :meth:`state_derivative` take a
    closed-form path on Python floats (about 20 times faster than the array path, which
    batches over time).

    """

    __slots__ = ('_params', '_env', '_eff', '_n', '_c', '_beta', '_length', '_visc', '_two',
                 '_spring', '_reach')

    def __init__(self, params: Optional[ArmParams] = None, gravity=(0.0, 0.0),
                 payload_mass: float = 0.0, hand_force: Optional[HandForce] = None):
        """Build the model and precompute the constant dynamic coefficients."""
        if params is None:
            params = ArmParams.uno1989()
        if not isinstance(params, ArmParams):
            raise ValueError(f'params must be an ArmParams, got {type(params).__name__}')
        env = Environment(gravity=gravity, payload_mass=payload_mass, hand_force=hand_force)
        eff = params.with_payload(env.payload_mass)
        n = params.n
        tail = np.concatenate([np.cumsum(eff.mass[::-1])[::-1][1:], [0.0]])  # sum_{l>j} M_l
        beta = eff.mass * eff.com + eff.length * tail
        j = np.arange(n)
        lo, hi = np.minimum.outer(j, j), np.maximum.outer(j, j)
        c = eff.length[lo] * beta[hi]
        c[j, j] = eff.inertia + eff.length ** 2 * tail
        for arr in (c, beta):
            arr.setflags(write=False)
        self._params, self._env, self._eff, self._n = params, env, eff, n
        self._c, self._beta, self._length, self._visc = c, beta, eff.length, eff.viscosity
        total = float(eff.length.sum())
        self._reach = (max(0.0, 2.0 * float(eff.length.max()) - total), total)
        # Plain-float constants of the closed-form two-link path (single samples): numpy's
        # per-call overhead dominates for 2 x 2 arrays, so it works on Python floats.
        self._two = None
        if n == 2:
            self._two = tuple(float(x) for x in (c[0, 0], c[0, 1], c[1, 1], beta[0], beta[1],
                                                 eff.length[0], eff.length[1],
                                                 eff.viscosity[0], eff.viscosity[1],
                                                 env.gravity[0], env.gravity[1]))
        hf = env.hand_force
        self._spring = ((hf.stiffness, float(hf.anchor[0]), float(hf.anchor[1]))
                        if type(hf) is Spring else None)

    @classmethod
    def from_environment(cls, params: Optional[ArmParams], environment: Environment) -> 'Arm':
        """Build an arm from parameters and an :class:`Environment`."""
        if not isinstance(environment, Environment):
            raise ValueError('environment must be an Environment, got '
                             f'{type(environment).__name__}')
        return cls(params, gravity=environment.gravity,
                   payload_mass=environment.payload_mass, hand_force=environment.hand_force)

    # ----------------------------------------------------------------- properties
    @property
    def n(self) -> int:
        """Return the number of joints."""
        return self._n

    @property
    def params(self) -> ArmParams:
        """Link parameters as given (without the payload)."""
        return self._params

    @property
    def effective_params(self) -> ArmParams:
        """Link parameters with the payload folded into the last link."""
        return self._eff

    @property
    def environment(self) -> Environment:
        """Gravity, payload and hand force."""
        return self._env

    @property
    def gravity(self) -> np.ndarray:
        """Gravity plane vector, m/s^2, shape (2,)."""
        return self._env.gravity

    @property
    def payload_mass(self) -> float:
        """Payload mass at the hand, kg."""
        return self._env.payload_mass

    @property
    def hand_force(self) -> Optional[HandForce]:
        """External hand force, or None."""
        return self._env.hand_force

    @property
    def reach(self) -> tuple[float, float]:
        """
        Return ``(r_min, r_max)``, the hand's distance range from the shoulder, m.

        Any n: the arm folds back to max(0, 2 L_longest - sum L) and stretches to sum L
        (|L1 - L2| and L1 + L2 for two links).
        """
        return self._reach

    def __repr__(self):
        """Summarise the model."""
        return (f'Arm(params={self._params!r}, gravity={self.gravity.tolist()}, '
                f'payload_mass={self.payload_mass}, hand_force={self.hand_force!r})')

    # ----------------------------------------------------------------- input checks
    def _joint(self, name: str, value) -> np.ndarray:
        """Return a joint-space array of shape (n,) or (N, n), or raise naming ``name``."""
        arr = np.asarray(value, dtype=float)
        if arr.ndim not in (1, 2) or arr.shape[-1] != self._n:
            raise ValueError(f'{name} must have shape ({self._n},) or (N, {self._n}), '
                             f'got {arr.shape}')
        if not np.all(np.isfinite(arr)):
            raise ValueError(f'{name} must be finite')
        return arr

    def _joints(self, **arrays) -> list[np.ndarray]:
        """Validate several joint arrays and check that their batch shapes agree."""
        out = [self._joint(name, value) for name, value in arrays.items()]
        shapes = {a.shape for a in out}
        if len(shapes) > 1:
            detail = ', '.join(f'{k}{a.shape}' for k, a in zip(arrays, out))
            raise ValueError(f'joint arrays must have the same shape, got {detail}')
        return out

    def _state(self, x) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Split a state X = (q, qd, z) of shape (3n,) or (N, 3n)."""
        arr = np.asarray(x, dtype=float)
        n3 = 3 * self._n
        if arr.ndim not in (1, 2) or arr.shape[-1] != n3:
            raise ValueError(f'X must have shape ({n3},) or (N, {n3}), got {arr.shape}')
        if not np.all(np.isfinite(arr)):
            raise ValueError('X must be finite')
        n = self._n
        return arr[..., :n], arr[..., n:2 * n], arr[..., 2 * n:]

    # ----------------------------------------------------------------- kinematics
    def _kin(self, q):
        """Return absolute angles phi, cos(phi), sin(phi) for (already checked) q."""
        phi = np.cumsum(q, axis=-1)
        return phi, np.cos(phi), np.sin(phi)

    def forward_kinematics(self, q) -> np.ndarray:
        """Return the hand position, m, shape (2,) or (N, 2), for joint angles q (rad)."""
        if self._two is not None and isinstance(q, np.ndarray) and q.shape == (2,):
            # One two-link posture (every request's ends): plain floats, a tenth of the time.
            q1, q2 = q.tolist()
            if not (math.isfinite(q1) and math.isfinite(q2)):
                raise ValueError('q must be finite')
            l1, l2 = self._two[5], self._two[6]
            return np.array([l1 * math.cos(q1) + l2 * math.cos(q1 + q2),
                             l1 * math.sin(q1) + l2 * math.sin(q1 + q2)])
        q = self._joint('q', q)
        _, cp, sp = self._kin(q)
        return np.stack([cp @ self._length, sp @ self._length], axis=-1)

    def joint_positions(self, q) -> np.ndarray:
        """Return shoulder, elbow(s) and hand positions, m, shape (n+1, 2) or (N, n+1, 2)."""
        q = self._joint('q', q)
        _, cp, sp = self._kin(q)
        seg = np.stack([self._length * cp, self._length * sp], axis=-1)
        zero = np.zeros(seg.shape[:-2] + (1, 2))
        return np.concatenate([zero, np.cumsum(seg, axis=-2)], axis=-2)

    def _jac(self, cp, sp):
        """Return the hand Jacobian (..., 2, n) from cos/sin of the absolute angles."""
        p = np.stack([-self._length * sp, self._length * cp], axis=-2)   # dp/dphi
        return np.flip(np.cumsum(np.flip(p, axis=-1), axis=-1), axis=-1)  # (dp/dphi) T

    def _jac_dot(self, cp, sp, phid):
        """Return dJ/dt (..., 2, n) from cos/sin of phi and the absolute rates phid."""
        w = self._length * phid
        qm = np.stack([-w * cp, -w * sp], axis=-2)                         # d(dp/dphi)/dt
        return np.flip(np.cumsum(np.flip(qm, axis=-1), axis=-1), axis=-1)

    def jacobian(self, q) -> np.ndarray:
        """Return the hand Jacobian dp/dq, m/rad, shape (2, n) or (N, 2, n)."""
        q = self._joint('q', q)
        _, cp, sp = self._kin(q)
        return self._jac(cp, sp)

    def jacobian_dot(self, q, qd) -> np.ndarray:
        """Return the time derivative of the hand Jacobian, shape (2, n) or (N, 2, n)."""
        q, qd = self._joints(q=q, qd=qd)
        _, cp, sp = self._kin(q)
        return self._jac_dot(cp, sp, np.cumsum(qd, axis=-1))

    def hand_velocity(self, q, qd) -> np.ndarray:
        """Return the hand velocity J qd, m/s, shape (2,) or (N, 2)."""
        q, qd = self._joints(q=q, qd=qd)
        _, cp, sp = self._kin(q)
        return np.einsum('...ij,...j->...i', self._jac(cp, sp), qd)

    def hand_acceleration(self, q, qd, qdd) -> np.ndarray:
        """Return the hand acceleration J qdd + Jdot qd, m/s^2, shape (2,) or (N, 2)."""
        q, qd, qdd = self._joints(q=q, qd=qd, qdd=qdd)
        _, cp, sp = self._kin(q)
        jac, jdot = self._jac(cp, sp), self._jac_dot(cp, sp, np.cumsum(qd, axis=-1))
        return (np.einsum('...ij,...j->...i', jac, qdd)
                + np.einsum('...ij,...j->...i', jdot, qd))

    def inverse_kinematics(self, p, elbow: str = 'positive') -> np.ndarray:
        """
        Return joint angles (rad) placing the hand at ``p`` (two-link arms only).

        Parameters
        ----------
        p : array_like, shape (2,) or (N, 2)
            Hand position, m.
        elbow : {'positive', 'negative'}
            Sign of theta_2: 'positive' gives 0 <= theta_2 <= pi (the human elbow's range
            for the right arm in these coordinates), 'negative' the mirror posture.

        Returns
        -------
        ndarray, shape (2,) or (N, 2)
            ``(theta_1, theta_2)`` with theta_1 in (-pi, pi].

        Raises
        ------
        ValueError
            If the arm is not two-link, ``p`` has the wrong shape or is not finite,
            ``elbow`` is unknown, or ``p`` is outside the annulus |L1 - L2| <= |p| <= L1 + L2.

        """
        if self._n != 2:
            raise ValueError(f'inverse_kinematics supports n == 2 only, this arm has n={self._n}')
        if elbow not in ('positive', 'negative'):
            raise ValueError(f"elbow must be 'positive' or 'negative', got {elbow!r}")
        p = np.asarray(p, dtype=float)
        if p.ndim not in (1, 2) or p.shape[-1] != 2:
            raise ValueError(f'p must have shape (2,) or (N, 2), got {p.shape}')
        if not np.all(np.isfinite(p)):
            raise ValueError('p must be finite')
        if p.ndim == 1:
            return self._inverse_kinematics_one(p, elbow)
        l1, l2 = self._length
        r2 = np.sum(p * p, axis=-1)
        cos2 = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        bad = np.abs(cos2) > 1.0 + _IK_COS_TOL
        if np.any(bad):
            r_bad = np.sqrt(np.atleast_1d(r2)[np.atleast_1d(bad)][0])
            rmin, rmax = self.reach
            raise ValueError(f'p is unreachable: hand distance {r_bad:.6g} m from the shoulder '
                             f'is outside [{rmin:.6g}, {rmax:.6g}] m')
        q2 = np.arccos(np.clip(cos2, -1.0, 1.0))
        if elbow == 'negative':
            q2 = -q2
        q1 = (np.arctan2(p[..., 1], p[..., 0])
              - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2)))
        q1 = np.mod(q1 + np.pi, 2.0 * np.pi) - np.pi
        q1 = np.where(q1 == -np.pi, np.pi, q1)
        return np.stack([q1, q2], axis=-1)

    def _inverse_kinematics_one(self, p, elbow):
        """Return :meth:`inverse_kinematics` of one point (2,) with plain floats."""
        x, y = p.tolist()
        l1, l2 = self._two[5], self._two[6]
        r2 = x * x + y * y
        cos2 = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        if abs(cos2) > 1.0 + _IK_COS_TOL:
            rmin, rmax = self.reach
            raise ValueError(f'p is unreachable: hand distance {math.sqrt(r2):.6g} m from the '
                             f'shoulder is outside [{rmin:.6g}, {rmax:.6g}] m')
        q2 = math.acos(min(1.0, max(-1.0, cos2)))
        if elbow == 'negative':
            q2 = -q2
        q1 = math.atan2(y, x) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
        q1 = (q1 + math.pi) % (2.0 * math.pi) - math.pi
        return np.array([math.pi if q1 == -math.pi else q1, q2])

    # ----------------------------------------------------------------- dynamics terms
    def _dmat(self, phi):
        """Return D (..., n, n) and S (..., n, n) of the absolute-angle Lagrangian."""
        delta = phi[..., :, None] - phi[..., None, :]
        return self._c * np.cos(delta), self._c * np.sin(delta)

    def _grav_abs(self, cp, sp):
        """Return dV/dphi (..., n) of the gravity potential."""
        gx, gy = self._env.gravity
        return self._beta * (gx * sp - gy * cp)

    def _ext(self, q, qd, cp, sp, t):
        """Return hand position, velocity, Jacobian and force (or None) for the hand force."""
        jac = self._jac(cp, sp)
        p = np.stack([cp @ self._length, sp @ self._length], axis=-1)
        v = np.einsum('...ij,...j->...i', jac, qd)
        hf = self._env.hand_force
        force = None if hf is None else np.asarray(hf.force(p, v, t), dtype=float)
        return p, v, jac, force

    def inertia_matrix(self, q) -> np.ndarray:
        """Return the joint-space inertia matrix M(q), kg m^2, shape (n, n) or (N, n, n)."""
        q = self._joint('q', q)
        d, _ = self._dmat(np.cumsum(q, axis=-1))
        return _tt_a_t(d)

    def coriolis(self, q, qd) -> np.ndarray:
        """Return the Coriolis/centripetal torque h(q, qd), N m, shape (n,) or (N, n)."""
        q, qd = self._joints(q=q, qd=qd)
        _, s = self._dmat(np.cumsum(q, axis=-1))
        phid = np.cumsum(qd, axis=-1)
        return _tt_w(np.einsum('...jk,...k->...j', s, phid * phid))

    def gravity_torque(self, q) -> np.ndarray:
        """
        Return the gravity torque g(q) = dV/dq, N m, shape (n,) or (N, n).

        This is the torque the actuators must supply to hold the arm against gravity.
        """
        q = self._joint('q', q)
        _, cp, sp = self._kin(q)
        return _tt_w(self._grav_abs(cp, sp))

    def external_torque(self, q, qd, t=0.0) -> np.ndarray:
        """Return J^T F, the joint torque produced by the hand force, N m, shape (n,)/(N, n)."""
        q, qd = self._joints(q=q, qd=qd)
        _, cp, sp = self._kin(q)
        _, _, jac, force = self._ext(q, qd, cp, sp, t)
        if force is None:
            return np.zeros_like(q)
        return np.einsum('...ij,...i->...j', jac, force)

    def _bias(self, q, qd, t):
        """Return (M, bias) with z = M qdd + bias, for checked q, qd."""
        phi, cp, sp = self._kin(q)
        d, s = self._dmat(phi)
        phid = np.cumsum(qd, axis=-1)
        w = np.einsum('...jk,...k->...j', s, phid * phid) + self._grav_abs(cp, sp)
        bias = _tt_w(w) + self._visc * qd
        _, _, jac, force = self._ext(q, qd, cp, sp, t)
        if force is not None:
            bias = bias - np.einsum('...ij,...i->...j', jac, force)
        return _tt_a_t(d), bias

    def _bias2(self, q1, q2, qd1, qd2, t):
        """
        Return (m11, m12, m22, bias1, bias2) of a two-link arm in closed form (floats).

        The same terms as :meth:`_bias` (module docstring) written out for n = 2, with
        phi = (q1, q1 + q2): D_12 = c12 cos(q2), S_12 = -c12 sin(q2).
        """
        c11, c12, c22, beta1, beta2, l1, l2, b1, b2, gx, gy = self._two
        c2, s2 = math.cos(q2), math.sin(q2)
        phi2 = q1 + q2
        ca, sa, cb, sb = math.cos(q1), math.sin(q1), math.cos(phi2), math.sin(phi2)
        pd1, pd2 = qd1, qd1 + qd2
        k = c12 * c2
        w1 = -c12 * s2 * pd2 * pd2 + beta1 * (gx * sa - gy * ca)
        w2 = c12 * s2 * pd1 * pd1 + beta2 * (gx * sb - gy * cb)
        bias1, bias2 = w1 + w2 + b1 * qd1, w2 + b2 * qd2
        hf = self._env.hand_force
        if hf is not None:
            j11, j12 = -l1 * sa - l2 * sb, -l2 * sb
            j21, j22 = l1 * ca + l2 * cb, l2 * cb
            px, py = l1 * ca + l2 * cb, l1 * sa + l2 * sb
            if self._spring is not None:
                stiff, ax, ay = self._spring
                fx, fy = -stiff * (px - ax), -stiff * (py - ay)
            else:
                vel = np.array([j11 * qd1 + j12 * qd2, j21 * qd1 + j22 * qd2])
                fx, fy = np.asarray(hf.force(np.array([px, py]), vel, t), dtype=float)
            bias1 -= j11 * fx + j21 * fy
            bias2 -= j12 * fx + j22 * fy
        return c11 + 2.0 * k + c22, k + c22, c22, bias1, bias2

    def _accel2(self, q1, q2, qd1, qd2, z1, z2, t):
        """Return the two-link joint accelerations (floats) by Cramer's rule."""
        m11, m12, m22, b1, b2 = self._bias2(q1, q2, qd1, qd2, t)
        r1, r2 = z1 - b1, z2 - b2
        det = m11 * m22 - m12 * m12
        return (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det

    def _single2(self, t, **arrays):
        """Return the arrays as lists of floats for a single two-link sample, else None."""
        if self._two is None or np.ndim(t) != 0:
            return None
        out = []
        for name, value in arrays.items():
            arr = np.asarray(value, dtype=float)
            if arr.ndim != 1 or arr.size not in (2, 6):
                return None
            vals = arr.tolist()
            if not all(map(math.isfinite, vals)):
                raise ValueError(f'{name} must be finite')
            out.append(vals)
        return out

    def inverse_dynamics(self, q, qd, qdd, t=0.0) -> np.ndarray:
        """
        Return the actuator torque z = M qdd + h + B qd + g - J^T F, N m.

        Parameters
        ----------
        q, qd, qdd : array_like, shape (n,) or (N, n)
            Joint angles (rad), velocities (rad/s) and accelerations (rad/s^2).
        t : float or array_like, shape (N,)
            Time, s (only time-dependent hand forces use it).

        Returns
        -------
        ndarray, shape (n,) or (N, n)

        """
        single = self._single2(t, q=q, qd=qd, qdd=qdd)
        if single is not None and all(len(v) == 2 for v in single):
            (q1, q2), (qd1, qd2), (a1, a2) = single
            m11, m12, m22, b1, b2 = self._bias2(q1, q2, qd1, qd2, t)
            return np.array([m11 * a1 + m12 * a2 + b1, m12 * a1 + m22 * a2 + b2])
        q, qd, qdd = self._joints(q=q, qd=qd, qdd=qdd)
        m, bias = self._bias(q, qd, t)
        return np.einsum('...ij,...j->...i', m, qdd) + bias

    def forward_dynamics(self, q, qd, z, t=0.0) -> np.ndarray:
        """
        Return the joint acceleration qdd = M^-1 (z - h - B qd - g + J^T F), rad/s^2.

        Parameters
        ----------
        q, qd, z : array_like, shape (n,) or (N, n)
            Joint angles (rad), velocities (rad/s) and actuator torques (N m).
        t : float or array_like, shape (N,)
            Time, s.

        Returns
        -------
        ndarray, shape (n,) or (N, n)

        """
        single = self._single2(t, q=q, qd=qd, z=z)
        if single is not None and all(len(v) == 2 for v in single):
            (q1, q2), (qd1, qd2), (z1, z2) = single
            return np.array(self._accel2(q1, q2, qd1, qd2, z1, z2, t))
        q, qd, z = self._joints(q=q, qd=qd, z=z)
        m, bias = self._bias(q, qd, t)
        return _solve(m, z - bias)

    def holding_torque(self, q, t=0.0) -> np.ndarray:
        """Return the static torque holding posture q at rest, g(q) - J^T F(p, 0, t), N m."""
        if (self._two is not None and isinstance(q, np.ndarray) and q.shape == (2,)
                and np.ndim(t) == 0):
            q1, q2 = q.tolist()
            if not (math.isfinite(q1) and math.isfinite(q2)):
                raise ValueError('q must be finite')
            # inverse_dynamics' closed form with qd = qdd = 0: the bias terms alone.
            return np.array(self._bias2(q1, q2, 0.0, 0.0, t)[3:])
        q = self._joint('q', q)
        return self.inverse_dynamics(q, np.zeros_like(q), np.zeros_like(q), t)

    def energy(self, q, qd) -> np.ndarray:
        """
        Return the kinetic plus potential energy, J, shape () or (N,).

        The potential energy is that of gravity plus the hand force's ``potential(p)``; a
        non-conservative hand force makes the result NaN.
        """
        q, qd = self._joints(q=q, qd=qd)
        phi, cp, sp = self._kin(q)
        d, _ = self._dmat(phi)
        phid = np.cumsum(qd, axis=-1)
        kinetic = 0.5 * np.einsum('...j,...jk,...k->...', phid, d, phid)
        gx, gy = self._env.gravity
        total = kinetic - (self._beta * (gx * cp + gy * sp)).sum(axis=-1)
        hf = self._env.hand_force
        if hf is not None:
            p = np.stack([cp @ self._length, sp @ self._length], axis=-1)
            total = total + hf.potential(p)
        return total[()] if np.ndim(total) == 0 else total

    # ----------------------------------------------------------------- state equation
    def state_derivative(self, t, X, u) -> np.ndarray:
        """
        Return f(X, u) of Uno et al. eq. 5.3: d(q, qd, z)/dt = (qd, qdd, u).

        Parameters
        ----------
        t : float or array_like, shape (N,)
            Time, s.
        X : array_like, shape (3n,) or (N, 3n)
            State (q rad, qd rad/s, z N m).
        u : array_like, shape (n,) or (N, n)
            Control dz/dt, N m/s.

        Returns
        -------
        ndarray, shape (3n,) or (N, 3n)

        """
        single = self._single2(t, X=X, u=u)
        if single is not None and len(single[0]) == 6 and len(single[1]) == 2:
            (q1, q2, qd1, qd2, z1, z2), (u1, u2) = single
            a1, a2 = self._accel2(q1, q2, qd1, qd2, z1, z2, t)
            return np.array([qd1, qd2, a1, a2, u1, u2])
        q, qd, z = self._state(X)
        u = self._joint('u', u)
        if u.shape != q.shape:
            raise ValueError(f'u must have shape {q.shape} to match X, got {u.shape}')
        m, bias = self._bias(q, qd, t)
        return np.concatenate([qd, _solve(m, z - bias), u], axis=-1)

    def control_jacobian(self) -> np.ndarray:
        """Return the constant df/du = [0; 0; I], shape (3n, n)."""
        n = self._n
        out = np.zeros((3 * n, n))
        out[2 * n:] = np.eye(n)
        return out

    def state_jacobian(self, t, X, u=None) -> np.ndarray:
        """
        Return the analytic df/dX of eq. 5.3, shape (3n, 3n) or (N, 3n, 3n).

        ``f`` is linear in u, so df/dX does not depend on it; ``u`` is accepted for the
        ``fun(t, X, u)`` calling convention. With r = z - h - B qd - g + J^T F and
        qdd = M^-1 r, the blocks are d qdd/dq = M^-1 (dr/dq - d(M qdd)/dq),
        d qdd/dqd = M^-1 dr/dqd and d qdd/dz = M^-1; all derivatives of the dynamics terms
        are analytic, including those of gravity and of the hand force through the
        hand-force Jacobians dF/dp, dF/dv (analytic for :class:`Spring`).
        """
        q, qd, z = self._state(X)
        n = self._n
        phi, cp, sp = self._kin(q)
        d, s = self._dmat(phi)
        phid = np.cumsum(qd, axis=-1)
        phid2 = phid * phid
        m = _tt_a_t(d)
        # Residual torque r and the acceleration it produces.
        w = np.einsum('...jk,...k->...j', s, phid2) + self._grav_abs(cp, sp)
        r = z - _tt_w(w) - self._visc * qd
        p, v, jac, force = self._ext(q, qd, cp, sp, t)
        if force is not None:
            r = r + np.einsum('...ij,...i->...j', jac, force)
        qdd = _solve(m, r)
        phidd = np.cumsum(qdd, axis=-1)
        eye = np.eye(n)
        # d(D w)/dphi_j with w = phidd fixed: K_aj = S_aj w_j - delta_aj (S w)_a.
        sw = np.einsum('...ab,...b->...a', s, phidd)
        k_mat = s * phidd[..., None, :] - eye * sw[..., :, None]
        # d(S phid^2)/dphi_j: H_aj = delta_aj (D phid^2)_a - D_aj phid_j^2.
        dphid2 = np.einsum('...ab,...b->...a', d, phid2)
        h_q = eye * dphid2[..., :, None] - d * phid2[..., None, :]
        # d(S phid^2)/dphid = 2 S diag(phid).
        h_qd = 2.0 * s * phid[..., None, :]
        gx, gy = self._env.gravity
        g_q = eye * (self._beta * (gx * cp + gy * sp))[..., :, None]
        dr_dq = -_tt_a_t(h_q + g_q)
        dr_dqd = -_tt_a_t(h_qd) - np.diag(self._visc)
        if force is not None:
            dfdp, dfdv = self._env.hand_force.jacobians(p, v, t)
            dfdp, dfdv = np.asarray(dfdp, dtype=float), np.asarray(dfdv, dtype=float)
            # d(J^T F)/dq = [d(dp/dphi)^T/dphi . F] + J^T dF/dp J + J^T dF/dv dv/dq, with
            # dv/dq = Jdot-like matrix (columns -L_j e(phi_j) phid_j, times T).
            e_f = cp * force[..., 0, None] + sp * force[..., 1, None]
            own = _tt_a_t(eye * (-self._length * e_f)[..., :, None])
            dv_dq = self._jac_dot(cp, sp, phid)
            jt = np.swapaxes(jac, -1, -2)
            dr_dq = dr_dq + own + jt @ dfdp @ jac + jt @ dfdv @ dv_dq
            dr_dqd = dr_dqd + jt @ dfdv @ jac
        dm_qdd = _tt_a_t(k_mat)
        out = np.zeros(q.shape[:-1] + (3 * n, 3 * n))
        out[..., :n, n:2 * n] = eye
        out[..., n:2 * n, :n] = _solve(m, dr_dq - dm_qdd)
        out[..., n:2 * n, n:2 * n] = _solve(m, dr_dqd)
        out[..., n:2 * n, 2 * n:] = _solve(m, np.broadcast_to(eye, m.shape))
        return out
