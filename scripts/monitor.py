#!/usr/bin/env python3
"""scripts/monitor.py --uavs N ...: the `monitor` console script of cpf_tools (cpf_tools.monitor),
for launch.sh until it starts that directly. Needs the project's environment (scripts/env.sh)."""
import sys

from cpf_tools.monitor import main

if __name__ == '__main__':
    sys.exit(main())
