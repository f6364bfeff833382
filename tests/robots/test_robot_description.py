"""Any URDF humanoid: package:// paths, the 1-dof joint rule, JVRC-1 defaults unchanged, G1."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from controller_pkg.errors import ModelLoadError
from controller_pkg.package_paths import resolve_package_uri
from controller_pkg.robot_model import JVRC1_HALF_SITTING, RobotModel
from sim_bridge.mujoco_model import ModelOptions, build_mujoco_model

G1_URI = "package://example-robot-data/robots/g1_description/urdf/g1_29dof_rev_1_0.urdf"

URDF = """<robot name="r">
  <link name="base"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0"
    ixz="0" iyz="0"/></inertial></link>
  <link name="arm"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0"
    ixz="0" iyz="0"/></inertial></link>
  <link name="wheel"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0"
    ixz="0" iyz="0"/></inertial></link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
  <joint name="hub" type="{kind}"><parent link="arm"/><child link="wheel"/>
    <axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
</robot>
"""


def _urdf(tmp_path, kind):
    path = tmp_path / f"{kind}.urdf"
    path.write_text(URDF.replace("{kind}", kind))
    return str(path)


def test_package_uri_resolves_to_the_installed_wheel_and_names_the_folders_it_searched():
    path = resolve_package_uri(G1_URI)
    assert path.endswith("g1_description/urdf/g1_29dof_rev_1_0.urdf")
    assert resolve_package_uri("/plain/path.urdf") == "/plain/path.urdf"
    with pytest.raises(ModelLoadError, match="cmeel.prefix/share") as err:
        resolve_package_uri("package://no_such_robot/robot.urdf")
    assert "package://no_such_robot/robot.urdf" in str(err.value)


@pytest.mark.parametrize("kind", ["continuous", "planar", "floating"])
def test_a_joint_that_is_not_one_dof_is_refused_by_name(tmp_path, kind):
    with pytest.raises(ModelLoadError, match=r"joint 'hub' is a JointModel\w+ \(nq [2-7]"):
        RobotModel(_urdf(tmp_path, kind), imu_frame="base")


def test_a_locked_continuous_joint_and_one_dof_joints_load(tmp_path):
    locked = RobotModel(_urdf(tmp_path, "continuous"), locked_joints=["hub"], imu_frame="base")
    assert locked.joint_names == ("shoulder",)
    prismatic = RobotModel(_urdf(tmp_path, "prismatic"), imu_frame="base")
    assert prismatic.joint_names == ("shoulder", "hub") and prismatic.nv == 8


def test_jvrc1_defaults_are_unchanged_through_the_parameters():
    default = RobotModel.from_parameters()
    reference = RobotModel.jvrc1()
    assert default.joint_names == reference.joint_names and default.n_joints == 32
    np.testing.assert_array_equal(default.q_reference, reference.q_reference)
    assert default.q_reference[7 + default.joint_index("L_KNEE")] == JVRC1_HALF_SITTING["L_KNEE"]
    assert default.imu_frame == "gsensor"


def test_g1_loads_with_29_joints_its_reference_and_the_imu_on_the_pelvis(g1):
    assert g1.n_joints == 29 and g1.nq == 36 and g1.nv == 35
    assert g1.model.frames[g1.imu_frame_id].parentJoint == 1  # on the floating base
    assert g1.q_reference[7 + g1.joint_index("left_knee_joint")] == pytest.approx(0.42)
    assert pin.computeTotalMass(g1.model) == pytest.approx(33.34, abs=0.01)


def test_g1_stance_has_flat_feet_with_the_com_over_the_soles(g1, g1_params):
    data = g1.model.createData()
    q = g1.q_reference
    pin.framesForwardKinematics(g1.model, data, q)
    com = pin.centerOfMass(g1.model, data, q)
    for contact in g1_params.controller["contacts"].values():
        foot = data.oMf[g1.frame_id(contact["frame"])]
        assert np.degrees(np.arccos(foot.rotation[2, 2])) < 0.5  # sole level
        sole = foot.act(np.array(contact["sole_center"]))
        assert abs(com[0] - sole[0]) < contact["sole_half_size"][0]


def test_g1_mujoco_model_agrees_with_pinocchio(g1):
    n = g1.n_joints
    options = ModelOptions(timestep=0.001, kp=np.full(n, 1000.0), kv=np.full(n, 10.0),
                           armature=np.zeros(n),
                           foot_joints=("left_ankle_roll_joint", "right_ankle_roll_joint"))
    mr = build_mujoco_model(g1, options)
    m, d = mr.model, mujoco.MjData(mr.model)
    q = g1.q_reference.copy()
    d.qpos[mr.root_qpos_adr:mr.root_qpos_adr + 7] = [*q[:3], q[6], *q[3:6]]
    d.qpos[mr.qpos_adr] = q[7:]
    mujoco.mj_forward(m, d)
    data = g1.model.createData()
    com = pin.centerOfMass(g1.model, data, q)
    root = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, mr.root_body)
    assert m.body_subtreemass[root] == pytest.approx(pin.computeTotalMass(g1.model), rel=1e-9)
    np.testing.assert_allclose(d.subtree_com[root], com, atol=1e-9)
    assert len(mr.sole_geoms) == 2
