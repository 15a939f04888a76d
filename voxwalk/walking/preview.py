"""ZMP preview control on the cart-table model (Kajita et al. 2003; paper eq. 6-7).

One horizontal axis, sampled every ``dt_s``::

    x(k+1) = A x(k) + B u(k),  x = [c, c', c''],  u = c''' (jerk)
    p(k)   = C x(k),           C = [1, 0, -z_c / g]

The controller minimises sum Q_e (p - p_ref)^2 + R u^2 over an augmented system that carries
the integral of the ZMP error (Katayama et al.), giving ``u(k) = -G_i sum e - G_x x(k)
- sum_{j=1..N} G_d(j) p_ref(k+j)``. Known properties (tested): ``G_d(1) = -G_i`` and the
preview gains ``G_d(j)`` decay to ~0 within the horizon.

The gains depend on z_c only through C, so :class:`GainTable` tabulates them over a range of
heights and interpolates; :class:`PreviewAxis` lets C change at every tick, which is how a
time-varying CoM height and its vertical acceleration are handled (effective height
``z_c g / (g + z_c'')``, see :mod:`.pattern`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..geometry import GRAVITY_M_S2


def cart_table(dt_s: float, z_c_m: float, g: float = GRAVITY_M_S2) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Discrete cart-table model (A 3x3, B 3x1, C 1x3) for CoM height ``z_c_m`` [m]."""
    if dt_s <= 0 or z_c_m <= 0:
        raise ValueError(f"cart_table: expected dt_s > 0 and z_c_m > 0, got {dt_s}, {z_c_m}")
    A = np.array([[1.0, dt_s, dt_s**2 / 2], [0.0, 1.0, dt_s], [0.0, 0.0, 1.0]])
    B = np.array([[dt_s**3 / 6], [dt_s**2 / 2], [dt_s]])
    C = np.array([[1.0, 0.0, -z_c_m / g]])
    return A, B, C


@dataclass(frozen=True)
class PreviewGains:
    """Gains of the preview controller for one CoM height.

    G_i: integral gain (scalar); G_x: state gain (3,); G_d: preview gains (N,) for
    p_ref(k+1..k+N); P: the DARE solution (4x4) of the augmented system."""

    dt_s: float
    z_c_m: float
    G_i: float
    G_x: np.ndarray
    G_d: np.ndarray
    P: np.ndarray


def preview_gains(dt_s: float, z_c_m: float, horizon_s: float = 1.6, q_e: float = 1.0,
                  r: float = 1e-6, g: float = GRAVITY_M_S2) -> PreviewGains:
    """Solve the discrete algebraic Riccati equation of the augmented system (scipy DARE)."""
    A, B, C = cart_table(dt_s, z_c_m, g)
    n_prev = int(round(horizon_s / dt_s))
    if n_prev < 1:
        raise ValueError(f"preview horizon {horizon_s} s is shorter than one tick of {dt_s} s")
    # Augmented state [e_sum; dx] (incremental form): x~(k+1) = A~ x~(k) + B~ du(k).
    At = np.zeros((4, 4))
    At[0, 0] = 1.0
    At[0, 1:] = (C @ A).ravel()
    At[1:, 1:] = A
    Bt = np.vstack([C @ B, B])
    Qt = np.zeros((4, 4))
    Qt[0, 0] = q_e
    Rt = np.array([[r]])
    P = scipy.linalg.solve_discrete_are(At, Bt, Qt, Rt)
    S = float((Rt + Bt.T @ P @ Bt)[0, 0])
    K = (Bt.T @ P @ At) / S  # (1, 4)
    G_i = float(K[0, 0])
    G_x = K[0, 1:].copy()
    Ac = At - Bt @ K
    It = np.array([[1.0], [0.0], [0.0], [0.0]])
    X = -Ac.T @ P @ It
    G_d = np.empty(n_prev)
    G_d[0] = -G_i
    for j in range(1, n_prev):
        G_d[j] = float((Bt.T @ X)[0, 0]) / S
        X = Ac.T @ X
    return PreviewGains(dt_s, z_c_m, G_i, G_x, G_d, P)


