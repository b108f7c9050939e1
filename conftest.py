"""The suite's one rule for parallel runs: each pytest-xdist worker has a ROS domain of its own.

scripts/test.sh runs the suite on every core (pytest-xdist, ``--dist loadfile``: the tests of a
file stay together, in order, on one worker) with one ROS_DOMAIN_ID for the run. Two workers
that started nodes on one domain would hear each other's /cpf/state, so each worker moves to its
own domain before any test runs, and every node, launch.sh and recorder it starts inherits it.
Without xdist (``-n 0``, or plain pytest) nothing changes.
"""
import os

DOMAINS = range(20, 100)            # the domains the suite may use (scripts/test.sh: 20..99)


def worker_domain(base: int, worker: str, workers: int) -> int:
    """The domain of xdist worker ``worker`` ('gw0', 'gw1', ...) of ``workers``: the run's
    ``base`` for gw0, the others spread evenly over DOMAINS from it, so no two coincide."""
    i = int(worker.removeprefix('gw'))
    span = len(DOMAINS)
    return DOMAINS.start + (base - DOMAINS.start + i * (span // max(workers, 1))) % span


def pytest_configure(config):
    worker = os.environ.get('PYTEST_XDIST_WORKER')
    if worker:
        base = int(os.environ.get('ROS_DOMAIN_ID') or DOMAINS.start)
        os.environ['ROS_DOMAIN_ID'] = str(worker_domain(base, worker,
                                                        int(os.environ.get('PYTEST_XDIST_WORKER_COUNT', '1'))))
