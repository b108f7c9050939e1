"""CPU and memory of a process tree from /proc (no dependencies; Linux only).

``TreeSampler(root_pid)`` samples, every ``period`` s in a background thread, every descendant
of ``root_pid`` (found through the PPid field of /proc/<pid>/status): utime + stime from
/proc/<pid>/stat and VmRSS / VmHWM from /proc/<pid>/status. ``result()`` gives per process its
name (from the command line: sim, mission, uav<i>/agent, monitor, recorder, ...), the mean CPU
[% of one core] over the time it was seen, and the largest RSS seen and its peak (VmHWM) [MB].
"""
from __future__ import annotations

import os
import re
import threading
import time

TICK = os.sysconf('SC_CLK_TCK')


def _read(path):
    try:
        with open(path, 'rb') as f:
            return f.read()
    except OSError:
        return None


def children_map():
    """{ppid: [pid, ...]} of every process."""
    out = {}
    for d in os.listdir('/proc'):
        if not d.isdigit():
            continue
        st = _read(f'/proc/{d}/stat')
        if not st:
            continue
        try:
            rest = st[st.rindex(b')') + 2:].split()
            ppid = int(rest[1])
        except (ValueError, IndexError):
            continue
        out.setdefault(ppid, []).append(int(d))
    return out


def descendants(root):
    cm = children_map()
    out, todo = [], [root]
    while todo:
        p = todo.pop()
        for c in cm.get(p, []):
            out.append(c)
            todo.append(c)
    return out


def cpu_ticks(pid):
    st = _read(f'/proc/{pid}/stat')
    if not st:
        return None
    rest = st[st.rindex(b')') + 2:].split()
    return int(rest[11]) + int(rest[12])       # utime, stime (fields 14, 15)


def system_cpu():
    """The aggregate 'cpu' line of /proc/stat (user nice system idle iowait irq softirq steal ...)."""
    s = _read('/proc/stat')
    if not s:
        return None
    line = s.split(b'\n', 1)[0].split()
    return [int(x) for x in line[1:]]


def mem_kb(pid):
    s = _read(f'/proc/{pid}/status')
    if not s:
        return None, None
    rss = hwm = None
    for line in s.split(b'\n'):
        if line.startswith(b'VmRSS:'):
            rss = int(line.split()[1])
        elif line.startswith(b'VmHWM:'):
            hwm = int(line.split()[1])
    return rss, hwm


def _cpf_tool(args):
    """The cpf_tools tool a command line runs: its console script (lib/cpf_tools/NAME),
    or python -m cpf_tools.NAME; None otherwise."""
    for a in args[:3]:
        if a.startswith('cpf_tools.'):
            return a.split('.', 1)[1]
        if '/lib/cpf_tools/' in a:
            return os.path.basename(a)
    return None


def proc_name(pid):
    raw = _read(f'/proc/{pid}/cmdline')
    if not raw:
        return None
    args = [a.decode(errors='replace') for a in raw.split(b'\0') if a]
    if not args:
        return None
    joined = ' '.join(args)
    base = [os.path.basename(a) for a in args[:3]]
    tool = _cpf_tool(args)
    if tool == 'monitor':
        return 'monitor'
    if tool == 'record':
        return 'recorder'
    if any(a.endswith('record.sh') for a in args[:2]):
        return 'recorder.sh'
    if 'probe.py' in joined:
        return 'probe'
    if any(os.path.basename(a) in ('composed_agents', 'agents') for a in args[:2]) and '--ids' in args:
        return 'composed_agents'       # launch.sh --compose-agents (the executable was 'agents' before)
    m = re.search(r'uav_id:=(\d+)', joined)
    if m and ('agent' in base or any(a.endswith('/agent') for a in args[:2])):
        return f'uav{m.group(1)}/agent'
    for name in ('sim', 'mission'):
        if name in base or any(a.endswith(f'/{name}') for a in args[:2]):
            return name
    if base and base[0] in ('setsid', 'sleep', 'timeout'):
        return None
    if base and base[0] in ('bash', 'sh'):
        return 'shell:' + (base[1] if len(base) > 1 else '')
    return base[0] if base else None


