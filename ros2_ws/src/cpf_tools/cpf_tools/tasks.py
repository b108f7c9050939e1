"""Independent runs as Dask tasks (issue 31): what every sweep of single-process cases uses.

``run_tasks(fn, items, workers=2, scheduler=None)`` returns ``[fn(item) for item in items]``, in
the items' order, with a progress bar on stderr. The runs go to ``dask.distributed``:

- ``scheduler`` None: a LocalCluster of ``workers`` worker processes on this machine, one thread
  each (the loop is pure Python: threads would share one interpreter lock), started here and
  closed here, also when a run fails;
- ``scheduler`` an address (``tcp://host:8786``): the workers of that cluster, which must have
  this repository's environment (``source scripts/env.sh``);
- ``workers`` 0: no Dask, every run in this process, in order (what the results are compared
  against: ``test_tasks.py``).

Every run is deterministic in its item (its seeds are in it), so the three give the same results,
seed for seed. A run that raises stops the sweep with its error and its item. ``fn`` may live in
a script loaded by path (cpf_tools.doc_blocks.load_script) or in ``__main__``: it is then sent by
value, since a worker cannot import it by name.
"""
from __future__ import annotations

import importlib.util
import logging
import sys
import time

__all__ = ['run_tasks', 'TaskError', 'add_arguments', 'progress_line']

BAR = 24                                   # characters of the progress bar


class TaskError(RuntimeError):
    """A run raised: the message names its item and the error."""


def add_arguments(ap, workers: int = 2) -> None:
    """The sweeps' --workers and --scheduler (argparse)."""
    ap.add_argument('--workers', '--jobs', dest='workers', type=int, default=workers,
                    help=f'Dask worker processes of the LocalCluster started on this machine (default {workers}; '
                         '0: every run in this process, without Dask)')
    ap.add_argument('--scheduler', default=None, metavar='ADDRESS',
                    help='a running Dask scheduler (tcp://host:8786) to send the runs to, instead of a LocalCluster')


def progress_line(label: str, done: int, total: int, elapsed: float, what: str = '') -> str:
    """``[label] |#####-----| done/total, elapsed, ~left  what``."""
    full = BAR * done // max(total, 1)
    left = elapsed / done * (total - done) if done else float('nan')
    eta = f', ~{_clock(left)} left' if done and done < total else ''
    return f'[{label}] |{"#" * full}{"-" * (BAR - full)}| {done}/{total}, {_clock(elapsed)}{eta}' + \
        (f'  {what}' if what else '')


def _clock(s: float) -> str:
    s = int(round(s))
    return f'{s // 60}m{s % 60:02d}s' if s >= 60 else f'{s}s'


def _by_value(fn) -> None:
    """Send fn's module by value when a worker could not import it by its name."""
    mod = sys.modules.get(getattr(fn, '__module__', None) or '')
    if mod is None or mod.__name__ == '__main__':
        return                                 # cloudpickle sends __main__'s functions by value
    try:
        spec = importlib.util.find_spec(mod.__name__)
    except (ImportError, ValueError):
        spec = None
    if spec is None or spec.origin != getattr(mod, '__file__', None):
        import cloudpickle
        cloudpickle.register_pickle_by_value(mod)


def run_tasks(fn, items, workers: int = 2, scheduler: str | None = None, label: str = 'sweep',
              line=None, stream=None) -> list:
    """[fn(item) for item in items] (module doc). ``line(result)``: a short text for the progress
    line of each finished run."""
    items = list(items)
    stream = sys.stderr if stream is None else stream
    if workers < 0:
        raise ValueError(f'workers must be >= 0, not {workers}')
    t0 = time.monotonic()

    def report(done, result):
        print(progress_line(label, done, len(items), time.monotonic() - t0, line(result) if line else ''),
              file=stream, flush=True)

    if scheduler is None and workers == 0:
        out = []
        for k, item in enumerate(items):
            out.append(_call(fn, item))
            report(k + 1, out[-1])
        return out
    from dask.distributed import Client, LocalCluster, as_completed
    _by_value(fn)
    cluster = None
    if scheduler is None:
        # on this machine only; the scheduler's HTTP server on a free port (8787 may be another cluster's)
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host='127.0.0.1',
                               dashboard_address='127.0.0.1:0', silence_logs=logging.ERROR)
    try:
        with Client(scheduler if cluster is None else cluster) as client:
            futures = client.map(_call, [fn] * len(items), items, pure=False)
            index = {f.key: k for k, f in enumerate(futures)}
            out = [None] * len(items)
            for done, fut in enumerate(as_completed(futures), 1):
                out[index[fut.key]] = fut.result()
                report(done, out[index[fut.key]])
            return out
    finally:
        if cluster is not None:
            cluster.close()


def _call(fn, item):
    try:
        return fn(item)
    except Exception as e:                     # noqa: BLE001 - re-raised with its item named
        raise TaskError(f'the run of {item!r} failed: {type(e).__name__}: {e}') from e
