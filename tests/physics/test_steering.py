"""The steering facts the whole project relies on: moving the tips moves and turns the robot."""

import math

import numpy as np
import pytest

from bicast_sim.physics.twin import Twin
from tests.physics.conftest import straight_manoeuvre


@pytest.fixture(scope="module")
def planar(straight_phantom):
    return Twin(straight_phantom)


def test_tips_moving_together_carry_the_robot(planar):
    poses, contacts = straight_manoeuvre(planar)
    travelled = poses[-1, 0] - poses[0, 0]
    assert travelled == pytest.approx(6.0, rel=0.10)
    assert contacts == 0
    assert np.abs(poses[:, 1]).max() < 0.05  # stays on the channel axis
    assert np.abs(poses[:, 2]).max() < math.radians(1.0)
    report = planar.magnetic_wrench()
    weight_net = planar.physical.weight_uN - planar.physical.buoyancy_uN
    assert report.vertical_force_uN > 10 * weight_net  # pressed onto the lid, not lifted
    assert not planar.off_lid()


def test_differential_tip_motion_turns_the_robot(chamber_phantom):
    twin = Twin(chamber_phantom)
    twin.reset([0.0, 0.0, 0.0])
    twin.hold(0.2)
    rate = math.radians(20.0)  # rad/s: the tips orbit the robot centre in opposite directions
    reach = twin.config.robot.magnet_offset_mm + twin.config.tips.axial_offset_mm
    worst = 0.0
    dt = 0.05
    for k in range(int(3.0 / dt)):
        angle = rate * (k + 0.5) * dt
        # Velocity of each tip on its circle: left tip at −reach·(cos, sin), right at +reach·(cos, sin).
        tangent = reach * rate * np.array([-math.sin(angle), math.cos(angle)])
        v = np.zeros((2, 4))
        v[0, :2], v[1, :2] = -tangent, tangent
        twin.step(v, dt)
        tips = twin.tips_mm()
        line = math.atan2(*(tips[1, :2] - tips[0, :2])[::-1])
        worst = max(worst, abs(math.remainder(twin.robot_pose()[2] - line, 2 * math.pi)))
    assert math.degrees(twin.robot_pose()[2]) == pytest.approx(60.0, abs=15.0)
    assert math.degrees(worst) < 15.0
    assert twin.wall_contacts() == 0


def test_planar_and_6dof_models_agree_on_the_straight_manoeuvre(planar, straight_phantom):
    free = Twin(straight_phantom, kind="free")
    if free.magnetics_mode != "plugin":
        pytest.skip("the 6-DOF comparison needs the compiled magnet plugin (50k steps)")
    p_planar, _ = straight_manoeuvre(planar)
    p_free, contacts = straight_manoeuvre(free)
    gap = np.linalg.norm(p_planar[:, :2] - p_free[:, :2], axis=1)
    assert gap.max() < 0.3
    assert contacts == 0
    assert abs(free.robot_tilt_deg()) < 5.0
    assert not free.off_lid()
