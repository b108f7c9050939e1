"""cpf_core.throttle: what the nodes log of the engines' lines (pure)."""
from cpf_core.throttle import ERROR, INFO, WARNING, Throttle, log_lines


def test_log_lines_logs_each_severity_at_its_own_call_site_and_throttles_by_key():
    class Logger:
        def __init__(self):
            self.got = []

        def info(self, line):
            self.got.append(('info', line))

        def warning(self, line):
            self.got.append(('warning', line))

        def error(self, line):
            self.got.append(('error', line))
    now = [0.0]
    log, thr = Logger(), Throttle(5.0, clock=lambda: now[0])
    log_lines(log, thr, [(INFO, None, 'a'), (WARNING, 'k', 'b'), (WARNING, 'k', 'b'), (ERROR, None, 'c'),
                         (ERROR, 'k', 'd')])
    assert log.got == [('info', 'a'), ('warning', 'b'), ('error', 'c'), ('error', 'd')]
    now[0] = 6.0
    log_lines(log, thr, [(WARNING, 'k', 'b')])
    assert log.got[-1] == ('warning', 'b (+1 more since the last report)')
