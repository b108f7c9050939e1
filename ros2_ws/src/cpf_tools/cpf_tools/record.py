"""Record the project's topics into a standard rosbag2 (MCAP storage, embedded message definitions)
without rosbag2: rclpy raw subscriptions (CDR bytes, never decoded) written by `rosbags`.

    record DIR [--topics T ...] [--duration S] [--uavs N] [--progress-interval S]

(scripts/record.sh runs it where `ros2 bag record` is missing; `ros2 run cpf_tools record DIR`.)

Topics are discovered while recording (agents appear late): by default every topic of the
contract, /clock, /cpf/{state,mission,comm_graph,markers}, /uav<i>/{cmd,gamma,status}. Each topic
is subscribed once its first publisher is seen, with a QoS compatible with what is offered
(best effort if any publisher is best effort; transient_local if every publisher is, so a late
joiner still gets /cpf/mission and /cpf/comm_graph), and the publishers' offered QoS is written
into metadata.yaml, as rosbag2 does. The contract's topics (with /uav1..N, --uavs) are subscribed
from the start with the architecture's QoS, so that a fast lockstep run loses no message to
discovery; a publisher offering an incompatible QoS gets a re-adapted subscription.
Timestamps are receive times (wall clock, ns), as rosbag2's. SIGINT/SIGTERM (or --duration, wall
seconds) stop it cleanly and close the bag. Progress goes to stderr; "[record] ready" once it
listens (start the nodes after that line to lose nothing), "[record] matched" once the publishers
of the mission and of the --uavs agents are discovered (start the sim after that line: launch.sh
does). The output directory must not exist; its missing parent directories are created.
It spins an rclpy EventsExecutor (CPF_RECORD_EXECUTOR=single: the SingleThreadedExecutor, which
costs more CPU per message: bench/profile_notes.md, "Executor").
"""
import argparse
import glob
import importlib
import os
import re
import signal
import sys
import threading
import time

DEFAULT_PATTERNS = [
    r'/clock',
    r'/cpf/(state|mission|comm_graph|markers)',
    r'/uav[0-9]+/(cmd|gamma|status)',
]


def log(msg):
    print(f'[record] {msg}', file=sys.stderr, flush=True)


# ------------------------------------------------------------------ typestore (no rclpy needed)
def find_msg_files(pkg, prefixes=None):
    """Installed .msg files of a package: <prefix>/share/<pkg>/msg/*.msg over AMENT_PREFIX_PATH."""
    if prefixes is None:
        prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    for prefix in prefixes:
        files = sorted(glob.glob(os.path.join(prefix, 'share', pkg, 'msg', '*.msg')))
        if files:
            return files
    return []


def register_msg_files(typestore, pkg, files):
    """Register every message of a package from its .msg files; returns the type names added."""
    from rosbags.typesys import get_types_from_msg
    types = {}
    for f in files:
        name = f'{pkg}/msg/{os.path.splitext(os.path.basename(f))[0]}'
        with open(f, encoding='utf-8') as fh:
            types.update(get_types_from_msg(fh.read(), name))
    typestore.register(types)
    return sorted(types)


def make_typestore(custom_packages=('cpf_msgs',), prefixes=None):
    """The Jazzy typestore of rosbags plus the installed custom packages (from their .msg files)."""
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_JAZZY)
    for pkg in custom_packages:
        files = find_msg_files(pkg, prefixes)
        if files:
            register_msg_files(ts, pkg, files)
    return ts


def ensure_type(typestore, msgtype, prefixes=None):
    """Make sure msgtype ('pkg/msg/Name') is known, loading its package from share/ if needed."""
    if msgtype in typestore.fielddefs:
        return True
    pkg = msgtype.split('/')[0]
    files = find_msg_files(pkg, prefixes)
    if not files:
        return False
    try:
        register_msg_files(typestore, pkg, files)
    except Exception as exc:  # noqa: BLE001 (a broken .msg file must not stop the recording)
        log(f'cannot register {pkg} from {os.path.dirname(files[0])}: {exc}')
        return False
    return msgtype in typestore.fielddefs


# ------------------------------------------------------------------ QoS
def _enum_by_name(enum_cls, value):
    name = getattr(value, 'name', None)
    if name is not None and name in enum_cls.__members__:
        return enum_cls[name]
    return enum_cls['UNKNOWN']


