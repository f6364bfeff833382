"""The simulated robot without ROS: standing, servo law, sensors, flaws, command validation."""

import mujoco
import numpy as np
import pytest

from sim_bridge.errors import CommandRejected, SimulatorConfigurationError, SimulatorError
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
    sim = _sim(robot, gains, command_tolerance=0.25)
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
    }
    for reason, call in cases.items():
        with pytest.raises(CommandRejected, match=reason):
            call()
        np.testing.assert_array_equal(sim.command_position, good)
    assert sim.guard.rejected == {"no_names": 0, "unknown_name": 1, "repeated_name": 1,
                                  "length": 2, "non_finite": 2, "far_from_measured": 0}
    # a partial command by name changes only the joints it names
    idx = sim.joint_map(["R_ELBOW_P"])
    sim.set_command(np.array([good[28] - 0.04]), index=idx)
    assert sim.command_position[28] == pytest.approx(good[28] - 0.04)
    np.testing.assert_array_equal(np.delete(sim.command_position, 28), np.delete(good, 28))


def test_inconsistent_rates_are_refused(robot, gains):
    with pytest.raises(SimulatorConfigurationError, match="control_rate"):
        _sim(robot, gains, control_rate=300.0)


def _fallen(sim, z0):
    gt = sim.ground_truth()
    return z0 - gt.base_position[2] > 0.05 or _tilt(gt.base_orientation_xyzw) > np.radians(10)


def test_a_jumping_reference_is_rate_limited_from_the_applied_target_not_frozen(robot, gains):
    sim = _sim(robot, gains, command_tolerance=0.25)
    j = robot.joint_index("R_ELBOW_P")
    rate = robot.limits.v_max[j] * sim.control_period
    target = sim.q_initial.copy()
    clamped = []
    for k in range(200):  # 1 s: the reference jumps 0.15 rad, then drifts on at 0.2 rad/s
        target[j] = sim.q_initial[j] + 0.15 + 0.001 * k
        before = sim.command_position[j]
        out = sim.set_command(target)
        clamped.append(out.clamped)
        assert abs(sim.command_position[j] - before) <= rate * (1 + 1e-6)
        sim.advance()
    error = target[j] - sim.ground_truth().position[j]
    print(f"{sum(map(bool, clamped))} commands rate-limited; final tracking error {error:.4f} rad")
    assert clamped[0] == ("rate_limit",) and sim.guard.total_rejected() == 0
    assert abs(error) < 0.02  # the joint caught up with the reference: not frozen
    assert sim.guard.clamped["rate_limit"] == sum(map(bool, clamped)) == 3  # 0.15 at 0.047


def test_commands_far_from_the_joints_are_rejected_the_joint_held_then_followed(robot, gains):
    sim = _sim(robot, gains, command_tolerance=0.25)
    z0 = sim.ground_truth().base_position[2]
    for _ in range(20):  # another publisher: every joint 1000 rad away, 20 periods in a row
        with pytest.raises(CommandRejected, match="from its measured position"):
            sim.set_command(sim.joint_positions() + 1000.0)
        sim.advance()
        assert not _fallen(sim, z0)
    np.testing.assert_array_equal(sim.command_position, sim.q_initial)  # held
    assert sim.guard.rejected["far_from_measured"] == 20
    j = robot.joint_index("R_ELBOW_P")
    target = sim.q_initial.copy()
    target[j] += 0.1  # within the tolerance: followed
    for _ in range(40):
        sim.set_command(target)
        sim.advance()
    assert abs(sim.ground_truth().position[j] - target[j]) < 0.01


@pytest.mark.parametrize("joints", ["all", "legs"])
def test_one_command_at_1000_rad_s_does_not_knock_the_robot_over(robot, gains, joints):
    sim = _sim(robot, gains)
    z0 = sim.ground_truth().base_position[2]
    qd = np.full(robot.n_joints, 1000.0)
    if joints == "legs":
        qd[12:] = 0.0
    out = sim.set_command(sim.q_initial, qd)  # one message, then nothing: the sim holds it
    worst = 0.0
    for _ in range(400):  # 2 s
        sim.advance()
        gt = sim.ground_truth()
        worst = max(worst, _tilt(gt.base_orientation_xyzw))
        assert not _fallen(sim, z0)
    print(f"max tilt {np.degrees(worst):.2f} deg")
    assert "velocity_limit" in out.clamped
    np.testing.assert_array_equal(np.abs(sim.command_velocity[qd > 0]),
                                  robot.limits.v_max[qd > 0])


