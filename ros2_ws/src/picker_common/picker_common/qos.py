"""QoS profiles, named once for the whole graph (see docs/ARCHITECTURE.md)."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# Camera images and high-rate sensors: newest data wins, a late frame is worthless.
SENSOR = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=2, reliability=ReliabilityPolicy.BEST_EFFORT,
                    durability=DurabilityPolicy.VOLATILE)
# Camera info: reliable so a late subscriber gets it on the next frame; paired with SENSOR images.
CAMERA_INFO = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=2, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
# Actuator commands: every command matters, keep a short queue.
COMMAND = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
# State streams (joint_states, odom, estimates, servo_state, events).
STATE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.VOLATILE)
# Latched: /tf_static, maps, paths, scenario descriptions.
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
# /clock as in rclpy's own time source.
CLOCK = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                   durability=DurabilityPolicy.VOLATILE)
# /tf as tf2_ros publishes it.
TF = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.VOLATILE)
# /tf as a listener takes it: a deep queue, so that a node busy for seconds in one callback (a stereo pair on
# a loaded CPU: up to 3.6 s measured) still gets every sample of that stretch afterwards (80 Hz x 12 s). With
# tf2_ros' 100 the stretch was lost and lookups inside it interpolated over the gap.
TF_LISTENER = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
# A log whose late joiners need all of it (the fleet coordinator's events: a recorder or a watcher that
# matches after the first hand-outs still gets them), up to its depth.
EVENT_LOG = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
