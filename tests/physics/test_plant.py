"""The plant variations (``physics.plant``): seeded draws inside the pre-registered ranges, and each
variation entering the physics the way its definition says (checked against independent reasoning:
linearity of the magnetics in each magnet's moment, rigid shifts, the viscosity law, geometry)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from bicast_sim.env import NavigateEnv
from bicast_sim.physics.config import MountingConfig, TwinConfig
from bicast_sim.physics.plant import (
    NOMINAL,
    VISCOSITY_SLOPE_PER_K,
    CameraCalibrationError,
    PlantParams,
    PlantRanges,
    plant_for,
)
from bicast_sim.physics.twin import Twin


def test_documented_ranges():
    """The defaults are the pre-registered values of docs/plant_and_perception.md."""
    r = PlantRanges()
    assert r.remanence_T == (1.28, 1.48)
    assert (r.tilt_sd_deg, r.tilt_max_deg) == (1.5, 5.0)
    assert r.tip_offset_sd_mm == (0.1, 0.1, 0.05)
    assert r.lid_friction_kinetic == (0.12, 0.25) and r.static_over_kinetic == (1.0, 1.3)
    assert r.oil_temperature_C == (20.0, 26.0)
    assert (r.width_sd_mm, r.width_max_mm) == (0.05, 0.1)
    assert (r.camera_scale_sd, r.camera_rotation_sd_deg, r.camera_offset_sd_mm) == (
        0.003,
        0.3,
        0.03,
    )
    # VTC 0.6 = 1 − η(99 °C)/η(38 °C)
    assert math.exp(VISCOSITY_SLOPE_PER_K * 61.0) == pytest.approx(0.4)


def test_draws_are_seeded_and_inside_the_ranges():
    r = PlantRanges()
    draws = [plant_for("randomized", seed, 7) for seed in range(200)]
    assert plant_for("randomized", 5, 7) == draws[5]
    assert len({d.tip_remanence_T for d in draws}) == 200
    for d in draws:
        assert r.remanence_T[0] <= d.tip_remanence_T <= r.remanence_T[1]
        assert r.lid_friction_kinetic[0] <= d.lid_friction_kinetic <= r.lid_friction_kinetic[1]
        assert (
            d.lid_friction_kinetic <= d.lid_friction_static <= 1.3 * d.lid_friction_kinetic + 1e-12
        )
        assert 20.0 <= d.oil_temperature_C <= 26.0
        assert len(d.width_offset_mm) == 7 and max(map(abs, d.width_offset_mm)) <= 0.1
        assert all(t[0] <= 5.0 for t in (*d.mounting.tip_tilt_deg, *d.mounting.robot_tilt_deg))
    offsets = np.array([d.mounting.tip_offset_mm for d in draws])  # (200, 2, 3)
    assert np.std(offsets[..., 0]) == pytest.approx(0.1, rel=0.15)
    assert np.std(offsets[..., 2]) == pytest.approx(0.05, rel=0.15)
    # the other draws do not depend on how many vessels the phantom has
    assert replace(plant_for("randomized", 5, 3), width_offset_mm=()) == replace(
        draws[5], width_offset_mm=()
    )


def test_nominal_plant_is_the_model(tree_phantom):
    assert NOMINAL.twin_config() == replace(
        TwinConfig(), contact=replace(TwinConfig().contact, kinetic_friction=0.2)
    )
    assert NOMINAL.phantom(tree_phantom) is tree_phantom
    assert NOMINAL.viscosity_factor == 1.0


def test_viscosity_follows_temperature():
    cold = PlantParams(oil_temperature_C=20.0)
    assert cold.viscosity_factor == pytest.approx(math.exp(-5 * VISCOSITY_SLOPE_PER_K))
    assert cold.twin_config().oil.viscosity_g_mm_s == pytest.approx(0.98 * cold.viscosity_factor)


def test_magnetic_force_scales_with_each_remanence(tree_phantom):
    """The wrench is linear in each magnet's moment (m = Br·V/µ0), so it scales as Br_tip·Br_robot."""
    pose = np.array([0.0, 0.0, 0.3])

    def force(plant):
        twin = Twin(tree_phantom, plant.twin_config(), magnetics_mode="python")
        twin.reset(
            pose, tips_mm=twin.trap_tip_positions(pose) + [[0.3, 0.1, 0.0], [0.0, -0.2, 0.0]]
        )
        return twin.magnetic_wrench().magnet_force_uN

    base = force(NOMINAL)
    scaled = force(PlantParams(tip_remanence_T=1.43, robot_remanence_T=1.35))
    np.testing.assert_allclose(scaled, base * (1.43 / 1.3) * (1.35 / 1.3), rtol=1e-9)