def test_a_joint_without_a_new_command_is_held_without_velocity(robot, gains):
    sim = _sim(robot, gains)
    kv_over_kp = gains[1] / gains[0]
    q_star, qd_star = sim.q_initial.copy(), np.full(robot.n_joints, 0.2)
    sim.set_command(q_star, qd_star)
    sim.advance()  # the period the command was for: feed-forward applied
    np.testing.assert_allclose(sim.data.ctrl[sim.mj.actuator_ids], q_star + kv_over_kp * 0.2)
    sim.advance()  # no new command: held at q*, qd* = 0
    np.testing.assert_array_equal(sim.data.ctrl[sim.mj.actuator_ids], q_star)
    idx = sim.joint_map(["L_ELBOW_P"])  # a partial command renews only the joint it names
    sim.set_command(q_star[idx], np.array([0.3]), idx)
    sim.advance()
    ctrl = sim.data.ctrl[sim.mj.actuator_ids]
    assert ctrl[idx[0]] == pytest.approx(q_star[idx[0]] + kv_over_kp[idx[0]] * 0.3)
    np.testing.assert_array_equal(np.delete(ctrl, idx), np.delete(q_star, idx))


def test_physics_steps_one_by_one_equal_a_whole_period(robot, gains):
    a, b = _sim(robot, gains), _sim(robot, gains)
    q = a.q_initial.copy()
    q[robot.joint_index("L_SHOULDER_P")] -= 0.05
    qd = np.full(robot.n_joints, 0.1)
    for _ in range(3):
        a.set_command(q, qd)
        a.advance()
        b.set_command(q, qd)
        done = [b.substep(b.command_position, b.command_velocity) for _ in range(b.physics_steps)]
        assert done == [False] * (b.physics_steps - 1) + [True]
    assert a.time_ns == b.time_ns and a.step_count == b.step_count == 3
    np.testing.assert_array_equal(a.data.qpos, b.data.qpos)
    np.testing.assert_array_equal(a.data.qvel, b.data.qvel)
    b.substep(q, qd)
    with pytest.raises(SimulatorError, match="middle of a period"):
        b.advance()
    delayed = _sim(robot, gains, actuation_delay=1)
    with pytest.raises(SimulatorError, match="actuation delay"):
        delayed.substep(q, qd)


def test_an_imu_on_a_moving_link_reads_that_link_at_the_current_state(gains):
    """IMU on the chest (past the waist joints), the waist swinging: orientation and gyro are
    the chest's at the current state (MuJoCo's sensors after a forward pass, and Pinocchio's
    kinematics of the true state), not the base's."""
    import pinocchio as pin

    from controller_pkg.robot_model import RobotModel

    robot = RobotModel.from_parameters(imu_frame="WAIST_R_S")
    sim = _sim(robot, gains)
    q_star = sim.read_joints().position.copy()
    q_star[robot.joint_index("WAIST_Y")] += 0.05
    q_star[robot.joint_index("WAIST_P")] += 0.05
    sim.set_command(q_star)
    for _ in range(4):
        sim.advance()
    imu = sim.read_imu()
    gt = sim.ground_truth()
    mujoco.mj_forward(sim.model, sim.data)
    q_adr, g_adr, _ = sim.mj.imu_sensor_adr
    wxyz = sim.data.sensordata[q_adr:q_adr + 4]
    np.testing.assert_allclose(imu.orientation_xyzw, wxyz[[1, 2, 3, 0]], atol=1e-12)
    np.testing.assert_allclose(imu.angular_velocity, sim.data.sensordata[g_adr:g_adr + 3],
                               atol=1e-12)
    # Pinocchio, from the ground truth's base and joints
    model, data = robot.model, robot.model.createData()
    q = np.concatenate([gt.base_position, gt.base_orientation_xyzw, gt.position])
    v = np.concatenate([gt.base_linear_velocity, gt.base_angular_velocity, gt.velocity])
    pin.forwardKinematics(model, data, q, v)
    R = pin.updateFramePlacement(model, data, robot.imu_frame_id).rotation
    w = pin.getFrameVelocity(model, data, robot.imu_frame_id, pin.ReferenceFrame.LOCAL).angular
    np.testing.assert_allclose(np.abs(pin.Quaternion(R).coeffs() @ imu.orientation_xyzw), 1.0,
                               atol=1e-9)
    np.testing.assert_allclose(imu.angular_velocity, w, atol=1e-6)
    assert np.linalg.norm(w - gt.base_angular_velocity) > 0.05  # the waist does move it
