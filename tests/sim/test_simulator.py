"""The simulated robot without ROS: standing, servo law, sensors, flaws, command validation."""

import mujoco
import numpy as np
import pytest

from sim_bridge.errors import CommandRejected, SimulatorConfigurationError
from sim_bridge.mujoco_model import AnkleCompliance
from sim_bridge.simulator import SensorNoise, Simulator, SimulatorConfig


def _sim(robot, gains, **kwargs):
    from controller_pkg.robot_model import JVRC1_HALF_SITTING

    kp, kv, arm = gains
    kwargs.setdefault("initial_posture", JVRC1_HALF_SITTING)
    return Simulator(robot, SimulatorConfig(kp=kp, kv=kv, armature=arm, **kwargs))


def _tilt(quat_xyzw):
    """Angle between the body z axis and the world vertical [rad]."""
    x, y, _, _ = quat_xyzw
    return 2 * np.arcsin(min(1.0, np.hypot(x, y)))


@pytest.mark.parametrize("compliance", [None, AnkleCompliance()], ids=["rigid", "compliant"])
def test_stands_10_s_holding_the_initial_posture(robot, gains, compliance):
    sim = _sim(robot, gains, ankle_compliance=compliance)
    start = sim.ground_truth()
    assert sim.time == pytest.approx(1.0)  # settled 1 s before state 0
    heights, tilts = [], []
    for _ in range(round(10.0 / sim.control_period)):
        sim.advance()
        gt = sim.ground_truth()
        heights.append(gt.base_position[2])
        tilts.append(_tilt(gt.base_orientation_xyzw))
    drift = np.abs(np.array(heights) - start.base_position[2]).max()
    print(f"[{'rigid' if compliance is None else 'compliant'}] base height "
          f"{start.base_position[2]:.4f} m, max height drift {drift * 1e3:.3f} mm, "
          f"max tilt {np.max(tilts):.4f} rad, joint error "
          f"{np.abs(gt.position - sim.q_initial).max():.4f} rad")
    assert start.base_position[2] > 0.7  # standing, not fallen or crouched
    assert drift < 0.005
    assert np.max(tilts) < 0.05
    assert sim.step_count == 2000 and sim.time == pytest.approx(11.0)


def test_servo_is_clipped_pd_at_every_physics_step(robot, gains):
    kp, kv, _ = gains
    sim = _sim(robot, gains)
    q_star = sim.q_initial.copy()
    q_star[robot.joint_index("L_ELBOW_P")] -= 0.05
    qd_star = np.zeros(robot.n_joints)
    qd_star[robot.joint_index("R_SHOULDER_P")] = 0.3
    sim.set_command(q_star, qd_star)
    m, d = sim.model, sim.data
    sim._apply(sim.command_position, sim.command_velocity)
    for _ in range(3):
        q, qd = d.qpos[sim.mj.qpos_adr].copy(), d.qvel[sim.mj.dof_adr].copy()
        mujoco.mj_step(m, d)
        expected = np.clip(kp * (q_star - q) + kv * (qd_star - qd), -robot.limits.tau_max,
                           robot.limits.tau_max)
        np.testing.assert_allclose(d.actuator_force[sim.mj.actuator_ids], expected, atol=1e-9)
    # a large error saturates at the URDF effort limit
    q_star[robot.joint_index("L_KNEE")] += 0.09
    sim.set_command(q_star)
    sim.advance()
    assert sim.ground_truth().effort[robot.joint_index("L_KNEE")] == pytest.approx(100.0)


def test_perfect_sensors_report_the_true_state(robot, gains):
    sim = _sim(robot, gains)
    for _ in range(3):
        sim.advance()
    gt = sim.ground_truth()
    joints = sim.read_joints(with_velocity=True)
    np.testing.assert_array_equal(joints.position, gt.position)
    np.testing.assert_array_equal(joints.velocity, gt.velocity)
    assert sim.read_joints().velocity is None  # no free velocity sensing
    imu = sim.read_imu()
    mujoco.mj_forward(sim.model, sim.data)  # MuJoCo's own IMU sensors at the current state
    q_adr, g_adr, a_adr = sim.mj.imu_sensor_adr
    wxyz = sim.data.sensordata[q_adr:q_adr + 4]
    np.testing.assert_allclose(imu.orientation_xyzw, wxyz[[1, 2, 3, 0]], atol=1e-12)
    np.testing.assert_allclose(imu.angular_velocity, sim.data.sensordata[g_adr:g_adr + 3],
                               atol=1e-12)
    # at rest the accelerometer reads +g along the (almost vertical) IMU z axis
    assert imu.linear_acceleration[2] == pytest.approx(9.81, abs=0.05)


