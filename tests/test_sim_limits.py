"""A joint pushed into the end of its range stops there (sim/motor.py), even with two joints of
one arm at their stops at once, which a 4-iteration solver would otherwise let give by 0.2 rad."""

import pybullet as p

from grounding.sim.body import OUTPUT_NAMES
from grounding.sim.world import World

JOINTS = ("shoulder_upper_arm_right", "upper_arm_forearm_right")


def test_two_joints_at_their_stops_stay_within_their_range():
    with World() as w:
        rid = w.robots[1]
        limits = {j: p.getJointInfo(rid, w.joint_index[j], physicsClientId=w.client)[8:10]
                  for j in JOINTS}
        for upper, forearm in ((1.0, -1.0), (-1.0, 1.0), (0.6, -0.6)):
            command = [0.0] * 8
            command[OUTPUT_NAMES.index("right_shoulder_upper_arm")] = upper
            command[OUTPUT_NAMES.index("right_upper_arm_forearm")] = forearm
            command[OUTPUT_NAMES.index("left_torso_shoulder")] = 1.0
            w.reset()
            worst = {j: 0.0 for j in JOINTS}
            for _ in range(100):
                w.angles_list(1)
                w.command(1, command)
                w.step()
                q = w.all_angles(1)
                for j, (lo, hi) in limits.items():
                    worst[j] = max(worst[j], lo - q[j], q[j] - hi)
            past = {j: max(lo - q[j], q[j] - hi) for j, (lo, hi) in limits.items()}
            assert all(v < 0.01 for v in past.values()), (upper, forearm, past)  # at rest
            assert all(v < 0.06 for v in worst.values()), (upper, forearm, worst)  # arriving
