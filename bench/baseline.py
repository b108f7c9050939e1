#!/usr/bin/env python3
"""The single-process closed loop (cpf_tools.single_process: sim + N agents, pure modules, no ROS)
as a benchmark: the same table, written to bench/results/single_process.json with the run's
provenance (bench/_common.run_info).

    python bench/baseline.py [--sizes 3,6,12,24] [--duration 10,4,3,2] [--repeats 2,1,1,1]

The options are single_process's (``python -m cpf_tools.measured_loop --help``). Asserts nothing.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile

import _common
from cpf_tools import measured_loop


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], add_help=False)
    ap.add_argument('--out', default='single_process.json')
    a, rest = ap.parse_known_args(argv)
    if '-h' in rest or '--help' in rest:
        print(__doc__)
        return measured_loop.main(['--help'])
    run = _common.run_info({'single_process_args': rest, 'out': a.out})
    fd, tmp = tempfile.mkstemp(prefix='cpf-baseline-', suffix='.json')
    os.close(fd)
    try:
        rc = measured_loop.main(rest + ['--out', tmp])
        with open(tmp) as f:
            data = json.load(f)
    finally:
        os.unlink(tmp)
    data.pop('machine', None)       # the provenance's machine and loads replace it
    print('wrote', _common.write_json(a.out, data, run))
    return rc


if __name__ == '__main__':
    sys.exit(main())
