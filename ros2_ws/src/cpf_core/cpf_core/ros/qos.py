"""QoS of the system's topics, in one place for every node (docs/interfaces.md, "QoS").

A ROS-side module (imports rclpy); the pure modules of cpf_core do not import it.
"""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


def _qos(depth, durability):
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=durability)


# /cpf/state, /clock, /uav<i>/cmd, /uav<i>/status: subscribers (a slow one keeps the newest 10)
STATE_QOS = _qos(10, DurabilityPolicy.VOLATILE)
# ... and their publishers: a reliable KEEP_LAST writer drops samples a slow reader has not yet
# acknowledged once `depth` newer ones are written, so a recorder that falls 10 steps behind for a
# moment would lose states; 1000 steps (10 s) of history keep every one for it
STREAM_PUB_QOS = _qos(1000, DurabilityPolicy.VOLATILE)
# /cpf/mission, /cpf/comm_graph: a late joiner gets the one in force
LATCHED_QOS = _qos(1, DurabilityPolicy.TRANSIENT_LOCAL)
# /uav<i>/gamma: a neighbour or recorder that subscribes late gets the gammas it missed at once
# (transient_local); the history is as deep as the other streams' so that a recorder that falls
# behind loses none (with 2, a lockstep run at 3x real time lost gammas in the bag)
GAMMA_PUB_QOS = _qos(1000, DurabilityPolicy.TRANSIENT_LOCAL)
GAMMA_SUB_QOS = _qos(10, DurabilityPolicy.TRANSIENT_LOCAL)
# /cpf/markers: only the newest matters
MARKER_QOS = _qos(1, DurabilityPolicy.VOLATILE)