def test_noise_and_quantization_statistics(robot, gains):
    res = 2 * np.pi / 2**12
    noise = SensorNoise(encoder_resolution=res, encoder_noise_std=0.0, imu_gyro_std=0.01,
                        imu_accel_std=0.2, imu_orientation_std=0.005)
    sim = _sim(robot, gains, noise=noise, seed=1)
    q = sim.read_joints().position
    np.testing.assert_allclose(q / res, np.round(q / res), atol=1e-9)  # on the encoder grid
    assert np.abs(q - sim.ground_truth().position).max() <= res / 2 + 1e-12
    gyro = np.array([sim.read_imu().angular_velocity for _ in range(2000)])
    accel = np.array([sim.read_imu().linear_acceleration for _ in range(2000)])
    print(f"gyro std {gyro.std(axis=0)}, accel std {accel.std(axis=0)}")
    np.testing.assert_allclose(gyro.std(axis=0), 0.01, rtol=0.1)
    np.testing.assert_allclose(accel.std(axis=0), 0.2, rtol=0.1)
    sim2 = _sim(robot, gains, noise=SensorNoise(encoder_noise_std=1e-3), seed=2)
    err = np.array([sim2.read_joints().position - sim2.ground_truth().position
                    for _ in range(200)])
    assert err.std() == pytest.approx(1e-3, rel=0.05)


def test_actuation_delay_applies_a_command_one_period_later(robot, gains):
    j = robot.joint_index("L_ELBOW_P")
    hold = _sim(robot, gains)
    hold.advance()
    baseline = hold.ground_truth().effort[j]  # gravity torque holding the posture
    traces = {}
    for delay in (0, 1):
        sim = _sim(robot, gains, actuation_delay=delay)
        q_star = sim.q_initial.copy()
        q_star[j] -= 0.05
        sim.set_command(q_star)
        sim.advance()
        first = sim.ground_truth().effort[j] - baseline
        sim.advance()
        traces[delay] = (first, sim.ground_truth().effort[j] - baseline)
    assert traces[0][0] < -5  # pulls in the period that follows the command
    assert abs(traces[1][0]) < 1e-6 and traces[1][1] < -5  # one period later


def test_bad_commands_are_rejected_and_the_last_valid_one_is_held(robot, gains):
    sim = _sim(robot, gains, max_command_step=0.1)
    good = sim.q_initial.copy()
    good[0] += 0.05
    sim.set_command(good)
    cases = {
        "unknown joint name 'NOPE'": lambda: sim.joint_map(["L_HIP_P", "NOPE"]),
        "repeated joint names": lambda: sim.joint_map(["L_HIP_P", "L_HIP_P"]),
        "position has 3 values for 32 joints": lambda: sim.set_command(np.zeros(3)),
        "velocity has 2 values": lambda: sim.set_command(good, np.zeros(2)),
        "non-finite position for joint 'L_HIP_R'": lambda: sim.set_command(
            np.where(np.arange(32) == 1, np.nan, good)),
        "non-finite velocity for joint 'WAIST_Y'": lambda: sim.set_command(
            good, np.where(np.arange(32) == 12, np.inf, 0.0)),
        "joint 'L_KNEE' jumps 0.2 rad": lambda: sim.set_command(good + 0.2 * (np.arange(32) == 3)),
    }
    for reason, call in cases.items():
        with pytest.raises(CommandRejected, match=reason):
            call()
        np.testing.assert_array_equal(sim.command_position, good)
    # a partial command by name changes only the joints it names
    idx = sim.joint_map(["R_ELBOW_P"])
    sim.set_command(np.array([good[28] - 0.05]), index=idx)
    assert sim.command_position[28] == pytest.approx(good[28] - 0.05)
    np.testing.assert_array_equal(np.delete(sim.command_position, 28), np.delete(good, 28))


def test_inconsistent_rates_are_refused(robot, gains):
    with pytest.raises(SimulatorConfigurationError, match="control_rate"):
        _sim(robot, gains, control_rate=300.0)
