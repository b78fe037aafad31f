"""The body is the paper's (section 2.1): sizes and the 12 DOF with their ranges."""

import math
import xml.etree.ElementTree as ET

import pytest

from grounding.sim.body import PAPER_BODY
from grounding.sim.urdf import UrdfOptions, robot_urdf


def _tree(**kw):
    return ET.fromstring(robot_urdf(options=UrdfOptions(**kw)))


def test_twelve_degrees_of_freedom_with_the_papers_ranges():
    joints = {j.get("name"): j for j in _tree().iter("joint") if j.get("type") != "fixed"}
    assert len(joints) == 12
    span = {}
    for name, j in joints.items():
        lim = j.find("limit")
        if j.get("type") == "continuous":
            span[name] = None
        else:
            span[name] = math.degrees(float(lim.get("upper")) - float(lim.get("lower")))
    assert [n for n, s in span.items() if s is None] == [
        "wheel_front_left", "wheel_back_left", "wheel_front_right", "wheel_back_right"]
    for side in ("left", "right"):
        assert span[f"torso_shoulder_{side}"] == pytest.approx(180)
        assert span[f"shoulder_upper_arm_{side}"] == pytest.approx(90)
        assert span[f"upper_arm_forearm_{side}"] == pytest.approx(90)
    assert span["torso_neck"] == pytest.approx(90)
    assert span["neck_head"] == pytest.approx(180)


def _box(tree, link):
    node = tree.find(f"./link[@name='{link}']/visual/geometry/box")
    return sorted(float(v) for v in node.get("size").split())


def test_segment_sizes_are_the_papers():
    t = _tree()
    b = PAPER_BODY
    assert _box(t, "base") == sorted([0.75, 0.75, 0.25])
    assert _box(t, "torso") == sorted([0.25, 0.25, 0.75])
    assert _box(t, "neck") == [0.25, 0.25, 0.25]
    assert _box(t, "head") == sorted([0.35, 0.5, 0.25])
    for side in ("left", "right"):
        assert _box(t, f"shoulder_{side}") == [0.25, 0.25, 0.25]
        assert _box(t, f"upper_arm_{side}") == [0.25, 0.25, 0.75]
        assert _box(t, f"forearm_{side}") == [0.25, 0.25, 0.75]
    cyl = t.find("./link[@name='wheel_front_left_link']/visual/geometry/cylinder")
    assert float(cyl.get("radius")) == b.wheel_radius == 0.25
    assert float(cyl.get("length")) == b.wheel_width == 0.2


@pytest.mark.parametrize("shape", ["sphere", "cylinder"])
def test_wheel_collision_option(shape):
    node = _tree(wheel_collision=shape).find(
        "./link[@name='wheel_back_right_link']/collision/geometry")
    assert node[0].tag == shape


def test_urdf_command_prints_the_urdf(cli):
    r = cli("urdf")
    assert r.returncode == 0
    assert ET.fromstring(r.stdout).get("name") == "grounding_robot"
