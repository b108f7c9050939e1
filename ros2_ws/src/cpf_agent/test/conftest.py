"""Import paths for these tests, also under --import-mode=importlib and without the colcon
install (system python3 -m pytest): this test folder (agent_refs), this package and its sibling
cpf_mission (pure modules only)."""
import os
import sys

_TEST = os.path.dirname(os.path.abspath(__file__))
_PKG = os.path.dirname(_TEST)
for _p in (os.path.join(os.path.dirname(_PKG), 'cpf_mission'), _PKG, _TEST):
    if os.path.isdir(_p) and _p not in sys.path:
        sys.path.insert(0, _p)
