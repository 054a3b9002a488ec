"""The log format, in one place: topics, message definitions, units, frames, metadata.

Every log is an MCAP file, chunked and zstd-compressed, with ROS 2 messages (``ros2msg``
schemas, ``cdr`` encoding) so that Foxglove, the Rerun viewer and ROS 2 tools open it unchanged.
Log times are integer ns: simulation time in simulation, the monotonic clock on hardware (the
wall-clock start is in the ``run`` metadata). SI units throughout; body frame as in
:mod:`asterisk_logs.kinematics` (x towards the ladder, z up).

Topics (schema; content):

* ``/joint_states`` (sensor_msgs/msg/JointState): measured q [rad], dq [rad/s], effort [N·m];
  joint names ``leg{i}/j{k}``;
* ``/joint_commands`` (sensor_msgs/msg/JointState): goal positions sent [rad], after the
  backend's clamping; ``/joint_commands/requested``: what the controller asked for;
* ``/controller/state`` (asterisk_msgs/msg/ControllerState): the controller's record of the tick;
* ``/tf`` (tf2_msgs/msg/TFMessage): ``world`` → ``body`` (simulation: truth; hardware:
  identity), ``body`` → ``leg{i}/coxa`` → ``leg{i}/femur`` → ``leg{i}/tibia`` → ``leg{i}/foot``;
* ``/sim/contact_forces`` (asterisk_msgs/msg/ContactForces): simulation only: force of the rungs
  on each hook [N, world frame], the rung each hook touches, the body pose;
* ``/events`` (rcl_interfaces/msg/Log): phase changes, faults, operator notes;
* ``/bus/stats`` (asterisk_msgs/msg/BusStats): hardware only: per servo latency, timeouts,
  corrupt replies, error bits; per cycle the period and the overruns of 17.6 ms.

Metadata records: ``schema`` (``version``: major.minor; readers refuse another major),
``run`` (backend, scenario, software_version, start_wall_time_ns, seed, period_ns, phases),
``robot_geometry`` (every geometry value), ``controller`` (ref, name, params as JSON with units
and sources, overrides). Attachments: ``geometry.toml``; in simulation ``model.mjcf.xml``.
"""

from __future__ import annotations

from asterisk_logs.controllers.state import STATE_LAYOUT, STATE_SIZE
from asterisk_logs.geometry import N_JOINTS, N_LEGS
from asterisk_logs.log.cdr import Field, FixedLayout

__all__ = [
    "BUS_STATS",
    "CONTACT_FORCES",
    "CONTROLLER_STATE",
    "CONTROLLER_STATE_1_0",
    "HARDWARE_TOPICS",
    "JOINT_NAMES",
    "LINK_FRAMES",
    "MSGDEFS",
    "SCHEMA_VERSION",
    "SIM_TOPICS",
    "TOPICS",
    "joint_state_layout",
    "tf_layout",
]

#: Log format version, major.minor: a reader refuses a file of another major version.
SCHEMA_VERSION = "1.1"
#: Joint names in leg-major order, as in /joint_states.
JOINT_NAMES = tuple(f"leg{i}/j{k + 1}" for i in range(N_LEGS) for k in range(N_JOINTS))
#: Link frames of each leg, parent first (the parent of coxa is ``body``).
LINK_FRAMES = ("coxa", "femur", "tibia", "foot")

_SEP = "=" * 80
_TIME = "int32 sec\nuint32 nanosec\n"
_HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"


def _msgdef(main: str, *deps: tuple[str, str]) -> str:
    parts = [main.strip() + "\n"]
    for name, text in deps:
        parts.append(f"{_SEP}\nMSG: {name}\n{text.strip()}\n")
    return "".join(parts)