def _qos_time(duration):
    from rosbags.interfaces import QosTime
    ns = int(getattr(duration, 'nanoseconds', duration) or 0)
    return QosTime(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def to_rosbags_qos(profile):
    """rclpy QoSProfile (as offered by a publisher) -> rosbags Qos for metadata.yaml."""
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability)
    return Qos(
        history=_enum_by_name(QosHistory, profile.history),
        depth=int(profile.depth),
        reliability=_enum_by_name(QosReliability, profile.reliability),
        durability=_enum_by_name(QosDurability, profile.durability),
        deadline=_qos_time(profile.deadline),
        lifespan=_qos_time(profile.lifespan),
        liveliness=_enum_by_name(QosLiveliness, profile.liveliness),
        liveliness_lease_duration=_qos_time(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


# A recorder that falls behind for a moment (a loaded machine, the start-up burst) must not lose
# messages from its reader history: a reliable writer does not wait for a slow KEEP_LAST reader.
RECORD_DEPTH = 2000


def import_msg_class(msgtype):
    pkg, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


# ------------------------------------------------------------------ the recorder
# Types and publisher QoS of the contract's topics (docs/architecture.md), to subscribe before the
# publishers exist, so that nothing is lost while discovery catches up (lockstep runs fast).
# A publisher that turns out to offer something incompatible gets a re-adapted subscription.
CONTRACT_TOPICS = {
    '/clock': ('rosgraph_msgs/msg/Clock', False),
    '/cpf/state': ('cpf_msgs/msg/SystemState', False),
    '/cpf/mission': ('cpf_msgs/msg/Mission', True),       # True: transient_local
    '/cpf/comm_graph': ('cpf_msgs/msg/CommGraph', True),
}
CONTRACT_UAV_TOPICS = {
    'cmd': 'cpf_msgs/msg/ForceCommand',
    'gamma': 'cpf_msgs/msg/PathParameter',
    'status': 'cpf_msgs/msg/AgentStatus',
}


def contract_topics(uavs=0):
    """{topic: (msgtype, transient_local)} of the contract, for UAV ids 1..uavs. The gammas are
    transient_local (cpf_core.ros.qos): subscribed so, a recorder that matches an agent late still
    gets its gammas from the writer's history."""
    out = dict(CONTRACT_TOPICS)
    for i in range(1, uavs + 1):
        for kind, mt in CONTRACT_UAV_TOPICS.items():
            out[f'/uav{i}/{kind}'] = (mt, kind == 'gamma')
    return out


def agent_side_topics(uavs):
    """The contract's topics whose publishers exist before the sim starts (mission, agents)."""
    return ['/cpf/mission', '/cpf/comm_graph'] + [f'/uav{i}/{k}' for i in range(1, uavs + 1)
                                                  for k in CONTRACT_UAV_TOPICS]


def incompatible(sub_qos, offered):
    """True if a subscription with sub_qos does not match at least one of the offered profiles."""
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    for p in offered:
        if sub_qos.reliability == ReliabilityPolicy.RELIABLE and p.reliability == ReliabilityPolicy.BEST_EFFORT:
            return True
        if sub_qos.durability == DurabilityPolicy.TRANSIENT_LOCAL and p.durability == DurabilityPolicy.VOLATILE:
            return True
    return False


class Recorder:
    """Discovers matching topics and writes their raw messages. Everything runs in the main
    thread: rclpy callbacks from executor.spin_once, then close(). A topic's bag connection is
    made at its first message, with the QoS its publishers offer at that time."""

    def __init__(self, node, writer, typestore, topics=None, patterns=None):
        self.node = node
        self.writer = writer
        self.typestore = typestore
        self.explicit = set(topics or [])
        self.patterns = [re.compile(f'^{p}$') for p in (patterns if patterns is not None else DEFAULT_PATTERNS)]
        self.subs = {}        # topic -> (subscription, qos, msgtype)
        self.conns = {}       # topic -> rosbags connection
        self.counts = {}      # topic -> messages written
        self.skipped = set()  # topics that cannot be recorded (reason logged once)
        self.closed = False

    def wanted(self, topic):
        if self.explicit:
            return topic in self.explicit
        return any(p.match(topic) for p in self.patterns)

    def presubscribe(self, uavs=0):
        """Subscribe to the contract's topics (that are wanted) before any publisher exists."""
        from rclpy.qos import DurabilityPolicy, QoSProfile
        for topic, (msgtype, latched) in contract_topics(uavs).items():
            if self.wanted(topic) and topic not in self.subs:
                qos = QoSProfile(depth=RECORD_DEPTH, durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                                 else DurabilityPolicy.VOLATILE)
                self.subscribe(topic, msgtype, qos, quiet=True)

    def unmatched(self, topics):
        """The topics among `topics` that are wanted and have no publisher in this node's graph yet."""
        out = []
        for t in topics:
            if not self.wanted(t) or t in self.skipped:
                continue
            try:
                if self.node.count_publishers(t) == 0:
                    out.append(t)
            except Exception:  # noqa: BLE001 (context shutting down)
                return []
        return out

    def discover(self):
        try:
            names_types = self.node.get_topic_names_and_types()
        except Exception:  # noqa: BLE001 (context shutting down)
            return
        from cpf_core.ros.qos import subscription_qos
        for topic, types in names_types:
            if topic in self.skipped or not self.wanted(topic):
                continue
            if len(types) != 1:
                log(f'skipping {topic}: more than one type on it ({", ".join(types)})')
                self.skipped.add(topic)
                self.unsubscribe(topic)
                continue
            pubs = self.node.get_publishers_info_by_topic(topic)
            if not pubs:
                continue  # only subscribers so far: wait for a publisher and its QoS
            offered = [p.qos_profile for p in pubs]
            if topic not in self.subs:
                self.subscribe(topic, types[0], subscription_qos(offered, RECORD_DEPTH), pubs=pubs)
                continue
            _, qos, msgtype = self.subs[topic]
            if msgtype != types[0]:
                log(f'skipping {topic}: published as {types[0]}, expected {msgtype}')
                self.skipped.add(topic)
                self.unsubscribe(topic)
            elif incompatible(qos, offered):
                self.unsubscribe(topic)
                self.subscribe(topic, msgtype, subscription_qos(offered, RECORD_DEPTH), pubs=pubs, again=True)

    def unsubscribe(self, topic):
        entry = self.subs.pop(topic, None)
        if entry is not None:
            self.node.destroy_subscription(entry[0])

    def subscribe(self, topic, msgtype, qos, pubs=None, quiet=False, again=False):
        """quiet: a pre-subscription (its type may not be installed: then nothing is logged)."""
        if not ensure_type(self.typestore, msgtype):
            log(f'skipping {topic}: type {msgtype} is unknown (no share/{msgtype.split("/")[0]}/msg/*.msg found)')
            self.skipped.add(topic)
            return
        try:
            cls = import_msg_class(msgtype)
        except (ImportError, AttributeError, ValueError) as exc:
            if not quiet:
                log(f'skipping {topic}: cannot import {msgtype} ({exc})')
                self.skipped.add(topic)
            return
        if pubs:
            ours = self.typestore.hash_rihs01(msgtype)
            theirs = {str(p.topic_type_hash) for p in pubs} - {'INVALID'}
            if theirs and theirs != {ours}:
                log(f'warning: {topic} {msgtype}: publisher type hash {sorted(theirs)} != definition hash {ours}')
        self.counts.setdefault(topic, 0)

        def on_msg(data, topic=topic, msgtype=msgtype):
            if self.closed:
                return
            conn = self.conns.get(topic)
            if conn is None:
                conn = self.connect(topic, msgtype)
            self.writer.write(conn, time.time_ns(), data)
            self.counts[topic] += 1

        sub = self.node.create_subscription(cls, topic, on_msg, qos, raw=True)
        self.subs[topic] = (sub, qos, msgtype)
        if again:
            log(f're-subscribed {topic} [{msgtype}] with a QoS its publishers accept '
                f'({qos.reliability.name.lower()}, {qos.durability.name.lower()})')

    def connect(self, topic, msgtype):
        try:
            offered = [to_rosbags_qos(p.qos_profile) for p in self.node.get_publishers_info_by_topic(topic)]
        except Exception:  # noqa: BLE001 (shutting down)
            offered = []
        conn = self.writer.add_connection(topic, msgtype, typestore=self.typestore, offered_qos_profiles=offered)
        self.conns[topic] = conn
        qos = self.subs[topic][1] if topic in self.subs else None
        log(f'recording {topic} [{msgtype}]' + (
            f' ({qos.reliability.name.lower()}, {qos.durability.name.lower()})' if qos else ''))
        return conn

    def progress(self):
        total = sum(self.counts.values())
        parts = ', '.join(f'{t} {n}' for t, n in sorted(self.counts.items()) if t in self.conns)
        return f'{total} msgs' + (f': {parts}' if parts else ' (no message yet)')


def parse_args(argv):
    ap = argparse.ArgumentParser(
        prog='record', description=__doc__.split('\n\n')[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog='Default topics (regular expressions): ' + ' '.join(DEFAULT_PATTERNS))
    ap.add_argument('dir', help='output bag directory (must not exist)')
    ap.add_argument('--topics', nargs='+', metavar='TOPIC',
                    help='record exactly these topics (still discovered while recording)')
    ap.add_argument('--duration', type=float, default=None, metavar='S',
                    help='stop after S wall-clock seconds (default: until SIGINT/SIGTERM)')
    ap.add_argument('--progress-interval', type=float, default=3.0, metavar='S',
                    help='seconds between progress lines on stderr (default 3)')
    ap.add_argument('--discovery-interval', type=float, default=0.1, metavar='S',
                    help='seconds between topic discoveries (default 0.1)')
    ap.add_argument('--uavs', type=int, default=3, metavar='N',
                    help='subscribe to /uav1..N/{cmd,gamma,status} from the start, before their publishers '
                         'appear, so that a fast lockstep run loses nothing to discovery (default 3; '
                         'other ids are still discovered)')
    a = ap.parse_args(argv)
    if a.duration is not None and not a.duration > 0:
        ap.error(f'--duration must be > 0, got {a.duration}')
    if a.uavs < 0:
        ap.error(f'--uavs must be >= 0, got {a.uavs}')
    if not a.progress_interval > 0 or not a.discovery_interval > 0:
        ap.error('--progress-interval and --discovery-interval must be > 0')
    if a.topics:
        bad = [t for t in a.topics if not t.startswith('/')]
        if bad:
            ap.error(f'topics must be absolute names starting with "/": {bad}')
    return a


def main(argv=None):
    a = parse_args(sys.argv[1:] if argv is None else argv)
    if os.path.exists(a.dir):
        log(f'ERROR: {a.dir} exists already; rosbag2 output directories must be new')
        return 2
    parent = os.path.dirname(os.path.abspath(a.dir))
    try:
        os.makedirs(parent, exist_ok=True)      # the bag directory itself must be new (rosbag2)
    except OSError as exc:
        log(f'ERROR: cannot create the parent directory {parent}: {exc.strerror or exc}')
        return 2
    try:
        import rclpy
        from rclpy.signals import SignalHandlerOptions
        from rosbags.rosbag2 import StoragePlugin, Writer

        from cpf_core.ros.spin import exit_with_parent, make_executor, spin
    except ImportError as exc:
        log(f'ERROR: {exc}. Run `bash scripts/setup.sh && source scripts/env.sh` first.')
        return 2

    stop = threading.Event()

    def on_signal(signum, _frame):
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    exit_with_parent()  # SIGTERM (a clean close of the bag) when launch.sh dies

    typestore = make_typestore()
    if 'cpf_msgs/msg/SystemState' not in typestore.fielddefs:
        log('warning: cpf_msgs not found under AMENT_PREFIX_PATH; its topics will be skipped')
    writer = Writer(a.dir, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(f'cpf_recorder_{os.getpid()}')
    rec = Recorder(node, writer, typestore, topics=a.topics)
    executor = make_executor('single' if os.environ.get('CPF_RECORD_EXECUTOR') == 'single' else 'events')
    executor.add_node(node)
    rec.presubscribe(a.uavs)
    rec.discover()
    node.create_timer(a.discovery_interval, rec.discover)
    rec_error = []
    log(f'writing {a.dir} (mcap); topics: {" ".join(a.topics) if a.topics else "discovered: " + " ".join(DEFAULT_PATTERNS)}')
    log('ready')
    # "[record] matched" once the mission's and the agents' publishers are all discovered:
    # launch.sh --record starts the sim only then, so that no agent's first messages are lost to
    # a slow discovery (on a loaded machine it took over a second for some agents)
    waiting = {'topics': agent_side_topics(a.uavs), 'done': a.uavs <= 0}

    def check_matched():
        if waiting['done']:
            return
        waiting['topics'] = rec.unmatched(waiting['topics'])
        if not waiting['topics']:
            waiting['done'] = True
            log(f'matched: the publishers of the mission and of UAVs 1..{a.uavs} are discovered')
    node.create_timer(0.1, check_matched)
    t0 = time.monotonic()
    next_progress = [t0 + a.progress_interval]
    rc = 0

    def done():
        """Between two spin_once calls: progress lines; true once stopped or --duration is over."""
        now = time.monotonic()
        if now >= next_progress[0]:
            log(f'{now - t0:6.1f} s  {rec.progress()}')
            next_progress[0] += a.progress_interval
        return stop.is_set() or (a.duration is not None and now - t0 >= a.duration)

    try:
        # spin_once(0.1) in the main thread (cpf_core.ros.spin): the Python signal handlers run
        # between two calls, so SIGINT/SIGTERM stop it within 0.1 s.
        spin(executor, until=done, timeout=0.1)
    except Exception as exc:  # noqa: BLE001 (reported below; the bag is closed anyway)
        rec_error.append(exc)
    finally:
        rec.closed = True
        try:
            writer.close()
        except Exception as exc:  # noqa: BLE001
            log(f'ERROR closing the bag: {exc}')
            rc = 1
        try:
            node.destroy_node()
        except Exception:  # noqa: BLE001
            pass
        rclpy.try_shutdown()
    if rec_error:
        log(f'ERROR in the executor: {rec_error[0]!r}')
        rc = 1
    log(f'closed {a.dir} after {time.monotonic() - t0:.1f} s: {rec.progress()}')
    return rc


if __name__ == '__main__':
    sys.exit(main())
