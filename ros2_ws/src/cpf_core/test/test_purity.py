"""The pure modules import no ROS: neither rclpy nor any message package.

Which modules are pure is written once, in the module map of docs/architecture.md (its "pure"
column); this test enumerates the modules of every Python package of the workspace with pkgutil,
checks that the map lists exactly those modules, and imports each pure one (and each package's
__init__, but cpf_core.ros) in a fresh interpreter, so that another test's imports cannot hide
one. A new module is therefore covered as soon as it exists: it must appear in the map, and if the
map calls it pure, it is imported here. Every module of cpf_core outside cpf_core.ros is pure."""
import importlib.util
import pathlib
import pkgutil
import re
import subprocess
import sys

import pytest

pytestmark = pytest.mark.system

PACKAGES = ('cpf_core', 'cpf_sim', 'cpf_agent', 'cpf_mission', 'cpf_tools')
ROS = ('rclpy', 'rcl_interfaces', 'cpf_msgs', 'std_msgs', 'geometry_msgs', 'rosgraph_msgs',
       'visualization_msgs', 'builtin_interfaces')
ARCHITECTURE = pathlib.Path(__file__).resolve().parents[4] / 'docs' / 'architecture.md'


def enumerate_modules():
    """{dotted name: is a package} for every module of the workspace's Python packages, found on
    disk with pkgutil (nothing is imported)."""
    found = {}
    for pkg in PACKAGES:
        spec = importlib.util.find_spec(pkg)
        assert spec is not None and spec.submodule_search_locations, f'{pkg} is not importable'
        found[pkg] = True
        for info in pkgutil.walk_packages(spec.submodule_search_locations, prefix=pkg + '.'):
            found[info.name] = info.ispkg
    return found


def module_map():
    """{dotted name: pure} from the rows `| \\`pkg/a/b.py\\` | yes/no | ... |` of the module map."""
    text = ARCHITECTURE.read_text(encoding='utf-8')
    section = text.split('\n## Module map', 1)[1].split('\n## ', 1)[0]
    rows = re.findall(r'^\| `([\w/]+)\.py` \| (yes|no) \|', section, flags=re.M)
    return {path.replace('/', '.'): pure == 'yes' for path, pure in rows}


MODULES = enumerate_modules()
MAP = module_map()
PURE = sorted([m for m, ispkg in MODULES.items() if ispkg and not m.startswith('cpf_core.ros')]
              + [m for m, pure in MAP.items() if pure])


def test_the_map_lists_every_module_and_only_existing_ones():
    modules = {m for m, ispkg in MODULES.items() if not ispkg}
    assert sorted(modules - set(MAP)) == [], f'modules missing from the module map of {ARCHITECTURE}'
    assert sorted(set(MAP) - modules) == [], f'rows of the module map of {ARCHITECTURE} name no module'


def test_the_core_is_pure_but_its_ros_side():
    for m, pure in MAP.items():
        if m.startswith('cpf_core.'):
            assert pure == (not m.startswith('cpf_core.ros.')), m


def test_enumeration_sees_the_known_modules():
    # a guard against an enumeration that finds nothing: these exist and are pure
    for m in ('cpf_core.comm', 'cpf_core.disturbance', 'cpf_core.scenario', 'cpf_agent.protocol', 'cpf_agent.runtime',
              'cpf_agent.params', 'cpf_sim.protocol', 'cpf_sim.engine', 'cpf_tools.single_process',
              'cpf_tools.measured_loop'):
        assert m in PURE, m


@pytest.mark.parametrize('module', PURE)
def test_pure_module_imports_no_ros(module):
    code = (f'import sys, importlib; importlib.import_module({module!r}); '
            f'print(sorted(m for m in sys.modules if m.split(".")[0] in {ROS!r}))')
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == '[]', f'{module} imports {r.stdout.strip()}'


def test_the_ros_side_is_marked():
    import cpf_core.ros
    assert 'only part of cpf_core that imports rclpy' in cpf_core.ros.__doc__
