# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Sensor noise, motor noise and command delay of a simulated arm (off by default).

A real arm is measured by encoders and driven by motors, neither of them perfect. This module
models three imperfections, each off unless its parameter says otherwise, all drawn from a
generator the caller seeds (``np.random.default_rng(seed)``):

- **sensor noise**: white Gaussian noise of standard deviation ``position`` (rad) and
  ``velocity`` (rad/s) added to every measured joint angle and velocity of every sample
  (:meth:`NoiseModel.measure`); the arm's true state is untouched;
- **motor noise**: the torque actually applied is the commanded one plus white Gaussian noise
  whose standard deviation grows with the command, ``sqrt((torque_fraction |z|)^2 +
  torque_floor^2)`` N m per sample: signal-dependent noise after Harris & Wolpert (1998,
  Nature 394:780, "signal-dependent noise determines motor planning"), with a constant floor
  for a motor's own noise at zero torque. The two sources are independent, hence the sum of
  variances;
- **command delay**: the torque commanded for step k is applied at step ``k + delay_steps``;
  until then the arm keeps the torque it had.

What a simulator reports is then: joint angles and velocities as measured (noisy), and the
torque actually applied (``effort``: delayed and with motor noise), which a torque sensor on
the actuator would read. The initial torque of a movement is the arm's state and is not
redrawn; every later sample is. Samples are piecewise linear, so the applied torque stays
continuous.

Two ways in: :func:`apply_torque` for whole profiles from a known state (the in-process plant,
batches of rollouts), :class:`TorqueChannel` for a stream of blocks that keeps the delay line
between calls (the simulator node).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

__all__ = ['NoiseConfig', 'NoiseModel', 'TorqueChannel', 'apply_torque', 'resolve_noise']


