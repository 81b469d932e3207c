"""The pure parts of `swarmgail sim`, `teleop` and `beacon`: parameter files, messages, ros2 command lines."""
import json
import subprocess

import pytest
import yaml
from rclpy.parameter import parameter_dict_from_yaml_file

from swarmgail import cli
from swarmgail.node_params import ConfigError, node_parameters, read_params_file, write_params_file
from swarmgail.ros2_cli import ros2_pub_line
from swarmgail.ros_env import DEFAULT_DOMAIN_ID, LOCALHOST_PROFILE, apply_ros_defaults, localhost_profile_path

DESIGN_LINE = ("ros2 topic pub --once /swarm/command std_msgs/msg/String "
               "\"{data: '{\\\"behavior\\\": \\\"come\\\", \\\"robots\\\": [0, 2], \\\"target\\\": [1.0, -0.5]}'}\"")
"""DESIGN.md's example, verbatim."""


def published_data(line: str) -> str:
    """What `ros2 topic pub` would put in the String's data: the words bash passes it, then the YAML message."""
    done = subprocess.run(["bash", "-c", "ros2() { printf '%s\\0' \"$@\"; }; " + line],
                          capture_output=True, text=True, check=True)
    words = done.stdout.split("\0")[:-1]
    assert words[:4] == ["topic", "pub", "--once", words[3]] and words[4] == "std_msgs/msg/String"
    return yaml.safe_load(words[5])["data"]


def test_the_ros2_line_of_the_design_example_is_the_design_line():
    example = '{"behavior": "come", "robots": [0, 2], "target": [1.0, -0.5]}'
    assert ros2_pub_line("/swarm/command", example) == DESIGN_LINE


@pytest.mark.parametrize("tag", ["plain", "it's", 'say "hi"', "$HOME `ls` \\n"])
def test_ros2_lines_survive_shell_and_yaml_quoting(tag):
    text = json.dumps({"behavior": "stop", "robots": "all", "id": tag})
    assert published_data(ros2_pub_line("/swarm/command", text)) == text


def test_teleop_and_beacon_dry_runs_print_the_message_and_the_ros2_line(capsys):
    assert cli.main(["teleop", "come", "--robots", "0,2", "--target", "1.0,-0.5", "--max-speed", "0.2",
                     "--id", "t1", "--dry-run"]) == 0
    message, line = capsys.readouterr().out.splitlines()
    assert json.loads(message) == {"behavior": "come", "robots": [0, 2], "target": [1.0, -0.5], "max_speed": 0.2,
                                   "id": "t1"}
    assert published_data(line) == message
    assert cli.main(["beacon", "set", "--beacon=-1.3,0,0.5,come,1.3,0", "--beacon", "1,1,0.3,stop", "--id", "s1",
                     "--dry-run"]) == 0
    message, line = capsys.readouterr().out.splitlines()
    assert json.loads(message) == {"id": "s1", "beacons": [
        {"id": "b0", "center": [-1.3, 0.0], "radius": 0.5, "behavior": "come", "target": [1.3, 0.0]},
        {"id": "b1", "center": [1.0, 1.0], "radius": 0.3, "behavior": "stop"}]}
    assert cli.main(["beacon", "clear", "--dry-run"]) == 0
    cleared = json.loads(capsys.readouterr().out.splitlines()[0])
    assert cleared["beacons"] == [] and cleared["id"].startswith("beacon-")


def test_negative_coordinates_need_no_equals_sign(capsys):
    assert cli.main(["teleop", "come", "--target", "-1.2,0.5", "--id", "n", "--dry-run"]) == 0
    assert json.loads(capsys.readouterr().out.splitlines()[0])["target"] == [-1.2, 0.5]
    assert cli.main(["beacon", "set", "--beacon", "-1.3,0,0.5,come,-1,.5", "--dry-run"]) == 0
    beacon = json.loads(capsys.readouterr().out.splitlines()[0])["beacons"][0]
    assert beacon["center"] == [-1.3, 0.0] and beacon["target"] == [-1.0, 0.5]
    assert cli.attach_negative_values(["--dry-run", "--", "-1"]) == ["--dry-run", "--", "-1"]


def test_teleop_refuses_an_invalid_command_before_sending(capsys):
    assert cli.main(["teleop", "leave", "--robots", "all"]) == 1
    assert "target: missing" in capsys.readouterr().err
    assert cli.main(["teleop", "come", "--target", "9,0", "--dry-run"]) == 1
    assert "lies outside the arena" in capsys.readouterr().err


