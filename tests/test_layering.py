"""The direction of imports (DESIGN.md §2): the physics core and ``estimators`` load without
gymnasium or the env layer, torch loads only with ``estimators.learned.models``, and no module
imports another module's private names."""

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CORE_AND_ESTIMATORS = ("railenv", "railenv.vehicles", "railenv.track",
                       "railenv.standards.en13848", "railenv.recording_io", "estimators.oma",
                       "estimators.track", "estimators.learned", "estimators.learned.dataset",
                       "estimators.placement", "estimators.screening", "estimators.metrics")


def _loaded_after(statement: str) -> set[str]:
    """Top-level names of the modules a fresh interpreter holds after ``statement``."""
    code = (f"import sys, json\n{statement}\n"
            "print(json.dumps(sorted({m for m in sys.modules})))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT).stdout
    return set(json.loads(out))


@pytest.mark.parametrize("module", CORE_AND_ESTIMATORS)
def test_core_and_estimators_import_without_gymnasium_or_the_env_layer(module):
    loaded = _loaded_after(f"import {module}")
    assert "gymnasium" not in loaded, module
    assert not {m for m in loaded if m == "railenv.envs" or m.startswith("railenv.envs.")}
    assert "torch" not in loaded, module
    assert "matplotlib" not in loaded, module


def test_torch_loads_only_with_the_learned_models():
    loaded = _loaded_after("import estimators.learned.models")
    assert "torch" in loaded and "gymnasium" not in loaded


def test_import_railenv_envs_registers_and_the_module_prefix_form_works():
    code = ("import gymnasium as gym\n"
            "assert 'railenv/SensorLayout-v0' not in gym.registry\n"
            "env = gym.make('railenv.envs:railenv/SensorLayout-v0', vehicle='6dof')\n"
            "import railenv\n"
            "assert set(railenv.ENV_IDS) <= set(gym.registry)\n")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def _imports(path: Path):
    """(module imported, names) of every import statement of a source file."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            yield node.module, [a.name for a in node.names]
        elif isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, []


def _sources(*packages: str):
    for package in packages:
        yield from sorted((ROOT / package).rglob("*.py"))


def test_estimators_never_import_the_env_layer():
    offenders = [(str(p.relative_to(ROOT)), module) for p in _sources("estimators")
                 for module, _ in _imports(p)
                 if module == "railenv.envs" or module.startswith("railenv.envs.")]
    assert not offenders


#: Imports gymnasium inside ``register_envs`` only, which ``railenv.envs`` calls (the fresh-
#: interpreter tests above show that ``import railenv`` does not load gymnasium).
REGISTRATION = ROOT / "railenv" / "_registration.py"


def test_the_physics_core_never_imports_estimators_gymnasium_or_torch():
    core = [p for p in _sources("railenv")
            if "envs" not in p.relative_to(ROOT).parts and p != REGISTRATION]
    offenders = [(str(p.relative_to(ROOT)), module) for p in core
                 for module, _ in _imports(p)
                 if module.split(".")[0] in ("estimators", "gymnasium", "torch", "experiments")
                 or module.startswith("railenv.envs")]
    assert not offenders


def test_no_private_names_imported_across_modules():
    offenders = [(str(p.relative_to(ROOT)), module, name)
                 for p in _sources("railenv", "estimators", "experiments", "tests", "benchmarks")
                 for module, names in _imports(p) for name in names
                 if name.startswith("_") and not name.startswith("__")]
    assert not offenders
