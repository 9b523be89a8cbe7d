"""The one-way dependencies of the project (docs/style: gustwind stands alone)."""
import ast
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
FORBIDDEN_IN_GUSTWIND = {"ray", "torch", "mlflow"}


def _imported_top_level_modules(package: str) -> dict[str, set[str]]:
    found = {}
    for path in (ROOT / package).rglob("*.py"):
        tree = ast.parse(path.read_text(), filename=str(path))
        names = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names.add(node.module.split(".")[0])
        found[str(path.relative_to(ROOT))] = names
    return found


def test_gustwind_source_never_imports_ray_torch_or_mlflow():
    offenders = {
        path: sorted(names & FORBIDDEN_IN_GUSTWIND)
        for path, names in _imported_top_level_modules("gustwind").items()
        if names & FORBIDDEN_IN_GUSTWIND
    }
    assert offenders == {}


def test_importing_gustwind_loads_no_ray_torch_or_mlflow():
    code = (
        "import sys, gustwind, gustwind.info_keys\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in {'ray', 'torch', 'mlflow'})\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_algos_never_import_gustwind_physics():
    """algos may read gustwind.info_keys (pure constants), never the env or PyBullet."""
    offenders = {}
    for path, names in _imported_top_level_modules("algos").items():
        if "pybullet" in names:
            offenders[path] = "pybullet"
        source = (ROOT / path).read_text()
        for line in source.splitlines():
            stripped = line.strip()
            if stripped.startswith(("import gustwind", "from gustwind")) and "info_keys" not in stripped:
                offenders[path] = stripped
    assert offenders == {}


def test_installing_the_env_alone_pulls_no_training_stack():
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    core = " ".join(project["dependencies"]).lower()
    for heavy in ("ray", "torch", "mlflow"):
        assert heavy not in core, heavy
    train = " ".join(project["optional-dependencies"]["train"]).lower()
    for heavy in ("ray", "torch", "mlflow"):
        assert heavy in train, heavy


def test_the_bare_package_installs_and_runs_the_env_in_a_fresh_venv(tmp_path):
    """`pip install gustwind` (no extras) into a fresh venv: gym.make and a short rollout work,
    and neither Ray, torch nor MLflow was installed."""
    venv = tmp_path / "bare"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=120)
    py = str(venv / "bin" / "python")
    out = subprocess.run([py, "-m", "pip", "install", "-q", str(ROOT)], capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    code = (
        "import gymnasium as gym, gustwind, importlib.util\n"
        "env = gym.make('gustwind/GustyBiped-v0', wind_level=3)\n"
        "obs, info = env.reset(seed=0)\n"
        "for _ in range(20):\n"
        "    obs, r, term, trunc, info = env.step(env.action_space.sample())\n"
        "    if term or trunc: obs, info = env.reset()\n"
        "print('ok', obs.shape, [m for m in ('ray', 'torch', 'mlflow') if importlib.util.find_spec(m)])\n"
    )
    run = subprocess.run([py, "-c", code], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.strip() == "ok (44,) []"


def _module_imports(package: str) -> dict[str, set[str]]:
    """Module -> the modules of ``package`` it imports, at any depth of its code (a lazy
    import inside a function counts: it is a dependency all the same)."""
    modules = {}
    for path in (ROOT / package).rglob("*.py"):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        modules[".".join(parts)] = path
    edges: dict[str, set[str]] = {}
    for name, path in modules.items():
        found = set()
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                targets = [node.module] + [f"{node.module}.{alias.name}" for alias in node.names]
            else:
                continue
            for target in targets:
                while target and target not in modules:
                    target = target.rpartition(".")[0]
                if target and target != name:
                    found.add(target)
                    # Importing a.b.c imports the package a.b first, unless from inside it.
                    parent = target.rpartition(".")[0]
                    while parent in modules and not name.startswith(parent + "."):
                        found.add(parent)
                        parent = parent.rpartition(".")[0]
        edges[name] = found - {name}
    return edges


def test_no_import_cycle_in_gustrun_or_algos():
    """Two modules that import each other, even lazily, are one module in two files or a
    missing third home (docs/style.md): the import graph has no cycle."""
    for package in ("gustrun", "algos"):
        edges = _module_imports(package)
        state: dict[str, int] = {}
        cycles = []

        def visit(node, stack):
            state[node] = 1
            for nxt in sorted(edges.get(node, ())):
                if state.get(nxt) == 1:
                    cycles.append(stack[stack.index(nxt):] + [nxt])
                elif nxt not in state:
                    visit(nxt, stack + [nxt])
            state[node] = 2

        for start in sorted(edges):
            if start not in state:
                visit(start, [start])
        assert cycles == [], " ; ".join(" -> ".join(c) for c in cycles)


def test_every_import_points_down_the_floors():
    """gustwind <- algos <- gustrun (docs/architecture.md): no floor imports one above it."""
    above = {"gustwind": {"algos", "gustrun"}, "algos": {"gustrun"}}
    offenders = {
        path: sorted(names & above[package])
        for package in above
        for path, names in _imported_top_level_modules(package).items()
        if names & above[package]
    }
    assert offenders == {}
