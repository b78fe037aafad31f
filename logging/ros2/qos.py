"""The ``offered_qos_profiles`` each channel of the export carries, as rosbag2 writes them.

``ros2 bag play`` republishes each topic with the QoS its recording's publisher offered, read
from this channel metadata; without it a topic plays as volatile, and a subscriber that starts
after the first message never gets a ``robot_description`` or a ``/tf_static`` that is sent
once.  So those two are offered as ROS latches them (robot_state_publisher's profile:
keep last 1, reliable, transient local), and every other topic as a default publisher (keep
last 10, reliable, volatile).

The text is rosbag2's YAML (rosbag2_storage's ``serialize_rclcpp_qos_vector``, the form
Humble's MCAP storage writes and later distributions still read): a list of profiles, the
policies as rmw's enum numbers, the durations infinite.
"""

from __future__ import annotations

# rmw's numbers: history 1 keep last; reliability 1 reliable; durability 1 transient local,
# 2 volatile; liveliness 1 automatic
_INFINITE = "    sec: 9223372036\n    nsec: 854775807\n"


def profile(depth: int, transient_local: bool) -> str:
    """One publisher's profile, as the ``offered_qos_profiles`` string of its channel."""
    return ("- history: 1\n"
            f"  depth: {depth}\n"
            "  reliability: 1\n"
            f"  durability: {1 if transient_local else 2}\n"
            f"  deadline:\n{_INFINITE}"
            f"  lifespan:\n{_INFINITE}"
            "  liveliness: 1\n"
            f"  liveliness_lease_duration:\n{_INFINITE}"
            "  avoid_ros_namespace_conventions: false")


LATCHED = profile(1, transient_local=True)  # /tf_static, robot_description
STREAMED = profile(10, transient_local=False)  # everything sent at every step


def channel_metadata(latched: bool) -> dict[str, str]:
    return {"offered_qos_profiles": LATCHED if latched else STREAMED}
