"""Robot models, defined once and shared by the MPC and the simulator.

The second-order unicycle has state ``(x, y, theta, v)`` and input ``(a, omega)``:

    x' = v cos(theta),  y' = v sin(theta),  theta' = omega,  v' = a

The same model is available as CasADi expressions (for the MPC) and as a vectorised numpy
integrator (for the simulator), both discretised with one classic RK4 step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.errors import ConfigError

__all__ = ["UnicycleLimits", "UnicycleModel"]


@dataclass(frozen=True, kw_only=True)
class UnicycleLimits:
    """Actuator and speed limits of a second-order unicycle.

    The defaults suit a Clearpath Jackal-like base driving at up to about 3 m/s and backing
    off at up to 0.5 m/s (a Jackal, like a Kobuki / Turtlebot 2, can reverse; the MPC keeps
    reversing a short, slow way out, e.g. to back away from someone walking at the robot).
    """

    v_min: float = -0.5
    """Lowest speed [m/s]: negative allows reversing at up to ``|v_min|``; 0 forbids it."""
    v_max: float = 3.0
    """Highest forward speed [m/s]."""
    a_min: float = -3.0
    """Strongest deceleration [m/s^2] (negative)."""
    a_max: float = 2.0
    """Strongest acceleration [m/s^2]."""
    omega_max: float = 1.5
    """Largest angular speed magnitude [rad/s]."""

    def __post_init__(self) -> None:
        values = (self.v_min, self.v_max, self.a_min, self.a_max, self.omega_max)
        if not all(math.isfinite(value) for value in values):
            raise ConfigError(f"UnicycleLimits must be finite, got {self!r}")
        if self.v_min > 0.0 or self.v_max <= 0.0 or self.v_min >= self.v_max:
            raise ConfigError(
                f"need v_min <= 0 < v_max, got v_min={self.v_min}, v_max={self.v_max}"
            )
        if self.a_min >= 0.0 or self.a_max <= 0.0:
            raise ConfigError(f"need a_min < 0 < a_max, got a_min={self.a_min}, a_max={self.a_max}")
        if self.omega_max <= 0.0:
            raise ConfigError(f"omega_max must be positive, got {self.omega_max}")


@dataclass(frozen=True, kw_only=True)
class UnicycleModel:
    """The second-order unicycle ``x = (x, y, theta, v)``, ``u = (a, omega)``."""

    limits: UnicycleLimits = UnicycleLimits()
    """Actuator and speed limits."""

    nx: int = 4
    """Number of states."""
    nu: int = 2
    """Number of inputs."""

    state_names: tuple[str, ...] = ("x", "y", "theta", "v")
    """State names, in vector order."""
    input_names: tuple[str, ...] = ("a", "omega")
    """Input names, in vector order."""

    # --- CasADi -------------------------------------------------------------------------
    def continuous(self, x: Any, u: Any) -> Any:
        """Continuous-time dynamics ``x' = f(x, u)`` for CasADi SX/MX column vectors."""
        return ca.vertcat(x[3] * ca.cos(x[2]), x[3] * ca.sin(x[2]), u[1], u[0])

    def discrete(self, dt: float, *, name: str = "F") -> ca.Function:
        """One RK4 step of length ``dt`` as a CasADi Function ``F(x, u) -> x_next``."""
        if not (math.isfinite(dt) and dt > 0.0):
            raise ConfigError(f"dt must be a positive number of seconds, got {dt!r}")
        x = ca.SX.sym("x", self.nx)
        u = ca.SX.sym("u", self.nu)
        k1 = self.continuous(x, u)
        k2 = self.continuous(x + dt / 2 * k1, u)
        k3 = self.continuous(x + dt / 2 * k2, u)
        k4 = self.continuous(x + dt * k3, u)
        x_next = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return ca.Function(name, [x, u], [x_next], ["x", "u"], ["x_next"])

    # --- numpy --------------------------------------------------------------------------
    def clip_input(self, u: FloatArray) -> FloatArray:
        """Clip inputs ``(..., 2)`` to the actuator limits."""
        lim = self.limits
        out = np.array(u, dtype=float, copy=True)
        out[..., 0] = np.clip(out[..., 0], lim.a_min, lim.a_max)
        out[..., 1] = np.clip(out[..., 1], -lim.omega_max, lim.omega_max)
        return out

    def step(self, x: FloatArray, u: FloatArray, dt: float) -> FloatArray:
        """Advance states ``(..., 4)`` by ``dt`` under inputs ``(..., 2)`` with RK4.

        Inputs are clipped to the actuator limits first and the resulting speed is clipped
        to ``[v_min, v_max]``, the way a real base saturates.
        """
        xs = np.asarray(x, dtype=float)
        if xs.shape == (4,) and np.shape(u) == (2,):
            return self._step_one(xs, np.asarray(u, dtype=float), dt)
        us = self.clip_input(np.asarray(u, dtype=float))
        lim = self.limits
        # Saturating the speed inside the step keeps the base from integrating beyond its
        # limits within one sample; acceleration is cut when the speed bound is reached.
        a = us[..., 0]
        v0 = xs[..., 3]
        a = np.where(v0 + a * dt > lim.v_max, (lim.v_max - v0) / dt, a)
        a = np.where(v0 + a * dt < lim.v_min, (lim.v_min - v0) / dt, a)
        us = us.copy()
        us[..., 0] = a

        def f(s: FloatArray) -> FloatArray:
            return np.stack(
                [
                    s[..., 3] * np.cos(s[..., 2]),
                    s[..., 3] * np.sin(s[..., 2]),
                    us[..., 1],
                    us[..., 0],
                ],
                axis=-1,
            )

        k1 = f(xs)
        k2 = f(xs + dt / 2 * k1)
        k3 = f(xs + dt / 2 * k2)
        k4 = f(xs + dt * k3)
        out: FloatArray = xs + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out[..., 3] = np.clip(out[..., 3], lim.v_min, lim.v_max)
        return out

    def _step_one(self, x: FloatArray, u: FloatArray, dt: float) -> FloatArray:
        """:meth:`step` for one state, with scalar arithmetic (the simulator's hot path)."""
        lim = self.limits
        a = min(max(float(u[0]), lim.a_min), lim.a_max)
        omega = min(max(float(u[1]), -lim.omega_max), lim.omega_max)
        px, py, th, v0 = float(x[0]), float(x[1]), float(x[2]), float(x[3])
        if v0 + a * dt > lim.v_max:
            a = (lim.v_max - v0) / dt
        if v0 + a * dt < lim.v_min:
            a = (lim.v_min - v0) / dt
        h = dt / 2
        # RK4 of (v cos th, v sin th, omega, a); th and v are linear in time within the step.
        c1, s1 = math.cos(th), math.sin(th)
        v2, th2 = v0 + h * a, th + h * omega
        c2, s2 = math.cos(th2), math.sin(th2)
        v4, th4 = v0 + dt * a, th + dt * omega
        c4, s4 = math.cos(th4), math.sin(th4)
        k_x = v0 * c1 + 4 * v2 * c2 + v4 * c4
        k_y = v0 * s1 + 4 * v2 * s2 + v4 * s4
        out = np.array([px + dt / 6 * k_x, py + dt / 6 * k_y, th + dt * omega, v4], dtype=float)
        out[3] = min(max(out[3], lim.v_min), lim.v_max)
        return out
