# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
External hand forces and the arm's environment (gravity, payload, hand force).

A hand force is any object with the :class:`HandForce` interface: the force on the hand
``force(p, v, t)`` in N, its Jacobians with respect to hand position and velocity, and a
potential energy (NaN when the force is not conservative). :class:`Spring` is the linear
spring of Uno et al. (1989) Fig. 6; :class:`CallableForce` wraps any user function and
differentiates it by central finite differences unless Jacobians are supplied.

All arrays broadcast over leading batch axes: ``p`` and ``v`` have shape ``(..., 2)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Optional, Protocol, runtime_checkable

import numpy as np

__all__ = ['HandForce', 'Spring', 'CallableForce', 'Environment']

# Relative central-difference step for CallableForce Jacobians: about cbrt(machine eps),
# which balances truncation (O(h^2)) against round-off (O(eps/h)).
_FD_STEP = 6e-6


def _plane_vector(name: str, value) -> np.ndarray:
    """Return ``value`` as a finite float array of shape (2,), or raise naming ``name``."""
    arr = np.array(value, dtype=float)
    if arr.shape != (2,):
        raise ValueError(f'{name} must have shape (2,), got {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise ValueError(f'{name} must be finite, got {arr.tolist()}')
    arr.setflags(write=False)
    return arr


def _finite_scalar(name: str, value, minimum: Optional[float] = None) -> float:
    """Return ``value`` as a finite float (>= ``minimum`` if given), or raise naming it."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be a real number, got {value!r}') from None
    if not np.isfinite(out):
        raise ValueError(f'{name} must be finite, got {out}')
    if minimum is not None and out < minimum:
        raise ValueError(f'{name} must be >= {minimum}, got {out}')
    return out


@runtime_checkable
class HandForce(Protocol):
    """Interface of an external force acting on the hand (end point) of the arm."""

    def force(self, p: np.ndarray, v: np.ndarray, t) -> np.ndarray:
        """
        Return the force on the hand in N, shape (..., 2).

        Parameters
        ----------
        p : ndarray, shape (..., 2)
            Hand position, m.
        v : ndarray, shape (..., 2)
            Hand velocity, m/s.
        t : float or ndarray, shape (...)
            Time, s.

        """

    def jacobians(self, p: np.ndarray, v: np.ndarray, t) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(dF/dp, dF/dv)``, each of shape (..., 2, 2), in N/m and N s/m."""

    def potential(self, p: np.ndarray) -> np.ndarray:
        """Return the potential energy in J, shape (...); NaN if not conservative."""


@dataclass(frozen=True)
class Spring:
    """
    Linear spring between the hand and a fixed anchor: ``F = -k (p - anchor)``.

    Parameters
    ----------
    stiffness : float
        Spring constant k, N/m (Uno et al. 1989 use 70 N/m). Must be >= 0.
    anchor : array_like, shape (2,)
        Fixed end of the spring in plane coordinates, m.

    """

    stiffness: float
    anchor: np.ndarray = field(default_factory=lambda: np.zeros(2))

    def __post_init__(self):
        """Validate and freeze the fields."""
        object.__setattr__(self, 'stiffness', _finite_scalar('stiffness', self.stiffness, 0.0))
        object.__setattr__(self, 'anchor', _plane_vector('anchor', self.anchor))

    def force(self, p, v, t=0.0):
        """Return ``-k (p - anchor)``, N, shape (..., 2)."""
        return -self.stiffness * (np.asarray(p, dtype=float) - self.anchor)

    def jacobians(self, p, v, t=0.0):
        """Return ``(-k I, 0)`` broadcast to shape (..., 2, 2)."""
        batch = np.shape(p)[:-1]
        dfdp = np.broadcast_to(-self.stiffness * np.eye(2), batch + (2, 2))
        return dfdp, np.zeros(batch + (2, 2))

    def potential(self, p):
        """Return ``k |p - anchor|^2 / 2``, J, shape (...)."""
        d = np.asarray(p, dtype=float) - self.anchor
        return 0.5 * self.stiffness * np.sum(d * d, axis=-1)

    def __eq__(self, other):
        """Compare by value (the anchor is an array)."""
        if not isinstance(other, Spring):
            return NotImplemented
        return self.stiffness == other.stiffness and np.array_equal(self.anchor, other.anchor)

    def __hash__(self):
        """Hash by value."""
        return hash((self.stiffness, tuple(self.anchor)))


@dataclass(frozen=True, eq=False)
class CallableForce:
    """
    Hand force given by an arbitrary function ``fun(p, v, t) -> (2,)`` in N.

    Parameters
    ----------
    fun : callable
        ``fun(p, v, t)`` with ``p``, ``v`` of shape (2,) (m, m/s) and ``t`` in s, returning the
        force, shape (2,), N. It is called once on construction (at ``probe``) to check the
        returned shape.
    jac_p, jac_v : callable, optional
        ``jac(p, v, t) -> (2, 2)`` analytic Jacobians dF/dp and dF/dv. When omitted they are
        computed by central finite differences with a relative step of about 6e-6.
    potential_fun : callable, optional
        ``potential_fun(p) -> float`` potential energy in J, for conservative forces. Without
        it :meth:`potential` returns NaN (the energy of a non-conservative force is undefined).
    vectorized : bool
        True if ``fun`` (and the Jacobians) accept batches of shape (..., 2) and ``t`` of
        shape (...); otherwise batches are evaluated one sample at a time.
    probe : array_like, shape (2,)
        Hand position used for the construction-time shape check, m.

    """

    fun: Callable
    jac_p: Optional[Callable] = None
    jac_v: Optional[Callable] = None
    potential_fun: Optional[Callable] = None
    vectorized: bool = False
    probe: tuple = (0.0, 0.4)

    def __post_init__(self):
        """Check that the callables are callable and return the documented shapes."""
        for name in ('fun', 'jac_p', 'jac_v', 'potential_fun'):
            value = getattr(self, name)
            if value is not None and not callable(value):
                raise ValueError(f'{name} must be callable, got {type(value).__name__}')
        p0 = _plane_vector('probe', self.probe)
        f0 = np.asarray(self.fun(p0, np.zeros(2), 0.0), dtype=float)
        if f0.shape != (2,):
            raise ValueError(f'fun must return shape (2,), got {f0.shape}')
        for name in ('jac_p', 'jac_v'):
            jac = getattr(self, name)
            if jac is not None:
                j0 = np.asarray(jac(p0, np.zeros(2), 0.0), dtype=float)
                if j0.shape != (2, 2):
                    raise ValueError(f'{name} must return shape (2, 2), got {j0.shape}')

    def _map(self, fn, p, v, t, out_shape):
        """Evaluate ``fn`` over a batch, sample by sample unless ``vectorized``."""
        p = np.asarray(p, dtype=float)
        v = np.asarray(v, dtype=float)
        if self.vectorized or p.ndim == 1:
            return np.asarray(fn(p, v, t), dtype=float)
        batch = np.broadcast_shapes(p.shape[:-1], v.shape[:-1], np.shape(t))
        pb = np.broadcast_to(p, batch + (2,)).reshape(-1, 2)
        vb = np.broadcast_to(v, batch + (2,)).reshape(-1, 2)
        tb = np.broadcast_to(np.asarray(t, dtype=float), batch).reshape(-1)
        out = np.empty((pb.shape[0],) + out_shape)
        for k in range(pb.shape[0]):
            out[k] = fn(pb[k], vb[k], tb[k])
        return out.reshape(batch + out_shape)

    def force(self, p, v, t=0.0):
        """Return ``fun(p, v, t)``, N, shape (..., 2)."""
        return self._map(self.fun, p, v, t, (2,))

    def _fd(self, p, v, t, wrt):
        """Central-difference Jacobian of the force with respect to p (wrt=0) or v (wrt=1)."""
        p = np.asarray(p, dtype=float)
        v = np.asarray(v, dtype=float)
        x = (p, v)[wrt]
        cols = []
        for i in range(2):
            h = _FD_STEP * np.maximum(1.0, np.abs(x[..., i]))
            dx = np.zeros(x.shape)
            dx[..., i] = h
            args_p = [p + dx, v] if wrt == 0 else [p, v + dx]
            args_m = [p - dx, v] if wrt == 0 else [p, v - dx]
            diff = self.force(*args_p, t) - self.force(*args_m, t)
            cols.append(diff / (2.0 * h)[..., None])
        return np.stack(cols, axis=-1)

    def jacobians(self, p, v, t=0.0):
        """Return ``(dF/dp, dF/dv)``, shape (..., 2, 2) each, analytic or finite-difference."""
        dfdp = (self._map(self.jac_p, p, v, t, (2, 2)) if self.jac_p is not None
                else self._fd(p, v, t, 0))
        dfdv = (self._map(self.jac_v, p, v, t, (2, 2)) if self.jac_v is not None
                else self._fd(p, v, t, 1))
        return dfdp, dfdv

    def potential(self, p):
        """Return the potential energy in J, shape (...); NaN without ``potential_fun``."""
        p = np.asarray(p, dtype=float)
        if self.potential_fun is None:
            return np.full(p.shape[:-1], np.nan)[()]
        if self.vectorized or p.ndim == 1:
            return np.asarray(self.potential_fun(p), dtype=float)[()]
        flat = p.reshape(-1, 2)
        out = np.array([float(self.potential_fun(x)) for x in flat])
        return out.reshape(p.shape[:-1])


@dataclass(frozen=True)
class Environment:
    """
    What acts on the arm besides its own dynamics.

    Parameters
    ----------
    gravity : array_like, shape (2,)
        Gravitational acceleration as a vector in the arm's plane, m/s^2. Zero for the
        horizontal plane; ``(0, 9.81)`` for Uno et al. Fig. 7, whose Y axis points down.
    payload_mass : float
        Point mass held in the hand, kg (>= 0).
    hand_force : HandForce or None
        External force on the hand, e.g. :class:`Spring`.

    """

    gravity: np.ndarray = field(default_factory=lambda: np.zeros(2))
    payload_mass: float = 0.0
    hand_force: Optional[HandForce] = None

    def __post_init__(self):
        """Validate and freeze the fields."""
        object.__setattr__(self, 'gravity', _plane_vector('gravity', self.gravity))
        object.__setattr__(self, 'payload_mass',
                           _finite_scalar('payload_mass', self.payload_mass, 0.0))
        hf = self.hand_force
        if hf is not None and not isinstance(hf, HandForce):
            raise ValueError('hand_force must provide force(p, v, t), jacobians(p, v, t) and '
                             f'potential(p); got {type(hf).__name__}')
        # Compared on every request by the kernel caches: a plain tuple compares fast.
        object.__setattr__(self, '_key', (float(self.gravity[0]) + 0.0,
                                          float(self.gravity[1]) + 0.0,
                                          float(self.payload_mass), self.hand_force))

    def __eq__(self, other):
        """Compare by value (gravity is an array)."""
        if not isinstance(other, Environment):
            return NotImplemented
        return self._key == other._key

    def __hash__(self):
        """Hash by value."""
        return hash(self._key)
