"""Print the messages of any topic as YAML, like `ros2 topic echo`, where there is no `ros2` command.

    echo TOPIC [TYPE] [--once] [--field a.b] [--timeout S] [--hz] [--qos-reliability R]
         [--qos-durability D] [--qos-depth N] [--full-length] [--truncate-length L]

(scripts/echo.sh runs it; `ros2 run cpf_tools echo` and `python -m cpf_tools.echo` alike.)

The layout is ros2 topic echo's: rosidl_runtime_py's message_to_yaml (used when it is installed;
the PyPI wheels lack it, and `message_to_yaml` below does the same: fields in definition order,
nested messages indented by 2 spaces, sequences as "- " items, sequences and strings longer than
--truncate-length (128) cut with "..."), each message followed by a line "---". With --field a.b
only that field is printed: as YAML if it is a message, else as Python prints the value.

The topic's type comes from the ROS graph (discovery is waited for: up to --timeout, or 5 s
without it), and the subscription takes a QoS that every publisher accepts, as ros2 topic echo
does: reliable unless a publisher is best effort, transient_local if every publisher is (so a
late echo of /cpf/mission or /cpf/comm_graph still gets the message in force), depth 10; the
--qos-* options override the choice. Without --timeout it waits for a publisher as long as it
takes. --hz prints the receive rate instead, like `ros2 topic hz`, once a second.

Exit status: 0 (Ctrl-C, or --once done), 1 unknown topic or type, invalid field, or nothing
received within --timeout (the reason on stderr), 2 bad arguments.
"""
import argparse
import collections
import math
import os
import signal
import sys
import threading
import time

DISCOVERY_WAIT = 5.0        # [s] how long an unknown topic is looked for without --timeout
DEFAULT_DEPTH = 10
DEFAULT_TRUNCATE_LENGTH = 128    # as ros2 topic echo
DEFAULT_WINDOW = 10000           # as ros2 topic hz
EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


def log(msg):
    print(f'[echo] {msg}', file=sys.stderr, flush=True)


# ------------------------------------------------------------------ message -> YAML
# rosidl_runtime_py.convert, where it is installed (a full ROS 2 install); otherwise the same
# conversion here (the PyPI wheels do not ship rosidl_runtime_py).
def _sequence_summary(value, field_type):
    """What --no-arr prints instead of a sequence: '<sequence type: float64, length: 3>'."""
    from rosidl_parser import definition as d
    vt = field_type.value_type
    if isinstance(vt, d.BasicType):
        name = vt.typename
    elif isinstance(vt, d.AbstractWString):
        name = 'wstring'
    elif isinstance(vt, d.AbstractString):
        name = 'string'
    elif isinstance(vt, d.NamespacedType):
        name = '/'.join(vt.namespaced_name())
    else:
        name = getattr(vt, 'name', 'unknown')
    if isinstance(field_type, d.Array):
        return f'<array type: {name}[{field_type.size}]>'
    if isinstance(field_type, d.BoundedSequence):
        return f'<sequence type: {name}[{field_type.maximum_size}], length: {len(value)}>'
    return f'<sequence type: {name}, length: {len(value)}>'


def _plain(value, field_type=None, truncate_length=None, no_arr=False, no_str=False):
    """One field's value as plain Python (str, bool, int, float, list, OrderedDict)."""
    import array

    import numpy
    cut = truncate_length
    if isinstance(value, bytes):
        text = ''.join(chr(c) for c in (value if cut is None else value[:cut]))
        return text + '...' if cut is not None and len(value) > cut else text
    if isinstance(value, str):
        if no_str:
            return f'<string length: <{len(value)}>>'
        return value[:cut] + '...' if cut is not None and len(value) > cut else value
    if isinstance(value, (list, tuple, array.array, numpy.ndarray)):
        if no_arr and field_type is not None:
            return _sequence_summary(value, field_type)
        kind = tuple if isinstance(value, tuple) else list
        items = value if cut is None else value[:cut]
        out = [_plain(v, truncate_length=cut, no_arr=no_arr, no_str=no_str) for v in items]
        if cut is not None and len(value) > cut:
            out.append('...')
        return kind(out)
    if isinstance(value, dict):
        return type(value)((_plain(k), _plain(v, truncate_length=cut, no_arr=no_arr, no_str=no_str))
                           for k, v in value.items())
    if isinstance(value, numpy.number):
        return value.item()
    if isinstance(value, (bool, int, float)):
        return value
    return message_to_ordereddict(value, truncate_length=cut, no_arr=no_arr, no_str=no_str)