class TreeSampler:
    def __init__(self, root_pid, period=0.5, extra_pids=()):
        self.root = root_pid
        self.period = period
        self.extra = list(extra_pids)
        self.seen = {}          # pid -> dict(name, series [(t, ticks)], rss_max, hwm [kB])
        self.sys_series = []    # (t, /proc/stat cpu fields)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def start(self):
        self._thread.start()
        return self

    def stop(self):
        self._stop.set()
        self._thread.join(timeout=5)
        return self

    def sample(self):
        now = time.monotonic()
        st = system_cpu()
        if st:
            self.sys_series.append((now, st))
        for pid in descendants(self.root) + self.extra:
            ticks = cpu_ticks(pid)
            if ticks is None:
                continue
            rss, hwm = mem_kb(pid)
            e = self.seen.get(pid)
            if e is None or e['name'].startswith('shell:'):
                name = proc_name(pid)      # a forked shell may exec the node later: name it again
                if name is None:
                    continue
                if e is None:
                    e = self.seen[pid] = {'name': name, 'series': [], 'rss_max': 0, 'hwm': 0}
                e['name'] = name
            e['series'].append((now, ticks))
            e['rss_max'] = max(e['rss_max'], rss or 0)
            e['hwm'] = max(e['hwm'], hwm or 0)

    def _loop(self):
        while not self._stop.is_set():
            self.sample()
            self._stop.wait(self.period)

    def system(self, window=None):
        """Machine-wide CPU over the window: busy, idle and steal [% of all CPUs]; steal is the
        time the hypervisor gave our virtual CPUs to someone else."""
        ser = self.sys_series
        if window is not None:
            ser = [x for x in ser if window[0] <= x[0] <= window[1]] or ser
        if len(ser) < 2:
            return {}
        a, b = ser[0][1], ser[-1][1]
        d = [y - x for x, y in zip(a, b)]
        total = sum(d[:8]) or 1
        idle = d[3] + d[4]
        steal = d[7] if len(d) > 7 else 0
        return {'busy_percent': round(100.0 * (total - idle - steal) / total, 1),
                'idle_percent': round(100.0 * idle / total, 1), 'steal_percent': round(100.0 * steal / total, 1)}

    ROLES = re.compile(r'^(sim|mission|uav\d+/agent|monitor|recorder|recorder\.sh|probe|composed_agents)$')

    def result(self, window=None, all_processes=False):
        """[{name, pid, cpu_percent, cpu_s, seen_s, rss_mb, peak_rss_mb}] sorted by name.
        ``window`` = (t_from, t_to) [time.monotonic() s]: CPU over the samples inside it only
        (e.g. the stepping phase, without start-up); otherwise over the whole time seen."""
        out = []
        for pid, e in self.seen.items():
            if not all_processes and not self.ROLES.match(e['name']):
                continue                   # setup.sh's build, shells, helpers
            ser = e['series']
            if window is not None:
                ser = [x for x in ser if window[0] <= x[0] <= window[1]] or ser[-1:]
            dt = ser[-1][0] - ser[0][0]
            dticks = ser[-1][1] - ser[0][1]
            out.append({'name': e['name'], 'pid': pid,
                        'cpu_percent': round(100.0 * dticks / TICK / dt, 1) if dt > 0.2 else None,
                        'cpu_s': round(dticks / TICK, 2), 'seen_s': round(dt, 2),
                        'rss_mb': round(e['rss_max'] / 1024.0, 1), 'peak_rss_mb': round(e['hwm'] / 1024.0, 1)})
        return sorted(out, key=lambda r: (_order(r['name']), r['name']))


def _order(name):
    if name == 'sim':
        return (0, 0)
    if name == 'mission':
        return (1, 0)
    m = re.match(r'uav(\d+)/agent', name)
    if m:
        return (2, int(m.group(1)))
    return (3, 0)
