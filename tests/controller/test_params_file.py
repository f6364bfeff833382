"""Params files checked before rcl reads them, and the wording of unknown-key errors."""

import pytest

from controller_pkg.errors import ParamsFileError
from controller_pkg.params_file import (
    check_arguments,
    check_params_file,
    matches_node,
    node_name,
    params_files,
    unknown_key_message,
    unknown_keys,
)


def write(tmp_path, text, name="p.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_the_node_section_is_returned(tmp_path):
    path = write(tmp_path, "qp_controller:\n  ros__parameters:\n    dt: 0.005\n")
    assert check_params_file(path, "qp_controller") == {"dt": 0.005}


@pytest.mark.parametrize("key", ["/**", "/qp_controller", "/robot/qp_controller",
                                 "/**/qp_controller", "qp_*"])
def test_rcl_forms_of_the_node_key_match(key):
    assert matches_node(key, "qp_controller")


def test_a_misspelt_node_key_names_the_keys_found(tmp_path):
    path = write(tmp_path, "qp_controler:\n  ros__parameters:\n    dt: 0.005\n"
                 "sim_bridge:\n  ros__parameters: {}\n")
    with pytest.raises(ParamsFileError) as err:
        check_params_file(path, "qp_controller")
    text = str(err.value)
    assert text.startswith(path) and "'qp_controler'" in text and "'sim_bridge'" in text
    assert "misspelt" in text and "\n" not in text


def test_malformed_yaml_is_one_line_with_the_file_and_line(tmp_path):
    path = write(tmp_path, "qp_controller:\n  ros__parameters:\n    tasks: {a: [1, 2}\n"
                 "    dt: 0.005\n")
    with pytest.raises(ParamsFileError) as err:
        check_params_file(path, "qp_controller")
    assert err.value.line == 3 and str(err.value).startswith(f"{path}:3: malformed YAML")
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(("text", "words"), [
    ("qp_controller:\n  dt: 0.005\n", "exactly 'ros__parameters'"),
    ("- a\n- b\n", "must map node names"),
    ("", "must map node names"),
])
def test_a_file_not_keyed_by_node_is_refused(tmp_path, text, words):
    with pytest.raises(ParamsFileError, match=words):
        check_params_file(write(tmp_path, text), "qp_controller")


def test_a_missing_file_is_named(tmp_path):
    with pytest.raises(ParamsFileError, match="cannot read"):
        check_params_file(str(tmp_path / "none.yaml"), "qp_controller")


def test_command_line_files_and_node_remapping(tmp_path):
    good = write(tmp_path, "ctl:\n  ros__parameters: {dt: 0.005}\n", "good.yaml")
    args = ["prog", "--ros-args", "-r", "__node:=ctl", "--params-file", good, "--", "x"]
    assert params_files(args) == [good] and node_name(args, "qp_controller") == "ctl"
    check_arguments(args, "qp_controller")
    bad = write(tmp_path, "qp_controller:\n  ros__parameters: {dt: 0.005}\n", "bad.yaml")
    with pytest.raises(ParamsFileError, match="no section for node 'ctl'"):
        check_arguments([*args[:-2], "--params-file", bad], "qp_controller")


def test_unknown_keys_and_their_message():
    assert unknown_keys(["tasks.a.kp", "taskz", "use_sim_time", "log_throttle"],
                        ["log_throttle"], ["tasks"]) == ["taskz"]
    assert "did you mean 'tasks'?" in unknown_key_message("taskz", ["tasks", "dt"])
    many = [f"servo.legs.k{i}" for i in range(30)] + ["mode"]
    assert "31 names" in unknown_key_message("servo.legs.kpp", many)  # not 31 spelt out
    few = [f"servo.legs.k{i}" for i in range(3)] + many[3:] + ["servo.arm"]
    assert unknown_key_message("servo.armm", few[-8:]).endswith(", ".join(sorted(few[-8:])))