def _own_message_to_ordereddict(msg, *, truncate_length=None, no_arr=False, no_str=False):
    """{field: value} in the order of the .msg file, nested messages as nested dicts."""
    out = collections.OrderedDict()
    for name, slot_type in zip(msg.get_fields_and_field_types(), msg.SLOT_TYPES):
        out[name] = _plain(getattr(msg, name, None), slot_type, truncate_length, no_arr, no_str)
    return out


_representer_added = []


def _own_message_to_yaml(msg, *, truncate_length=None, no_arr=False, no_str=False, flow_style=False):
    """The block YAML of ros2 topic echo: yaml.dump of the ordered fields, one line per scalar."""
    import yaml
    if not _representer_added:
        yaml.add_representer(collections.OrderedDict, lambda dumper, data: yaml.nodes.MappingNode(
            'tag:yaml.org,2002:map', [(dumper.represent_data(k), dumper.represent_data(v))
                                      for k, v in data.items()]))
        _representer_added.append(True)
    return yaml.dump(_own_message_to_ordereddict(msg, truncate_length=truncate_length, no_arr=no_arr,
                                                 no_str=no_str),
                     allow_unicode=True, width=sys.maxsize, default_flow_style=flow_style)


try:
    from rosidl_runtime_py.convert import message_to_ordereddict, message_to_yaml
except ImportError:
    message_to_ordereddict, message_to_yaml = _own_message_to_ordereddict, _own_message_to_yaml


# ------------------------------------------------------------------ types, fields, QoS
def normalize_type(name):
    """'pkg/msg/Name' or 'pkg/Name' -> 'pkg/msg/Name' (ValueError otherwise)."""
    parts = name.split('/')
    if len(parts) == 2 and all(parts):
        return f'{parts[0]}/msg/{parts[1]}'
    if len(parts) == 3 and all(parts) and parts[1] == 'msg':
        return name
    raise ValueError(f"'{name}' is not a message type (pkg/msg/Name)")


def message_class(type_name):
    """The Python class of a message type; ValueError with the reason if it cannot be imported."""
    from cpf_tools.record import import_msg_class
    full = normalize_type(type_name)
    try:
        return import_msg_class(full)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f'cannot import {full} ({exc}); is its package built and the environment '
                         'entered (source scripts/env.sh)?') from None


def parse_field(text):
    """'a.b' -> ['a', 'b'] (as ros2 topic echo: empty parts dropped)."""
    parts = [p for p in text.split('.') if p]
    if not parts:
        raise ValueError(f"invalid field value '{text}'")
    return parts


def select_field(msg, path):
    for name in path:
        try:
            msg = getattr(msg, name)
        except AttributeError as exc:
            raise ValueError(f"invalid field '{'.'.join(path)}': {exc}") from None
    return msg


def check_field(cls, path):
    """Fail early on a field the type does not have (a default message has every field)."""
    select_field(cls(), path)


def format_message(msg, field=None, truncate_length=DEFAULT_TRUNCATE_LENGTH, no_arr=False, no_str=False,
                   flow_style=False):
    """One message as ros2 topic echo prints it, the '---' line included."""
    sub = select_field(msg, field) if field else msg
    if not hasattr(sub, '__slots__'):
        return f'{sub}\n---\n'
    return message_to_yaml(sub, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str,
                           flow_style=flow_style) + '---\n'


def choose_qos(offered, reliability=None, durability=None, depth=None):
    """A subscription QoS every offered profile accepts (reliable unless one is best effort,
    transient_local if all are: cpf_core.ros.qos.subscription_qos, as ros2 topic echo's), depth 10;
    the given policies override the choice."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from cpf_core.ros.qos import subscription_qos
    adapted = subscription_qos(offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=DEFAULT_DEPTH if depth is None else depth,
        reliability=ReliabilityPolicy[reliability.upper()] if reliability else adapted.reliability,
        durability=DurabilityPolicy[durability.upper()] if durability else adapted.durability)


def describe_qos(qos):
    return f'{qos.reliability.name.lower()}, {qos.durability.name.lower()}, depth {qos.depth}'


class Rate:
    """Receive times over a window and ros2 topic hz's report of them."""

    def __init__(self, window=DEFAULT_WINDOW):
        self.times = collections.deque(maxlen=window + 1)
        self.new = 0

    def tick(self, t=None):
        self.times.append(time.monotonic() if t is None else t)
        self.new += 1

    def report(self):
        """'average rate: ...' (two lines), or None with fewer than two messages in the window."""
        if len(self.times) < 2:
            return None
        t = list(self.times)
        deltas = [b - a for a, b in zip(t, t[1:])]
        mean = sum(deltas) / len(deltas)
        std = math.sqrt(sum((d - mean) ** 2 for d in deltas) / len(deltas))
        rate = 1.0 / mean if mean > 0 else 0.0
        self.new = 0
        return (f'average rate: {rate:.3f}\n\tmin: {min(deltas):.3f}s max: {max(deltas):.3f}s '
                f'std dev: {std:.5f}s window: {len(deltas)}')


