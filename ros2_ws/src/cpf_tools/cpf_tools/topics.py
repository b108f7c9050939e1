"""List the topics of a running system with their types, publishers and subscribers, like
`ros2 topic list -t` and `ros2 topic info -v`, where there is no `ros2` command.

    topics [TOPIC] [-t] [-v] [--wait S] [-a]

(scripts/topics.sh runs it; `ros2 run cpf_tools topics` and `python -m cpf_tools.topics` alike.)

  topics            one topic name a line (ros2 topic list)
  topics -t         with the type: "/cpf/state [cpf_msgs/msg/SystemState]" (ros2 topic list -t)
  topics TOPIC      "Type: ...", "Publisher count: N", "Subscription count: M" (ros2 topic info)
  topics -v [TOPIC] every topic (or TOPIC) with its type and, one a line, each publishing and each
                    subscribing node by its full name with the QoS it offers or requests:
                        /uav2/gamma [cpf_msgs/msg/PathParameter]
                          publishers (1):
                            /uav2/agent  RELIABLE TRANSIENT_LOCAL
                          subscribers (2):
                            /uav1/agent  RELIABLE TRANSIENT_LOCAL
                            /uav3/agent  RELIABLE TRANSIENT_LOCAL
                    (ros2 topic info -v prints the same per endpoint, over 14 lines with its GID
                    and type hash; an agent subscribes /uav<j>/gamma only for its neighbours, so
                    this shows a graph swap take effect)

It looks at the ROS graph for --wait seconds (default 2) first, so that discovery has found the
other processes, and longer while the graph is still changing (up to 3 times --wait). Exit status: 0, 1 unknown TOPIC, 2 bad arguments.
"""
import argparse
import os
import sys
import time

from cpf_tools.echo import help_epilog

DEFAULT_WAIT = 2.0
EXIT_OK, EXIT_UNKNOWN, EXIT_USAGE = 0, 1, 2


def full_node_name(namespace, name):
    return (namespace.rstrip('/') + '/' + name) if name else namespace


def is_hidden(topic):
    """A hidden topic has a name token starting with '_' (hidden by ros2 topic list without -a)."""
    return any(part.startswith('_') for part in topic.split('/'))


def describe_qos(qos):
    """'RELIABLE TRANSIENT_LOCAL': the policies ros2 topic info -v prints first. The history and
    depth follow where they are known; discovery does not carry them (ros2 topic info -v shows
    'UNKNOWN' for another process's endpoint)."""
    from rclpy.qos import HistoryPolicy
    text = f'{qos.reliability.name} {qos.durability.name}'
    if qos.history == HistoryPolicy.KEEP_LAST:
        text += f' KEEP_LAST ({qos.depth})'
    elif qos.history == HistoryPolicy.KEEP_ALL:
        text += ' KEEP_ALL'
    return text


def endpoints(infos, own_name=None):
    """[(full node name, qos text)] sorted by node name, without this tool's own node."""
    rows = [(full_node_name(i.node_namespace, i.node_name), describe_qos(i.qos_profile)) for i in infos
            if i.node_name != own_name]
    return sorted(rows)


def format_list(names_and_types, show_types):
    return ''.join(f'{n} [{", ".join(t)}]\n' if show_types else f'{n}\n' for n, t in names_and_types)


def format_info(types, n_pubs, n_subs):
    type_str = types[0] if len(types) == 1 else str(list(types))
    return f'Type: {type_str}\nPublisher count: {n_pubs}\nSubscription count: {n_subs}\n'


def format_verbose(topic, types, pubs, subs):
    lines = [f'{topic} [{", ".join(types)}]']
    for label, rows in (('publishers', pubs), ('subscribers', subs)):
        lines.append(f'  {label} ({len(rows)}):')
        width = max((len(name) for name, _ in rows), default=0)
        lines += [f'    {name.ljust(width)}  {qos}' for name, qos in rows]
    return '\n'.join(lines) + '\n'


def graph_snapshot(node):
    """What the listing depends on: every topic's types and its publisher and subscriber counts."""
    return sorted((n, tuple(t), node.count_publishers(n), node.count_subscribers(n))
                  for n, t in node.get_topic_names_and_types())