def test_parameters_merge_node_files_mission_file_and_overrides(tmp_path):
    config, missions = tmp_path / "config", tmp_path / "missions"
    config.mkdir()
    missions.mkdir()
    (config / "swarm_sim.yaml").write_text("swarm_sim:\n  ros__parameters:\n    physics_dt: 0.1\n    seed: 1\n")
    (missions / "foraging.yaml").write_text("swarm_sim:\n  ros__parameters:\n    seed: 2\n    cmd_timeout: 0.7\n")
    params = node_parameters(["swarm_sim", "feature_aggregator"], mission="foraging", config_dir=config,
                             mission_dir=missions, overrides={"swarm_sim": {"robots": 5}})
    assert params == {"swarm_sim": {"physics_dt": 0.1, "seed": 2, "cmd_timeout": 0.7, "robots": 5},
                      "feature_aggregator": {}}
    path = write_params_file(params, tmp_path / "params.yaml")
    assert read_params_file(path) == {"swarm_sim": params["swarm_sim"]}  # no empty section for rcl to refuse
    parsed = parameter_dict_from_yaml_file(str(path), target_nodes=["swarm_sim"])  # as rclpy reads --params-file
    assert {name: p.value.integer_value or p.value.double_value for name, p in parsed.items()} == params["swarm_sim"]


def test_malformed_parameter_files_name_the_file(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("swarm_sim:\n  parameters: {}\n")
    with pytest.raises(ConfigError, match="bad.yaml: swarm_sim: must hold exactly one mapping"):
        read_params_file(bad)
    bad.write_text("swarm_sim: [1, 2\n")
    with pytest.raises(ConfigError, match="bad.yaml: not valid YAML"):
        read_params_file(bad)
    (tmp_path / "m.yaml").write_text("nobody:\n  ros__parameters: {}\n")
    with pytest.raises(ConfigError, match="unknown node 'nobody'"):
        node_parameters(["swarm_sim"], mission="m", config_dir=tmp_path, mission_dir=tmp_path)


def test_the_shipped_parameter_files_are_valid():
    from swarm_interface.workspace import CONFIG_DIR
    for node in ("swarm_sim", "swarm_behaviors", "feature_aggregator"):
        assert node in read_params_file(CONFIG_DIR / f"{node}.yaml")


def test_ros_defaults_keep_the_users_settings():
    env = apply_ros_defaults({})
    assert env == {"ROS_DOMAIN_ID": DEFAULT_DOMAIN_ID, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
                   "FASTDDS_DEFAULT_PROFILES_FILE": str(localhost_profile_path())}
    assert localhost_profile_path().read_text() == LOCALHOST_PROFILE
    mine = {"ROS_DOMAIN_ID": "7", "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}
    assert apply_ros_defaults(dict(mine)) == mine
    mine = {"ROS_DOMAIN_ID": "7", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
            "FASTDDS_DEFAULT_PROFILES_FILE": "/p.xml"}
    assert apply_ros_defaults(dict(mine)) == mine


def test_a_clock_ahead_of_what_our_simulator_can_have_reached_is_foreign():
    from swarmgail.sim_status import DOMAIN_CHECK, foreign_clock
    assert foreign_clock(30.0, elapsed=2.0, rate_factor=3.0)
    assert not foreign_clock(8.7, elapsed=3.0, rate_factor=3.0)
    assert foreign_clock(1e6, elapsed=DOMAIN_CHECK - 1, rate_factor=0.0)
    assert not foreign_clock(1e6, elapsed=DOMAIN_CHECK + 1, rate_factor=0.0)


def test_user_recordings_under_bags_are_ignored_by_git_and_the_shipped_ones_are_not():
    import shutil
    import subprocess

    from swarm_interface.workspace import REPO_ROOT

    if shutil.which("git") is None or not (REPO_ROOT / ".git").exists():
        pytest.skip("not a git checkout")

    def ignored(path: str) -> bool:
        return subprocess.run(["git", "check-ignore", "-q", "--no-index", path], cwd=REPO_ROOT).returncode == 0
    for path in ("bags/my_run/metadata.yaml", "bags/my_run/my_run_0.mcap", "bags/foraging/take2/take2_0.mcap",
                 "bags/notes.txt"):
        assert ignored(path), path
    for path in ("bags/README.md", "bags/foraging/demo/demo_0.mcap", "bags/dispersion/demo/metadata.yaml"):
        assert not ignored(path), path