_CONTROLLER_STATE_DEF = """
# ASTERISK controller record of one control tick (asterisk-logs log schema 1.x).
# Per-leg arrays are leg-major: [leg0 x, leg0 y, leg0 z, leg1 x, ...]. SI units, body frame.
builtin_interfaces/Time stamp
uint64 tick        # controller tick, 0 at reset
uint8 phase        # index into the run metadata's "phases" list
bool held          # the reading was stale: the controller did not step, commands held
float64[18] p      # measured foot positions [m]
float64[18] p_d    # commanded foot positions for the next sample [m]
float64[18] e      # position errors p_d - p of this sample [m]
float64[18] q_cmd  # joint commands [rad]
float64[12] s_d    # supporting directions (x, z) per leg [1]
float64[6] e_norm  # E = sqrt(e_x^2 + e_z^2) [m]
float64[6] s_x     # horizontal support flags [1]
float64[6] s_z     # vertical support flags [1]
float64[6] f_m     # force margins of eq. (5) [m]
float64[4] p_ave   # (x, z) average of the supporting legs: upper rung, lower rung [m]
float64[6] reachable  # 1: the command reached p_d exactly; 0: clamped by the IK
float64 f_x1       # horizontal force of the upper rung [N]
float64 f_x2       # horizontal force of the lower rung [N]
float64 e_zsum     # vertical load signal [m]
float64 d_move     # body motion of this sample [m]
float64 z_ref      # reference of the body motion [m]
uint8[6] role      # climbing gait: each leg's role, index into the run metadata's "roles"
"""

_CONTACT_DEF = """
# ASTERISK simulation ground truth of one control tick (asterisk-logs log schema 1.x).
builtin_interfaces/Time stamp
float64[18] force            # force of the rungs on each hook, world frame, leg-major [N]
int32[6] rung                # rung each hook touches (-1: none)
float64[3] body_position     # world frame [m]
float64[4] body_orientation  # quaternion w x y z
"""

_BUS_DEF = """
# Dynamixel bus statistics of one control cycle (asterisk-logs log schema 1.x), servos in id order.
builtin_interfaces/Time stamp
float64[18] latency_us   # round trip of the servo's read this cycle [us]
uint32[18] timeouts      # reads without reply so far
uint32[18] corrupt       # replies with a bad checksum or no data so far
uint32[18] error_bits    # status error bits seen so far (OR)
float64 cycle_period_s   # time since the previous cycle started [s]
uint32 overruns          # cycles longer than 17.6 ms so far
"""

_JOINT_STATE_DEF = (
    "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n"
    "float64[] effort\n"
)
_TF_DEF = "geometry_msgs/TransformStamped[] transforms\n"
_TS_DEF = "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n"
_TRANSFORM_DEF = "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n"
_LOG_DEF = """
byte DEBUG=10
byte INFO=20
byte WARN=30
byte ERROR=40
byte FATAL=50
builtin_interfaces/Time stamp
uint8 level
string name
string msg
string file
string function
uint32 line
"""

#: Schema name -> ros2msg definition text (with its dependencies).
MSGDEFS: dict[str, str] = {
    "sensor_msgs/msg/JointState": _msgdef(
        _JOINT_STATE_DEF, ("std_msgs/Header", _HEADER), ("builtin_interfaces/Time", _TIME)
    ),
    "asterisk_msgs/msg/ControllerState": _msgdef(
        _CONTROLLER_STATE_DEF, ("builtin_interfaces/Time", _TIME)
    ),
    "asterisk_msgs/msg/ContactForces": _msgdef(_CONTACT_DEF, ("builtin_interfaces/Time", _TIME)),
    "tf2_msgs/msg/TFMessage": _msgdef(
        _TF_DEF,
        ("geometry_msgs/TransformStamped", _TS_DEF),
        ("std_msgs/Header", _HEADER),
        ("builtin_interfaces/Time", _TIME),
        ("geometry_msgs/Transform", _TRANSFORM_DEF),
        ("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n"),
        ("geometry_msgs/Quaternion", "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"),
    ),
    "rcl_interfaces/msg/Log": _msgdef(_LOG_DEF, ("builtin_interfaces/Time", _TIME)),
    "asterisk_msgs/msg/BusStats": _msgdef(_BUS_DEF, ("builtin_interfaces/Time", _TIME)),
}