@functools.lru_cache(maxsize=256)
def _cached_gains(dt_s: float, z_mm: int, horizon_s: float, q_e: float, r: float) -> PreviewGains:
    return preview_gains(dt_s, z_mm / 1000.0, horizon_s, q_e, r)


class GainTable:
    """Preview gains tabulated every ``step_m`` over CoM heights, linearly interpolated."""

    def __init__(self, dt_s: float, horizon_s: float = 1.6, q_e: float = 1.0, r: float = 1e-6,
                 step_m: float = 0.01):
        self.dt_s, self.horizon_s, self.q_e, self.r, self.step_m = dt_s, horizon_s, q_e, r, step_m
        self.n_preview = int(round(horizon_s / dt_s))
        self._memo: dict[int, tuple[float, np.ndarray, np.ndarray]] = {}

    def _at(self, z_m: float) -> PreviewGains:
        return _cached_gains(self.dt_s, int(round(z_m * 1000)), self.horizon_s, self.q_e, self.r)

    def gains(self, z_c_m: float) -> tuple[float, np.ndarray, np.ndarray]:
        """(G_i, G_x (3,), G_d (N,)) at height ``z_c_m`` [m]."""
        if not (0.05 < z_c_m < 5.0):
            raise ValueError(f"CoM height {z_c_m:.3f} m is outside (0.05, 5) m")
        key = int(round(z_c_m * 1e5))  # 10 um bins: interpolated gains reused at a steady height
        hit = self._memo.get(key)
        if hit is not None:
            return hit
        if len(self._memo) > 4096:
            self._memo.clear()
        self._memo[key] = out = self._interp(key / 1e5)
        return out

    def _interp(self, z_c_m: float) -> tuple[float, np.ndarray, np.ndarray]:
        lo = np.floor(z_c_m / self.step_m) * self.step_m
        a = (z_c_m - lo) / self.step_m
        g0, g1 = self._at(lo), self._at(lo + self.step_m)
        if a < 1e-9:
            return g0.G_i, g0.G_x, g0.G_d
        return ((1 - a) * g0.G_i + a * g1.G_i, (1 - a) * g0.G_x + a * g1.G_x,
                (1 - a) * g0.G_d + a * g1.G_d)


class PreviewAxis:
    """State of the preview controller along x and y together (state (3, 2): c, c', c'')."""

    def __init__(self, table: GainTable, c0_m: np.ndarray):
        c0_m = np.asarray(c0_m, dtype=np.float64)
        if c0_m.shape != (2,):
            raise ValueError(f"PreviewAxis: expected the initial CoM (2,), got {c0_m.shape}")
        self.table = table
        self.x = np.zeros((3, 2))
        self.x[0] = c0_m
        self.e_sum = np.zeros(2)
        A, B, _ = cart_table(table.dt_s, 1.0)
        self.A, self.B = A, B[:, 0]

    def step(self, p_ref_future: np.ndarray, z_eff_m: float) -> tuple[np.ndarray, np.ndarray]:
        """Advance one tick. ``p_ref_future`` (N+1, 2): p_ref(k..k+N); ``z_eff_m``: effective
        CoM height of this tick. Returns (ZMP of the model at tick k (2,), jerk (2,))."""
        N = self.table.n_preview
        if p_ref_future.shape != (N + 1, 2):
            raise ValueError(f"expected p_ref_future ({N + 1}, 2), got {p_ref_future.shape}")
        G_i, G_x, G_d = self.table.gains(z_eff_m)
        p = self.x[0] - z_eff_m / GRAVITY_M_S2 * self.x[2]
        self.e_sum += p - p_ref_future[0]
        u = -G_i * self.e_sum - G_x @ self.x - G_d @ p_ref_future[1:]
        self.x = self.A @ self.x + np.outer(self.B, u)
        return p, u