# ------------------------------------------------------------------ the program
def help_epilog(doc, ros2_tools):
    """The --help text after the usage: the module docstring past its usage line, and where a
    `ros2` command exists, the advice to use ros2_tools instead (this module and topics)."""
    import shutil
    if shutil.which('ros2'):
        note = (f'A `ros2` command is on PATH here: use {ros2_tools}, the standard tools; this one '
                'does the same with rclpy only, for machines without it.')
    else:
        note = f'With a full ROS 2 install (a `ros2` command on PATH) use {ros2_tools} instead.'
    return '\n\n'.join(doc.split('\n\n')[2:]) + '\n\n' + note


def build_parser():
    ap = argparse.ArgumentParser(
        prog='echo', description=__doc__.split('\n\n')[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=help_epilog(__doc__, '`ros2 topic echo` and `ros2 topic hz`'))
    ap.add_argument('topic', help="topic to listen to (e.g. '/cpf/state')")
    ap.add_argument('type', nargs='?', default=None,
                    help="message type (e.g. 'cpf_msgs/msg/SystemState'); default: from the ROS graph")
    ap.add_argument('--once', action='store_true', help='print the first message (or, with --hz, '
                    'the first rate report) and exit')
    ap.add_argument('--field', default=None, metavar='A.B',
                    help="print only this field ('.' selects sub-fields, e.g. load.position)")
    ap.add_argument('--timeout', type=float, default=None, metavar='S',
                    help='exit 1 if no message has come within S seconds (discovery included); '
                         'default: wait for a publisher as long as it takes')
    ap.add_argument('--hz', action='store_true',
                    help='print the receive rate once a second instead of the messages (ros2 topic hz)')
    ap.add_argument('--window', '-w', type=int, default=DEFAULT_WINDOW, metavar='N',
                    help=f'--hz: messages to average over (default {DEFAULT_WINDOW})')
    ap.add_argument('--qos-reliability', choices=('reliable', 'best_effort'), default=None,
                    help='override the reliability chosen from the publishers')
    ap.add_argument('--qos-durability', choices=('volatile', 'transient_local'), default=None,
                    help='override the durability chosen from the publishers')
    ap.add_argument('--qos-depth', type=int, default=None, metavar='N',
                    help=f'subscription history depth (default {DEFAULT_DEPTH})')
    ap.add_argument('--full-length', '-f', action='store_true',
                    help='print sequences and strings in full instead of cutting them after --truncate-length')
    ap.add_argument('--truncate-length', '-l', type=int, default=DEFAULT_TRUNCATE_LENGTH, metavar='L',
                    help=f'length after which sequences and strings are cut with "..." (default '
                         f'{DEFAULT_TRUNCATE_LENGTH})')
    ap.add_argument('--no-arr', action='store_true', help='print sequences as their type and length')
    ap.add_argument('--no-str', action='store_true', help='print strings as their length')
    return ap


def parse_args(argv):
    ap = build_parser()
    a = ap.parse_args(argv)
    if not a.topic.startswith('/'):
        ap.error(f"the topic must be an absolute name starting with '/', got '{a.topic}'")
    if a.timeout is not None and not a.timeout > 0:
        ap.error(f'--timeout must be > 0, got {a.timeout}')
    if a.qos_depth is not None and a.qos_depth < 1:
        ap.error(f'--qos-depth must be >= 1, got {a.qos_depth}')
    if a.window < 1:
        ap.error(f'--window must be >= 1, got {a.window}')
    if a.truncate_length < 0:
        ap.error(f'--truncate-length must be >= 0, got {a.truncate_length}')
    if a.hz and a.field:
        ap.error('--hz and --field do not go together')
    try:
        a.field_path = parse_field(a.field) if a.field is not None else None
        if a.type is not None:
            a.type = normalize_type(a.type)
    except ValueError as exc:
        ap.error(str(exc))
    return a


def topic_types(node, topic):
    for name, types in node.get_topic_names_and_types():
        if name == topic:
            return list(types)
    return []


def main(argv=None):
    a = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        import rclpy
        from rclpy.executors import ExternalShutdownException
        from rclpy.signals import SignalHandlerOptions

        from cpf_core.ros.spin import make_executor, spin, teardown
    except ImportError as exc:
        log(f'ERROR: {exc}. Run `bash scripts/setup.sh && source scripts/env.sh` first.')
        return EXIT_USAGE

    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(f'cpf_echo_{os.getpid()}', enable_rosout=False,
                             start_parameter_services=False)
    executor = make_executor()
    executor.add_node(node)
    t0 = time.monotonic()
    state = {'rc': None, 'received': 0}

    def finish(rc):
        state['rc'] = rc

    def done():
        return stop.is_set() or state['rc'] is not None

    def spin_until(pred, deadline=None):
        spin(executor, until=lambda: done() or pred() or (deadline is not None and time.monotonic() > deadline),
             timeout=0.05)

    try:
        # 1. the type (from the graph unless given) and the publishers (for the QoS)
        discovery_deadline = t0 + (a.timeout if a.timeout is not None else DISCOVERY_WAIT)
        found = {'types': [], 'pubs': []}

        def discovered():
            found['types'] = [a.type] if a.type else topic_types(node, a.topic)
            found['pubs'] = node.get_publishers_info_by_topic(a.topic)
            return bool(found['types']) and bool(found['pubs'])

        spin_until(discovered, discovery_deadline)
        if done():
            return state['rc'] or EXIT_OK
        types = found['types']
        if not types:
            domain = os.environ.get('ROS_DOMAIN_ID', '0')
            log(f'ERROR: unknown topic {a.topic}: nothing publishes or subscribes to it (waited '
                f'{discovery_deadline - t0:.0f} s for discovery, ROS_DOMAIN_ID={domain}); '
                'scripts/topics.sh lists the topics')
            return EXIT_FAILED
        if len(types) > 1:
            log(f'ERROR: cannot echo {a.topic}: it has more than one type ({", ".join(types)}); give TYPE')
            return EXIT_FAILED
        try:
            cls = message_class(types[0])
            if a.field_path:
                check_field(cls, a.field_path)
        except ValueError as exc:
            log(f'ERROR: {exc}')
            return EXIT_FAILED
        if not found['pubs']:
            if a.timeout is not None:
                log(f'ERROR: no publisher on {a.topic} [{types[0]}] within {a.timeout:g} s')
                return EXIT_FAILED
            log(f'waiting for a publisher on {a.topic} [{types[0]}]')
            spin_until(lambda: bool(node.get_publishers_info_by_topic(a.topic)))
            if done():
                return state['rc'] or EXIT_OK
            found['pubs'] = node.get_publishers_info_by_topic(a.topic)
        qos = choose_qos([p.qos_profile for p in found['pubs']], a.qos_reliability, a.qos_durability,
                         a.qos_depth)

        # 2. subscribe and print
        out = sys.stdout
        truncate = None if a.full_length else a.truncate_length
        rate = Rate(a.window)

        def on_msg(msg):
            if done():
                return
            state['received'] += 1
            if a.hz:
                rate.tick()
                return
            try:
                out.write(format_message(msg, a.field_path, truncate, a.no_arr, a.no_str))
                out.flush()
            except BrokenPipeError:
                finish(EXIT_OK)
                return
            if a.once:
                finish(EXIT_OK)

        def on_report():
            if done():
                return
            text = rate.report() if rate.new else None
            if text is None:
                if state['received']:
                    print('no new messages', file=out, flush=True)
                return
            try:
                print(text, file=out, flush=True)
            except BrokenPipeError:
                finish(EXIT_OK)
                return
            if a.once:
                finish(EXIT_OK)

        node.create_subscription(cls, a.topic, on_msg, qos, raw=a.hz)
        if a.hz:
            node.create_timer(1.0, on_report)
        log(f'subscribed to {a.topic} [{types[0]}] ({describe_qos(qos)}; '
            f'{len(found["pubs"])} publisher(s))')
        no_message_deadline = t0 + a.timeout if a.timeout is not None else None

        def timed_out():
            return (no_message_deadline is not None and state['received'] == 0
                    and time.monotonic() > no_message_deadline)

        spin_until(timed_out)
        if state['rc'] is not None:
            return state['rc']
        if timed_out():
            n = len(node.get_publishers_info_by_topic(a.topic))
            log(f'ERROR: no message on {a.topic} within {a.timeout:g} s ({n} publisher(s))')
            return EXIT_FAILED
        return EXIT_OK
    except (KeyboardInterrupt, ExternalShutdownException):
        return EXIT_OK
    finally:
        try:
            sys.stdout.flush()
        except BrokenPipeError:
            # nobody reads any more (echo ... | head): let the interpreter exit quietly
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        teardown(executor, [node])


if __name__ == '__main__':
    sys.exit(main())
