"""ROS_IP / ROS_HOSTNAME handling before rospy starts (no ROS needed)."""

from __future__ import annotations

import pytest

from artprof_bridge.ros.network import RosNetworkError, configure_ros_network, master_address


def test_a_loopback_master_makes_the_node_advertise_loopback() -> None:
    env = {"ROS_MASTER_URI": "http://127.0.0.1:11311"}
    assert configure_ros_network(env) == "127.0.0.1"
    assert env["ROS_IP"] == "127.0.0.1"
    env = {"ROS_MASTER_URI": "http://localhost:11311"}
    assert configure_ros_network(env) in ("127.0.0.1", "::1")


def test_no_master_uri_means_rospys_default() -> None:
    env: dict[str, str] = {}
    configure_ros_network(env)
    assert env["ROS_MASTER_URI"] == "http://localhost:11311"


def test_ros_ip_is_kept_when_it_is_an_address_and_refused_otherwise() -> None:
    env = {"ROS_MASTER_URI": "http://127.0.0.1:11311", "ROS_IP": "10.1.2.3"}
    assert configure_ros_network(env) == "10.1.2.3"
    with pytest.raises(RosNetworkError, match="ROS_IP must be an IP address"):
        configure_ros_network({"ROS_MASTER_URI": "http://127.0.0.1:1", "ROS_IP": "robot-1"})


def test_an_unresolvable_ros_hostname_is_refused() -> None:
    env = {"ROS_MASTER_URI": "http://127.0.0.1:11311", "ROS_HOSTNAME": "nope.invalid"}
    with pytest.raises(RosNetworkError, match=r"does not resolve.*set ROS_IP"):
        configure_ros_network(env)
    assert "ROS_IP" not in env
    ok = {"ROS_MASTER_URI": "http://127.0.0.1:11311", "ROS_HOSTNAME": "localhost"}
    assert configure_ros_network(ok) == "localhost"


def test_bad_master_uris_are_refused() -> None:
    for uri in ("127.0.0.1:11311", "https://master:11311", "http://:11311", "http://m:port"):
        with pytest.raises(RosNetworkError, match="ROS_MASTER_URI"):
            master_address(uri)
    with pytest.raises(RosNetworkError, match="does not resolve"):
        configure_ros_network({"ROS_MASTER_URI": "http://no-such-master.invalid:11311"})
