#!/usr/bin/env python3
"""scripts/plot.py BAG [options]: the same as scripts/plot.sh (which enters the project's
environment and runs cpf_tools.plot), for any Python, e.g. `.venv/bin/python scripts/plot.py BAG`."""
import os
import sys

if __name__ == '__main__':
    sh = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'plot.sh')
    os.execvp('bash', ['bash', sh] + sys.argv[1:])
