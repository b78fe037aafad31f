"""The standard ROS 2 messages of the export, in CDR, packed a block of steps at a time by numpy.

A ``tf2_msgs/msg/TFMessage`` of the same frames, or a ``sensor_msgs/msg/JointState`` of the
same joints, has the same bytes at every step except its numbers: the strings (frame and joint
names) and the sequence lengths never change, so every number sits at a fixed offset.  A
``Template`` is one message's bytes with those offsets: a block of N messages is the template
repeated N times with each number column written by one numpy assignment, as
``logging/cdr.py`` does for /step.  mcap-ros2-support's generic encoder would build a dict per
message instead (and there are four messages a step).

Layout (XCDR1 little endian, as ROS 2 writes it): the 4-byte header ``00 01 00 00``, then each
primitive aligned to its size counted from the byte after the header; a string is a uint32
length counting its NUL, the bytes and the NUL; a sequence is a uint32 count and its elements.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from grounding.logging.cdr import ENCAPSULATION, HEADER_SIZE

SEPARATOR = "=" * 80 + "\n"

STRING_NAME = "std_msgs/msg/String"
STRING_DEFINITION = "string data\n"

_TIME = "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
_HEADER = "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"

TF_NAME = "tf2_msgs/msg/TFMessage"
# The concatenated definition that ``ros2 bag record`` stores (dependencies after the type).
TF_DEFINITION = SEPARATOR.join([
    "geometry_msgs/TransformStamped[] transforms\n",
    "MSG: geometry_msgs/TransformStamped\nstd_msgs/Header header\nstring child_frame_id\n"
    "Transform transform\n",
    _HEADER,
    _TIME,
    "MSG: geometry_msgs/Transform\nVector3 translation\nQuaternion rotation\n",
    "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n",
    "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
])

JOINT_STATE_NAME = "sensor_msgs/msg/JointState"
JOINT_STATE_DEFINITION = SEPARATOR.join([
    "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n"
    "float64[] effort\n",
    _HEADER,
    _TIME,
])


class Template:
    """One message's CDR bytes, built field by field: constants written now, number slots
    (a key, a little-endian dtype, a count) left for ``pack`` to fill per message."""

    def __init__(self) -> None:
        self._bytes = bytearray(ENCAPSULATION)
        self._slots: list[tuple[str, np.dtype, int, int]] = []  # key, dtype, count, offset

    def _align(self, size: int) -> None:
        body = len(self._bytes) - HEADER_SIZE
        self._bytes += bytes(-body % size)

    def u32(self, value: int) -> Template:
        self._align(4)
        self._bytes += int(value).to_bytes(4, "little")
        return self

    def string(self, text: str) -> Template:
        data = text.encode("utf-8") + b"\x00"
        self.u32(len(data))
        self._bytes += data
        return self

    def slot(self, key: str, dtype: str, count: int = 1) -> Template:
        """Room for ``count`` numbers of ``dtype`` ('<i4', '<u4', '<f8'), filled from column
        ``key`` by ``pack``; several slots may share a key (every header's stamp)."""
        dt = np.dtype(dtype)
        self._align(dt.itemsize)
        self._slots.append((key, dt, count, len(self._bytes)))
        self._bytes += bytes(dt.itemsize * count)
        return self

    def stamp(self) -> Template:
        """A ``builtin_interfaces/Time``: columns ``sec`` and ``nanosec``."""
        return self.slot("sec", "<i4").slot("nanosec", "<u4")

    @property
    def size(self) -> int:
        return len(self._bytes)

    def pack(self, n: int, columns: Mapping[str, np.ndarray]) -> np.ndarray:
        """``(n, size)`` uint8: n messages, each slot filled from its column's rows."""
        names = [f"{key}#{i}" for i, (key, *_rest) in enumerate(self._slots)]
        dtype = np.dtype({
            "names": names,
            "formats": [dt if count == 1 else (dt, (count,)) for _, dt, count, _ in self._slots],
            "offsets": [offset for *_rest, offset in self._slots],
            "itemsize": self.size,
        })
        out = np.empty(n, dtype)
        raw = out.view(np.uint8).reshape(n, self.size)
        raw[:] = np.frombuffer(bytes(self._bytes), np.uint8)
        for name, (key, *_rest) in zip(names, self._slots, strict=True):
            out[name] = columns[key]
        return raw


def stamps(log_time_ns: np.ndarray) -> dict[str, np.ndarray]:
    """The ``sec`` / ``nanosec`` columns of a header stamp for log times in ns."""
    t = np.asarray(log_time_ns, np.int64)
    return {"sec": t // 1_000_000_000, "nanosec": t % 1_000_000_000}


def tf_message(frames: Sequence[tuple[str, str]]) -> Template:
    """A TFMessage of one transform per (parent, child) frame pair, the pose of pair k in
    column ``pose<k>`` (x y z qx qy qz qw: translation and rotation are 7 float64s in a row)."""
    t = Template().u32(len(frames))
    for k, (parent, child) in enumerate(frames):
        t.stamp().string(parent).string(child).slot(f"pose{k}", "<f8", 7)
    return t


def joint_state(names: Sequence[str]) -> Template:
    """A JointState of the joints ``names`` (frame_id empty), positions in column ``position``;
    no velocities or efforts (empty sequences: the log has none)."""
    t = Template().stamp().string("").u32(len(names))
    for name in names:
        t.string(name)
    t.u32(len(names)).slot("position", "<f8", len(names))
    return t.u32(0).u32(0)

