"""Pattern generation: footsteps -> ZMP reference -> CoM, with a changing waist height."""

import numpy as np
import pytest

from voxwalk.errors import VoxwalkError
from voxwalk.formats.plan import Pose2D, Step
from voxwalk.walking.pattern import GeneratorParams, PatternGenerator, exact_zmp


def _steps(n=8, drop=0.0, length=0.2):
    steps, x, side = [], 0.0, "left"
    for i in range(n):
        x += length
        z = 1.0 - (drop if 2 <= i <= n - 3 else 0.0)
        steps.append(Step(i, side, Pose2D(x, 0.085 if side == "left" else -0.085), 0.8, 0.2, z))
        side = "right" if side == "left" else "left"
    steps.append(Step(n, side, Pose2D(x, 0.085 if side == "left" else -0.085), 0.8, 0.2, 1.0))
    return steps


def _run(steps, **kw):
    g = PatternGenerator(GeneratorParams(**kw), np.array([0, 0.085, 0, 0.0]), np.array([0, -0.085, 0, 0.0]), 1.0)
    g.add_steps(steps)
    out = []
    while not g.done:
        out.append(g.tick())
    return g, out


def test_zmp_reference_on_support_feet_and_swing_clearance():
    g, S = _run(_steps(), swing_clearance_m=0.05)
    for s in S:
        if s.contact == (True, False):   # right foot swinging: ZMP on the left foot
            assert np.allclose(s.zmp_ref_m, s.left_foot[:2])
        if s.contact == (False, True):
            assert np.allclose(s.zmp_ref_m, s.right_foot[:2])
    z = np.array([max(s.left_foot[2], s.right_foot[2]) for s in S])
    assert z.max() == pytest.approx(0.05, abs=1e-3)
    assert np.all(z >= 0)
    # feet end together at the last foothold
    assert S[-1].left_foot[0] == pytest.approx(1.6) and S[-1].right_foot[0] == pytest.approx(1.6)


def test_com_follows_zmp_and_ends_between_the_feet():
    g, S = _run(_steps())
    com = np.array([s.com_m for s in S])
    zr = np.array([s.zmp_ref_m for s in S])
    zm = np.array([s.zmp_model_m for s in S])
    assert np.sqrt(np.mean(np.sum((zm - zr) ** 2, axis=1))) < 0.01
    assert np.allclose(com[-1, :2], [1.6, 0.0], atol=5e-3)
    # the CoM swings less than the ZMP laterally (it stays inside the feet)
    assert np.abs(com[:, 1]).max() < 0.085


def test_variable_height_zmp_includes_vertical_acceleration():
    steps = _steps(drop=0.25)
    g, S = _run(steps)
    com = np.array([s.com_m for s in S])
    zr = np.array([s.zmp_ref_m for s in S])
    # waist really goes 25 cm down for several steps and back up
    wz = np.array([s.waist_z_m for s in S])
    assert wz.min() == pytest.approx(0.75, abs=1e-6) and wz[-1] == pytest.approx(1.0)
    assert np.sum(np.isclose(wz, 0.75)) * 0.005 > 2.0
    exact = exact_zmp(com[:, :2], com[:, 2], 0.005)
    err_corrected = np.sqrt(np.mean((exact - zr)[5:-5] ** 2))
    max_corrected = np.abs(exact - zr)[5:-5].max()
    g2, S2 = _run(steps, vertical_correction=False)
    com2 = np.array([s.com_m for s in S2])
    err_ignored = np.sqrt(np.mean((exact_zmp(com2[:, :2], com2[:, 2], 0.005) - zr)[5:-5] ** 2))
    max_ignored = np.abs(exact_zmp(com2[:, :2], com2[:, 2], 0.005) - zr)[5:-5].max()
    assert err_corrected < err_ignored
    assert max_corrected < 0.75 * max_ignored


def test_generator_can_be_fed_steps_incrementally():
    steps = _steps()
    g, S = _run(steps)
    g2 = PatternGenerator(GeneratorParams(), np.array([0, 0.085, 0, 0.0]), np.array([0, -0.085, 0, 0.0]), 1.0)
    g2.add_steps(steps[:4])
    S2 = [g2.tick() for _ in range(50)]
    g2.add_steps(steps[4:])
    while not g2.done:
        S2.append(g2.tick())
    assert len(S2) == len(S)
    assert np.allclose(S2[-1].com_m, S[-1].com_m, atol=1e-3)


def test_ticking_past_the_end_is_an_error():
    g, S = _run(_steps(2))
    with pytest.raises(VoxwalkError):
        g.tick()


def test_adding_steps_after_the_last_one_was_walked_is_an_error():
    steps = _steps(2)
    g = PatternGenerator(GeneratorParams(), np.array([0, 0.085, 0, 0.0]), np.array([0, -0.085, 0, 0.0]), 1.0)
    g.add_steps(steps)
    while g.k <= g.timeline.steps_end:
        g.tick()
    with pytest.raises(VoxwalkError, match="after the previous steps ended"):
        g.add_steps(_steps(2))
