"""Preview gains (Kajita 2003) against known properties, and CoM tracking of a ZMP reference."""

import numpy as np
import pytest

from voxwalk.walking.preview import GainTable, PreviewAxis, cart_table, preview_gains


def test_integral_gain_is_minus_first_preview_gain():
    g = preview_gains(0.005, 0.8)
    assert g.G_d[0] == pytest.approx(-g.G_i, rel=1e-12)
    assert g.G_i > 0


def test_preview_gains_decay_within_horizon():
    g = preview_gains(0.005, 0.8, horizon_s=1.6)
    peak = np.max(np.abs(g.G_d))
    assert abs(g.G_d[-1]) < 0.02 * peak
    # monotone decay over the last half of the horizon
    tail = np.abs(g.G_d[len(g.G_d) // 2:])
    assert np.all(np.diff(tail) <= 1e-12)


def test_dare_solution_and_closed_loop_stable():
    g = preview_gains(0.005, 0.8)
    A, B, C = cart_table(0.005, 0.8)
    At = np.zeros((4, 4))
    At[0, 0] = 1
    At[0, 1:] = (C @ A).ravel()
    At[1:, 1:] = A
    Bt = np.vstack([C @ B, B])
    K = np.r_[g.G_i, g.G_x][None, :]
    eig = np.abs(np.linalg.eigvals(At - Bt @ K))
    assert np.all(eig < 1.0)
    # P solves the Riccati equation
    Q = np.diag([1.0, 0, 0, 0])
    P = g.P
    rhs = At.T @ P @ At - At.T @ P @ Bt @ np.linalg.inv(1e-6 + Bt.T @ P @ Bt) @ Bt.T @ P @ At + Q
    assert np.allclose(P, rhs, rtol=1e-6, atol=1e-6 * np.abs(P).max())


def test_gains_depend_on_height():
    lo, hi = preview_gains(0.005, 0.6), preview_gains(0.005, 0.9)
    assert not np.allclose(lo.G_x, hi.G_x)
    t = GainTable(0.005)
    gi, gx, gd = t.gains(0.755)
    a, b = preview_gains(0.005, 0.75), preview_gains(0.005, 0.76)
    assert a.G_i < gi < b.G_i or b.G_i < gi < a.G_i


def test_com_tracks_zmp_reference():
    rng = np.random.default_rng(0)
    t = GainTable(0.005)
    N = t.n_preview
    T = 1600
    ref = np.zeros((T + N + 1, 2))
    # random staircase of ZMP positions every 0.5 s after a 1 s hold, then hold for 2 s
    for k in range(200, 1200, 100):
        ref[k:] = rng.uniform(-0.1, 0.1, 2)
    ax = PreviewAxis(t, np.zeros(2))
    ps, cs = [], []
    for k in range(T):
        cs.append(ax.x[0].copy())  # CoM at tick k (before the update)
        p, _ = ax.step(ref[k:k + N + 1], 0.8)
        ps.append(p)
    ps, cs = np.array(ps), np.array(cs)
    # the model ZMP follows the reference (step changes cost a bounded transient)
    assert np.sqrt(np.mean((ps - ref[:T]) ** 2)) < 0.01
    # and the CoM settles onto the final ZMP
    assert np.allclose(cs[-1], ref[T - 1], atol=2e-3)
    # the CoM obeys the cart-table equation p = x - z/g x''
    xdd = np.gradient(np.gradient(cs, 0.005, axis=0), 0.005, axis=0)
    assert np.abs((cs - 0.8 / 9.81 * xdd) - ps)[5:-5].max() < 5e-3