def wait_for_discovery(node, executor, spin, wait, topic=None):
    """Spin for `wait` s, then on while the graph changed within the last wait / 2 s (1 s at most:
    a loaded machine discovers in bursts), 3 * wait at most; with `topic`, on until that topic is
    known, 5 * wait at most."""
    t0 = time.monotonic()
    settle = min(1.0, wait / 2)
    seen = {'graph': None, 'changed': t0, 'next': t0}

    def settled():
        now = time.monotonic()
        if now >= seen['next']:
            seen['next'] = now + 0.1
            graph = graph_snapshot(node)
            if graph != seen['graph']:
                seen['graph'], seen['changed'] = graph, now
        if topic is not None and now - t0 < 5 * wait and \
                topic not in (n for n, _ in node.get_topic_names_and_types()):
            return False
        return now - t0 >= 3 * wait or (now - t0 >= wait and now - seen['changed'] >= settle)

    spin(executor, until=settled, timeout=0.05)


def build_parser():
    ap = argparse.ArgumentParser(
        prog='topics', description=__doc__.split('\n\n')[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=help_epilog(__doc__, '`ros2 topic list -t` and `ros2 topic info -v`'))
    ap.add_argument('topic', nargs='?', default=None, help='show only this topic')
    ap.add_argument('-t', '--show-types', action='store_true', help='show each topic\'s type')
    ap.add_argument('-v', '--verbose', action='store_true',
                    help='show the publishing and subscribing nodes with their QoS')
    ap.add_argument('-a', '--include-hidden-topics', action='store_true',
                    help="also list hidden topics (a name part starting with '_')")
    ap.add_argument('--wait', type=float, default=DEFAULT_WAIT, metavar='S',
                    help=f'seconds to let discovery find the other processes first (default {DEFAULT_WAIT:g})')
    return ap


def parse_args(argv):
    ap = build_parser()
    a = ap.parse_args(argv)
    if a.topic is not None and not a.topic.startswith('/'):
        ap.error(f"the topic must be an absolute name starting with '/', got '{a.topic}'")
    if not a.wait >= 0:
        ap.error(f'--wait must be >= 0, got {a.wait}')
    return a


def main(argv=None):
    a = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        import rclpy
        from rclpy.executors import ExternalShutdownException

        from cpf_core.ros.spin import make_executor, spin, teardown
    except ImportError as exc:
        print(f'topics: error: {exc}. Run `bash scripts/setup.sh && source scripts/env.sh` first.',
              file=sys.stderr)
        return EXIT_USAGE
    rclpy.init()
    own = f'cpf_topics_{os.getpid()}'
    node = rclpy.create_node(own, enable_rosout=False, start_parameter_services=False)
    executor = make_executor()
    executor.add_node(node)
    try:
        wait_for_discovery(node, executor, spin, a.wait, a.topic)
        names_and_types = sorted(node.get_topic_names_and_types())
        if a.topic is None and not a.include_hidden_topics:
            names_and_types = [(n, t) for n, t in names_and_types if not is_hidden(n)]
        if a.topic is not None:
            names_and_types = [(n, t) for n, t in names_and_types if n == a.topic]
            if not names_and_types:
                print(f"Unknown topic '{a.topic}' (nothing publishes or subscribes to it; looked for "
                      f"{a.wait:g} s, ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')})", file=sys.stderr)
                return EXIT_UNKNOWN
        out = []
        for name, types in names_and_types:
            if a.verbose:
                out.append(format_verbose(name, types,
                                          endpoints(node.get_publishers_info_by_topic(name), own),
                                          endpoints(node.get_subscriptions_info_by_topic(name), own)))
            elif a.topic is not None:
                out.append(format_info(types,
                                       len(endpoints(node.get_publishers_info_by_topic(name), own)),
                                       len(endpoints(node.get_subscriptions_info_by_topic(name), own))))
        if not a.verbose and a.topic is None:
            out.append(format_list(names_and_types, a.show_types))
        try:
            sys.stdout.write('\n'.join(out) if a.verbose else ''.join(out))
            sys.stdout.flush()
        except BrokenPipeError:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except (KeyboardInterrupt, ExternalShutdownException):
        return EXIT_OK
    finally:
        teardown(executor, [node])


if __name__ == '__main__':
    sys.exit(main())
