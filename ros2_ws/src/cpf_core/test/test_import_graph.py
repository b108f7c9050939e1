"""No import cycle in cpf_core: the graph of its modules' imports (read with ast from the sources,
the imports inside functions included, nothing imported) has no cycle.

A cycle (comm.py imported scenario.py inside CommSettings.paper while scenario.py imports comm.py)
works only as long as the import inside the function runs late enough; cpf_core.builtin holds what
both need. tests/test_imports.py imports every module of the workspace in a fresh interpreter."""
import ast
import importlib.util
import pathlib

PACKAGE = 'cpf_core'


def module_files(package: str) -> dict:
    """{dotted module name: path} of every module of the package (its sources on disk)."""
    spec = importlib.util.find_spec(package)
    assert spec is not None and spec.submodule_search_locations, f'{package} is not importable'
    root = pathlib.Path(list(spec.submodule_search_locations)[0])
    out = {}
    for path in sorted(root.rglob('*.py')):
        parts = list(path.relative_to(root.parent).with_suffix('').parts)
        if parts[-1] == '__init__':
            parts.pop()
        out['.'.join(parts)] = path
    return out


def imports_of(name: str, path: pathlib.Path, modules) -> set:
    """The modules of ``modules`` that the module ``name`` imports anywhere in its source
    (``import a.b``, ``from . import b``, ``from .a import b``, relative or absolute)."""
    package = name.split('.') if path.name == '__init__.py' else name.split('.')[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'), str(path))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ''
            if node.level:
                base = '.'.join(package[:len(package) - node.level + 1] + ([node.module] if node.module else []))
            targets = [base] + [f'{base}.{a.name}' for a in node.names]
        else:
            continue
        for t in targets:
            while t and t not in modules:        # `import cpf_core.ros.qos` imports cpf_core.ros.qos
                t = t.rpartition('.')[0]
            if t and t != name:
                found.add(t)
    return found


def import_graph(package: str) -> dict:
    files = module_files(package)
    return {name: imports_of(name, path, files) for name, path in files.items()}


def find_cycle(graph: dict) -> list:
    """A cycle [a, b, ..., a] of the directed graph {node: successors}, or [] if there is none."""
    state, stack = {}, []

    def visit(n):
        state[n] = 'open'
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if state.get(m) == 'open':
                return stack[stack.index(m):] + [m]
            if m not in state:
                cycle = visit(m)
                if cycle:
                    return cycle
        state[n] = 'done'
        stack.pop()
        return []

    for n in sorted(graph):
        if n not in state:
            cycle = visit(n)
            if cycle:
                return cycle
    return []


def test_the_walk_sees_the_imports():
    g = import_graph(PACKAGE)
    assert {'cpf_core.comm', 'cpf_core.scenario', 'cpf_core.ros.qos', 'cpf_core.builtin'} <= set(g)
    assert {'cpf_core.comm', 'cpf_core.builtin', 'cpf_core.paths'} <= g['cpf_core.scenario']   # paths: in a function
    assert 'cpf_core.comm' in g['cpf_core.ros.qos']                                            # absolute
    assert g['cpf_core.builtin'] == set()


def test_find_cycle_finds_one():
    assert find_cycle({'a': {'b'}, 'b': {'c'}, 'c': {'a'}, 'd': set()}) == ['a', 'b', 'c', 'a']
    assert find_cycle({'a': {'b'}, 'b': set(), 'c': {'a', 'b'}}) == []


def test_cpf_core_has_no_import_cycle():
    cycle = find_cycle(import_graph(PACKAGE))
    assert cycle == [], 'import cycle in cpf_core: ' + ' -> '.join(cycle)
