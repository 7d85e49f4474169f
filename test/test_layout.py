"""The layout the README documents, and an import graph that keeps production code free
of simulation and test code (ROS-free and fast: modules are parsed with `ast`, never
imported).

- `ls src/` is the set of packages the README names, each with a package.xml of its name.
- Every package is either production or one of hcs_msgs, hcs_plant_sim, hcs_sim_tools.
- Production packages (hcs_common, hcs_can without hcs_can.sim, hcs_drivers,
  hcs_controller, hcs_ga_tuner, hcs_bag, hcs_cli) never import, directly or through other
  modules of the tree, hcs_sim_tools, hcs_can.sim, a test module or hcs_plant_sim's node
  and emulated devices. hcs_ga_tuner may use hcs_plant_sim's physics core (its model);
  the other production packages do not import hcs_plant_sim at all.
Every import statement counts, also one inside a function or under a condition.
"""
from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / 'src'

# hcs_cli, the operator's console command, is held to the production rules too
PRODUCTION = ('hcs_common', 'hcs_can', 'hcs_drivers', 'hcs_controller', 'hcs_ga_tuner', 'hcs_bag',
              'hcs_cli', 'hcs_live')
OTHER_PACKAGES = ('hcs_msgs', 'hcs_plant_sim', 'hcs_sim_tools')  # interfaces, simulation
NOT_PRODUCTION = ('hcs_can.sim',)                  # simulation-only parts of a production package
SIMULATION = ('hcs_sim_tools', 'hcs_can.sim')
PLANT_SIM_SHELL = ('hcs_plant_sim.node', 'hcs_plant_sim.devices')
MAY_USE_PLANT_CORE = ('hcs_ga_tuner',)


def _within(module: str, prefixes) -> bool:
    return any(module == p or module.startswith(p + '.') for p in prefixes)


def _module_files() -> dict[str, Path]:
    """Dotted module name -> file, for every package module under src/<pkg>/<pkg>/."""
    out = {}
    for pkg_dir in sorted(p for p in SRC.iterdir() if p.is_dir()):
        code = pkg_dir / pkg_dir.name
        for f in sorted(code.rglob('*.py')) if code.is_dir() else ():
            parts = list(f.relative_to(pkg_dir).with_suffix('').parts)
            if parts[-1] == '__init__':
                parts.pop()
            out['.'.join(parts)] = f
    return out


def _test_files() -> list[Path]:
    return sorted([*SRC.glob('*/test/**/*.py'), *(ROOT / 'test').glob('**/*.py')])


def _imports(text: str, filename: str, module: str) -> list[tuple[int, str]]:
    """(line, imported module) for every import in a module's source; `from a import b`
    yields both a and a.b (b may be a module). Relative imports resolve against `module`."""
    tree = ast.parse(text, filename=filename)
    is_pkg = Path(filename).name == '__init__.py'
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ''
            if node.level:
                parent = module.split('.')
                parent = parent if is_pkg else parent[:-1]
                parent = parent[:len(parent) - (node.level - 1)]
                base = '.'.join([*parent, base] if base else parent)
            out.append((node.lineno, base))
            out += [(node.lineno, f'{base}.{a.name}') for a in node.names if a.name != '*']
    return out


def _parents(module: str) -> list[str]:
    """Importing a.b.c runs a/__init__, a/b/__init__ and a/b/c."""
    parts = module.split('.')
    return ['.'.join(parts[:i]) for i in range(1, len(parts) + 1)]


def _graph():
    files = _module_files()
    edges = {}
    for mod, f in files.items():
        deps = []
        for line, name in _imports(f.read_text(), str(f), mod):
            for m in _parents(name):
                # `from a import b`: a.b is a module only if the tree has that file
                if m == name and m not in files and '.' in m and m.rsplit('.', 1)[0] in files:
                    continue
                deps.append((line, m))
        edges[mod] = deps
    return files, edges


def _test_module_names() -> set[str]:
    return {f.stem for f in _test_files() if f.stem != '__init__'}