def test_tip_mounting_offset_moves_the_magnet_not_the_stage(tree_phantom):
    offset = ((0.12, -0.05, 0.0), (0.12, -0.05, 0.0))
    # Near-frictionless lid: at µ 0.2 a 0.13 mm shift of the trap lies inside the static-friction
    # dead band (µN/k ≈ 0.16 mm axially, test_trap.py) and the robot rightly stays put.
    plant = PlantParams(
        mounting=MountingConfig(tip_offset_mm=offset),
        lid_friction_static=1e-6,
        lid_friction_kinetic=1e-6,
    )
    twin = Twin(tree_phantom, plant.twin_config())
    pose = twin.start_pose("A")
    tips = twin.trap_tip_positions(pose)
    twin.reset(pose, tips_mm=tips)
    np.testing.assert_allclose(twin.tips_mm(), tips)  # the stage reports where it was sent
    magnets = twin.data.site_xpos[twin.tip_sites]
    np.testing.assert_allclose(magnets - tips, np.array(offset), atol=1e-12)
    # both magnets shifted alike shift the trap alike: the robot settles 0.13 mm over, heading kept
    twin.hold(1.0)
    moved = twin.robot_pose() - pose
    assert moved[:2] == pytest.approx([0.12, -0.05], abs=0.02)
    assert abs(moved[2]) < math.radians(1.0)


def test_magnetisation_tilt_turns_the_site_axis(tree_phantom):
    mounting = MountingConfig(
        tip_tilt_deg=((4.0, 90.0), (0.0, 0.0)), robot_tilt_deg=((3.0, 0.0), (0.0, 0.0))
    )
    twin = Twin(tree_phantom, PlantParams(mounting=mounting).twin_config())
    twin.reset(np.zeros(3))
    import mujoco

    mujoco.mj_kinematics(twin.model, twin.data)
    tip_axis = twin.data.site_xmat[twin.tip_sites[0]].reshape(3, 3)[:, 2]
    assert math.degrees(math.acos(tip_axis[2])) == pytest.approx(4.0, abs=1e-6)
    head_axis = twin.data.site_xmat[twin.magnet_sites[0]].reshape(3, 3)[:, 2]
    assert math.degrees(math.acos(head_axis[0])) == pytest.approx(3.0, abs=1e-6)
    untilted = twin.data.site_xmat[twin.tip_sites[1]].reshape(3, 3)[:, 2]
    np.testing.assert_allclose(untilted, [0.0, 0.0, 1.0], atol=1e-12)


def test_channel_widths_change_only_the_printed_phantom(tree_phantom):
    n = len(tree_phantom.spec.vessels)
    printed = PlantParams(width_offset_mm=(0.1,) * n).phantom(tree_phantom)
    for a, b in zip(tree_phantom.spec.vessels, printed.spec.vessels):
        assert b.width_start_mm == pytest.approx(a.width_start_mm + 0.1)
        assert b.polyline(printed.spec.nodes) == a.polyline(tree_phantom.spec.nodes)
    with pytest.raises(ValueError, match="vessels"):
        PlantParams(width_offset_mm=(0.1,)).phantom(tree_phantom)


def test_camera_calibration_error_is_a_similarity_about_the_centre():
    centre = np.array([2.0, 1.0])
    assert CameraCalibrationError().apply([3.0, 4.0, 0.5], centre) == pytest.approx([3.0, 4.0, 0.5])
    err = CameraCalibrationError(scale_error=0.01, rotation_deg=30.0, offset_mm=(0.1, 0.0))
    x, y, yaw = err.apply([3.0, 1.0, 0.0], centre)  # 1 mm right of the centre
    c, s = math.cos(math.pi / 6), math.sin(math.pi / 6)
    assert (x, y) == pytest.approx((2.0 + 1.01 * c + 0.1, 1.0 + 1.01 * s))
    assert yaw == pytest.approx(math.pi / 6)


def test_env_draws_a_plant_per_reset_from_its_seed():
    env = NavigateEnv(task="A", plant="randomized")
    env.reset(seed=4)
    first = env.plant
    env.reset(seed=4)
    assert env.plant == first
    env.reset(seed=5)
    assert env.plant != first
    assert env.twin.config.tip_magnet.remanence_T == env.plant.tip_remanence_T
    assert env.nominal_config == TwinConfig()  # what planners see stays nominal
    nominal = NavigateEnv(task="A")
    nominal.reset(seed=4)
    assert nominal.plant is NOMINAL
    with pytest.raises(ValueError, match="plant must be"):
        NavigateEnv(task="A", plant="realistic")


def test_each_printed_phantom_is_built_once_per_process(tree_phantom):
    """The conditions of one participant and task share a plant: its printed phantom is built once
    (the same object again), other offsets give another phantom, and only the newest are kept."""
    from bicast_sim.physics.plant import PRINTED_PHANTOMS_KEPT

    n = len(tree_phantom.spec.vessels)
    first = PlantParams(width_offset_mm=(0.05,) * n).phantom(tree_phantom)
    assert PlantParams(width_offset_mm=(0.05,) * n).phantom(tree_phantom) is first
    other = PlantParams(width_offset_mm=(-0.05,) * n).phantom(tree_phantom)
    assert other is not first
    assert other.spec.vessels[0].width_start_mm == pytest.approx(
        tree_phantom.spec.vessels[0].width_start_mm - 0.05
    )
    for k in range(PRINTED_PHANTOMS_KEPT):
        PlantParams(width_offset_mm=(0.1 + 0.001 * k,) * n).phantom(tree_phantom)
    again = PlantParams(width_offset_mm=(0.05,) * n).phantom(tree_phantom)
    assert again is not first  # dropped as the oldest, built anew
    assert again.spec == first.spec