def _std(name: str, value, n: int) -> np.ndarray:
    """Return a standard deviation as shape (n,), or raise naming ``name``."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(f'{name} must be a scalar or have {n} entries, got shape {arr.shape}')
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ValueError(f'{name} must be finite and >= 0, got {arr.tolist()}')
    return arr


@dataclass(frozen=True)
class NoiseConfig:
    """
    The noise of a simulated arm; the defaults (all zero) are a perfect arm.

    Parameters
    ----------
    position : float or array_like, shape (n,)
        Standard deviation of the measured joint angles, rad.
    velocity : float or array_like, shape (n,)
        Standard deviation of the measured joint velocities, rad/s.
    torque_fraction : float or array_like, shape (n,)
        Signal-dependent motor noise: standard deviation per unit |z| (0.05 is 5 % of |z|).
    torque_floor : float or array_like, shape (n,)
        Constant motor noise, N m.
    delay_steps : int
        Command delay, steps of the simulation (>= 0).

    """

    position: object = 0.0
    velocity: object = 0.0
    torque_fraction: object = 0.0
    torque_floor: object = 0.0
    delay_steps: int = 0

    def resolved(self, n: int, prefix: str = '') -> 'NoiseModel':
        """
        Return the checked model for ``n`` joints, or raise ValueError naming the field.

        ``prefix`` goes in front of the field names in the message (``'noise.'`` for the
        node's parameters).
        """
        stds = {name: _std(prefix + name, getattr(self, name), n)
                for name in ('position', 'velocity', 'torque_fraction', 'torque_floor')}
        delay = self.delay_steps
        if isinstance(delay, float) and delay.is_integer():
            delay = int(delay)
        if not isinstance(delay, (int, np.integer)) or isinstance(delay, bool) or delay < 0:
            raise ValueError(f'{prefix}delay_steps must be an integer >= 0, got {delay!r}')
        return NoiseModel(n=n, delay_steps=int(delay), **stds)


@dataclass(frozen=True)
class NoiseModel:
    """
    A :class:`NoiseConfig` checked for ``n`` joints (arrays of shape (n,)).

    Attributes
    ----------
    n : int
    position, velocity, torque_fraction, torque_floor : ndarray, shape (n,)
        As in :class:`NoiseConfig` (rad, rad/s, 1, N m).
    delay_steps : int

    """

    n: int
    position: np.ndarray
    velocity: np.ndarray
    torque_fraction: np.ndarray
    torque_floor: np.ndarray
    delay_steps: int

    @property
    def sensor(self) -> bool:
        """Return True when the measurement is noisy."""
        return bool(np.any(self.position > 0) or np.any(self.velocity > 0))

    @property
    def motor(self) -> bool:
        """Return True when the applied torque differs from the command."""
        return bool(np.any(self.torque_fraction > 0) or np.any(self.torque_floor > 0)
                    or self.delay_steps > 0)

    @property
    def enabled(self) -> bool:
        """Return True unless the arm is perfect."""
        return self.sensor or self.motor

    @property
    def measurement_std(self) -> np.ndarray:
        """Return the sensor noise of (theta, theta_dot), shape (2n,), rad and rad/s."""
        return np.concatenate([self.position, self.velocity])

    def measure(self, states: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """
        Return measured states: noise on the angles and velocities, the torque as it is.

        Parameters
        ----------
        states : ndarray, shape (..., 3n)
            True states (theta rad, theta_dot rad/s, z N m).
        rng : numpy.random.Generator
            Source of the noise.

        Returns
        -------
        ndarray, shape (..., 3n)
            A new array (``states`` itself when there is no sensor noise).

        """
        if not self.sensor:
            return states
        out = np.array(states, dtype=float)
        std = self.measurement_std
        out[..., :2 * self.n] += rng.standard_normal(out.shape[:-1] + (2 * self.n,)) * std
        return out

    def motor_noise(self, z: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Return ``z`` (..., n) plus the motor noise of each sample (no delay), N m."""
        if not (np.any(self.torque_fraction > 0) or np.any(self.torque_floor > 0)):
            return z
        std = np.sqrt((self.torque_fraction * z) ** 2 + self.torque_floor ** 2)
        return z + rng.standard_normal(z.shape) * std


def apply_torque(model: NoiseModel, z: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """
    Return the torque applied for whole commanded profiles that start from the arm's torque.

    Parameters
    ----------
    model : NoiseModel
        The arm's noise.
    z : ndarray, shape (..., N, n)
        Commanded torque at the samples, N m; ``z[..., 0, :]`` is the arm's torque at the
        start (a state: neither delayed nor redrawn).
    rng : numpy.random.Generator
        Source of the noise.

    Returns
    -------
    ndarray, shape (..., N, n)
        Applied torque; row k > 0 is the command of row ``max(k - delay_steps, 0)`` plus the
        motor noise.

    """
    if not model.motor:
        return z
    z = np.asarray(z, dtype=float)
    d = model.delay_steps
    out = np.array(z)
    if d:
        idx = np.maximum(np.arange(z.shape[-2]) - d, 0)
        out = out[..., idx, :]
    out[..., 1:, :] = model.motor_noise(out[..., 1:, :], rng)
    return out


class TorqueChannel:
    """
    The actuator of a streaming simulator: delay line and motor noise across blocks.

    Parameters
    ----------
    model : NoiseModel
        The arm's noise.
    z0 : array_like, shape (n,)
        Torque held at the start, N m (fills the delay line).
    rng : numpy.random.Generator
        Source of the noise.

    """

    def __init__(self, model: NoiseModel, z0, rng: np.random.Generator):
        self.model = model
        self.rng = rng
        self.reset(z0)

    def reset(self, z0) -> None:
        """Fill the delay line with ``z0`` (n,), N m: the arm was holding it."""
        z0 = np.asarray(z0, dtype=float)
        self._line = np.tile(z0, (self.model.delay_steps, 1))

    def play(self, z: np.ndarray) -> np.ndarray:
        """
        Return the torque applied over the next steps for the commands ``z`` (k, n), N m.

        The commands enter the delay line; what leaves it gets the motor noise.
        """
        z = np.asarray(z, dtype=float)
        if not self.model.motor:
            return z
        d = self.model.delay_steps
        if d:
            joined = np.vstack([self._line, z])
            applied, self._line = joined[:z.shape[0]], joined[z.shape[0]:]
        else:
            applied = z
        return self.model.motor_noise(np.array(applied), self.rng)


def resolve_noise(noise: Optional[NoiseConfig], n: int) -> Optional[NoiseModel]:
    """Return ``noise`` resolved for ``n`` joints, or None for no noise (None or all zero)."""
    if noise is None:
        return None
    model = noise.resolved(n) if isinstance(noise, NoiseConfig) else noise
    if not isinstance(model, NoiseModel) or model.n != n:
        raise ValueError(f'noise must be a NoiseConfig for {n} joints, got {noise!r}')
    return model if model.enabled else None