def _forbidden_for(importer: str, imported: str, test_names: set[str]) -> str | None:
    """Why `importer` (a production module) may not import `imported`, or None."""
    if _within(imported, SIMULATION):
        return 'simulation-only code'
    top = imported.split('.')[0]
    if top in test_names or top == 'conftest' or top.startswith('test_'):
        return 'a test module'
    if _within(imported, ('hcs_plant_sim',)):
        if not _within(importer, MAY_USE_PLANT_CORE):
            return 'the plant simulator (only hcs_ga_tuner may use its physics core)'
        if _within(imported, PLANT_SIM_SHELL):
            return "the plant simulator's node / emulated devices (not its physics core)"
    return None


def _production(module: str) -> bool:
    return _within(module, PRODUCTION) and not _within(module, NOT_PRODUCTION)


def import_violations() -> list[str]:
    """One line per production module that reaches a forbidden module, with the chain."""
    files, edges = _graph()
    test_names = _test_module_names()
    found = []
    for start in sorted(m for m in files if _production(m)):
        # breadth-first through the tree's own modules; the chain names every step
        seen = {start: None}
        queue = [start]
        while queue:
            mod = queue.pop(0)
            for line, dep in edges.get(mod, ()):
                if dep in seen:
                    continue
                why = _forbidden_for(start, dep, test_names)
                if why:
                    chain, m = [], mod
                    while m is not None:
                        chain.append(m)
                        m = seen[m]
                    via = ' -> '.join(reversed(chain))
                    found.append(f'{files[start].relative_to(ROOT)} imports {dep} ({why}), '
                                 f'at {files[mod].relative_to(ROOT)}:{line}'
                                 + (f' via {via}' if len(chain) > 1 else ''))
                    seen[dep] = mod
                    continue
                seen[dep] = mod
                if dep in files:
                    queue.append(dep)
    return found


def test_production_code_never_imports_simulation_or_test_code():
    found = import_violations()
    assert not found, 'forbidden imports:\n  ' + '\n  '.join(found)


def test_the_checker_sees_forbidden_imports():
    test_names = _test_module_names()
    assert _forbidden_for('hcs_can.bus', 'hcs_can.sim.batch_send', test_names)
    assert _forbidden_for('hcs_drivers.nodes.servo_driver', 'hcs_sim_tools.graph', test_names)
    assert _forbidden_for('hcs_controller.law', 'hcs_plant_sim.plant', test_names)
    assert _forbidden_for('hcs_ga_tuner.objective', 'hcs_plant_sim.devices', test_names)
    assert _forbidden_for('hcs_bag.report', 'plant_test_helpers', test_names)
    assert _forbidden_for('hcs_ga_tuner.objective', 'hcs_plant_sim.closed_loop', test_names) is None
    assert _forbidden_for('hcs_can.bus', 'hcs_can.codec', test_names) is None
    assert not _production('hcs_can.sim.server') and _production('hcs_can.codec')
    # relative imports resolve to the package's modules
    found = {m for _, m in _imports('from .sim import batch_send\nfrom . import codec\n',
                                    'hcs_can/bus.py', 'hcs_can.bus')}
    assert {'hcs_can.sim', 'hcs_can.sim.batch_send', 'hcs_can.codec'} <= found
    found = {m for _, m in _imports('from .server import main\n', 'hcs_can/sim/__init__.py',
                                    'hcs_can.sim')}
    assert 'hcs_can.sim.server' in found


def test_src_holds_the_documented_packages_each_with_its_package_xml():
    present = {p.name for p in SRC.iterdir() if p.is_dir() and not p.name.startswith('.')}
    documented = set(re.findall(r'\b(hcs_[a-z_]*[a-z])\b', (ROOT / 'README.md').read_text()))
    assert present == documented, (f'ls src/ {sorted(present)} is not the package set README.md '
                                   f'names {sorted(documented)}')
    for name in sorted(present):
        xml = SRC / name / 'package.xml'
        assert xml.is_file(), f'src/{name} has no package.xml'
        m = re.search(r'<name>\s*([^<\s]+)\s*</name>', xml.read_text())
        assert m and m.group(1) == name, f'src/{name}/package.xml names {m and m.group(1)!r}'
        assert name in PRODUCTION + OTHER_PACKAGES, (
            f'src/{name} is new to test/test_layout.py: add it to PRODUCTION (the import rules '
            'apply) or to OTHER_PACKAGES (interfaces, simulation)')
        if (SRC / name / 'setup.py').is_file():
            assert (SRC / name / name / '__init__.py').is_file(), f'src/{name}/{name}/__init__.py missing'