#: Topic -> schema name.
TOPICS: dict[str, str] = {
    "/joint_states": "sensor_msgs/msg/JointState",
    "/joint_commands": "sensor_msgs/msg/JointState",
    "/joint_commands/requested": "sensor_msgs/msg/JointState",
    "/controller/state": "asterisk_msgs/msg/ControllerState",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/sim/contact_forces": "asterisk_msgs/msg/ContactForces",
    "/events": "rcl_interfaces/msg/Log",
    "/bus/stats": "asterisk_msgs/msg/BusStats",
}
#: Channels of a simulation log and of a hardware log.
SIM_TOPICS = tuple(t for t in TOPICS if t != "/bus/stats")
HARDWARE_TOPICS = tuple(t for t in TOPICS if t != "/sim/contact_forces")

_STAMP = (Field("stamp_sec", "i"), Field("stamp_nanosec", "I"))


def joint_state_layout(names: tuple[str, ...] = JOINT_NAMES, frame_id: str = "") -> FixedLayout:
    """sensor_msgs/JointState with fixed names: position, velocity, effort of len(names)."""
    n = len(names)
    fields = [*_STAMP, Field.string(frame_id), Field.length(n)]
    fields += [Field.string(name) for name in names]
    for arr in ("position", "velocity", "effort"):
        fields += [Field.length(n), Field(arr, "d", n)]
    return FixedLayout(fields)


def _controller_state_layout(version: str = SCHEMA_VERSION) -> FixedLayout:
    fields = [*_STAMP, Field("tick", "Q"), Field("phase", "B"), Field("held", "?")]
    names = {"E": "e_norm"}
    for name, shape in STATE_LAYOUT:
        size = 1
        for s in shape:
            size *= s
        fields.append(Field(names.get(name, name), "d", size))
    fields += [Field(n, "d") for n in ("f_x1", "f_x2", "e_zsum", "d_move", "z_ref")]
    if version != "1.0":
        fields.append(Field("role", "B", 6))  # schema 1.1
    layout = FixedLayout(fields)
    # The per-leg arrays are the ControllerState buffer, in order: one bytes copy encodes them.
    first, last = layout.offset("p"), layout.offset("reachable")
    assert last + 8 * 6 - first == 8 * STATE_SIZE
    return layout


#: /controller/state: the ControllerState buffer (STATE_LAYOUT order) then the scalars.
CONTROLLER_STATE = _controller_state_layout()
#: /controller/state as schema 1.0 wrote it (no ``role``); still read.
CONTROLLER_STATE_1_0 = _controller_state_layout("1.0")
#: /bus/stats.
BUS_STATS = FixedLayout(
    [
        *_STAMP,
        Field("latency_us", "d", 18),
        Field("timeouts", "I", 18),
        Field("corrupt", "I", 18),
        Field("error_bits", "I", 18),
        Field("cycle_period_s", "d"),
        Field("overruns", "I"),
    ]
)
#: /sim/contact_forces.
CONTACT_FORCES = FixedLayout(
    [
        *_STAMP,
        Field("force", "d", 18),
        Field("rung", "i", 6),
        Field("body_position", "d", 3),
        Field("body_orientation", "d", 4),
    ]
)


def tf_layout(frames: tuple[tuple[str, str], ...]) -> FixedLayout:
    """tf2_msgs/TFMessage with fixed (parent, child) frames; per transform its stamp,
    translation (3) and rotation (x y z w), fields named ``t{k}_...``."""
    fields = [Field.length(len(frames))]
    for k, (parent, child) in enumerate(frames):
        fields += [Field(f"t{k}_sec", "i"), Field(f"t{k}_nanosec", "I"), Field.string(parent)]
        fields += [Field.string(child), Field(f"t{k}_translation", "d", 3)]
        fields.append(Field(f"t{k}_rotation", "d", 4))
    return FixedLayout(fields)


def robot_frames() -> tuple[tuple[str, str], ...]:
    """The (parent, child) frames of /tf: world→body, then each leg's chain."""
    frames = [("world", "body")]
    for i in range(N_LEGS):
        parent = "body"
        for link in LINK_FRAMES:
            child = f"leg{i}/{link}"
            frames.append((parent, child))
            parent = child
    return tuple(frames)
