"""QoS of the system's topics, in one place for every node: the table is in docs/interfaces.md
("QoS"), the reasons in docs/architecture.md ("QoS").

A ROS-side module (imports rclpy); the pure modules of cpf_core do not import it.
"""
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

from cpf_core.comm import GAMMA_SUB_DEPTH


def _qos(depth, durability, lease=None):
    live = {} if lease is None else dict(liveliness=LivelinessPolicy.AUTOMATIC,
                                         liveliness_lease_duration=Duration(seconds=lease))
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=durability, **live)


# /uav<i>/cmd and /uav<i>/gamma: an agent's publishers assert their liveliness (DDS, automatic)
# within this lease, and the sim's and the neighbours' subscriptions ask for it, so that they know
# a late agent (alive: waited for, in lockstep) from a gone one (its process died or its node left:
# held after lockstep_timeout, flagged stale after gamma_timeout). A publisher on these topics must
# offer a lease at most this long (CMD_PUB_QOS, GAMMA_PUB_QOS), or it does not match them.
LIVELINESS_LEASE = 5.0      # [s wall]


# /cpf/state, /clock, /uav<i>/status: subscribers
STATE_QOS = _qos(10, DurabilityPolicy.VOLATILE)
# /uav<i>/cmd: the sim's subscriptions (deeper: every command is counted, none pushed out), and the
# agents' publishers. Transient_local: a command published before the agent's writer matched the
# sim's reader still reaches the sim. An agent answers each step once, and over a slow link its
# writer can match another reader first (the recorder, started before the sim) and answer step 0
# before it matches the sim's: volatile, that answer went to the recorder only and the sim waited
# for it for ever (docs/multi_host.md).
CMD_SUB_DEPTH = 100
CMD_SUB_QOS = _qos(CMD_SUB_DEPTH, DurabilityPolicy.TRANSIENT_LOCAL, LIVELINESS_LEASE)
CMD_PUB_QOS = _qos(1000, DurabilityPolicy.TRANSIENT_LOCAL, LIVELINESS_LEASE)
# the publishers of all these streams (deep, for a slow recorder)
STREAM_PUB_QOS = _qos(1000, DurabilityPolicy.VOLATILE)
# /cpf/mission, /cpf/comm_graph
LATCHED_QOS = _qos(1, DurabilityPolicy.TRANSIENT_LOCAL)
# /uav<i>/gamma: publisher and the agents' subscriptions
# (with the liveliness of /uav<i>/cmd: an agent waits in lockstep for a late gamma of a neighbour that is alive)
GAMMA_PUB_QOS = _qos(1000, DurabilityPolicy.TRANSIENT_LOCAL, LIVELINESS_LEASE)
GAMMA_SUB_QOS = _qos(GAMMA_SUB_DEPTH, DurabilityPolicy.TRANSIENT_LOCAL, LIVELINESS_LEASE)
# /cpf/markers
MARKER_QOS = _qos(1, DurabilityPolicy.VOLATILE)


def subscription_qos(offered, depth: int = 10):
    """A subscription QoS compatible with every offered publisher profile (rosbag2's adaptation
    of the request): best effort if any publisher is, transient_local if all are, and at least
    ``depth`` deep (deeper if a publisher keeps more, up to 10000)."""
    best_effort = any(p.reliability == ReliabilityPolicy.BEST_EFFORT for p in offered)
    latched = bool(offered) and all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered)
    depth = max([depth] + [int(p.depth) for p in offered if p.depth and p.depth < 10000])
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )
