"""The installed package: typing files, public names, docstrings and their examples."""

import ast
import doctest
from pathlib import Path

import numpy as np

import upright

PUBLIC_CALLABLES = [
    "dlqr", "lqr", "dare", "care", "c2d", "check_gain", "GainCheck", "kalman_gain", "KalmanGains", "Kalman", "Safety",
    "dlqe", "ss",
]


def _package_dir():
    return Path(upright.__file__).parent


def test_typing_files_ship_with_the_package():
    d = _package_dir()
    assert (d / "py.typed").is_file()
    assert (d / "_upright.pyi").is_file()


def test_public_names():
    for name in upright.__all__:
        assert hasattr(upright, name), name
    assert upright.__version__.count(".") == 2


def test_every_public_callable_has_a_docstring_with_an_example():
    for name in PUBLIC_CALLABLES:
        doc = getattr(upright, name).__doc__
        assert doc and ">>>" in doc, name


def _run_examples(text, name):
    parser = doctest.DocTestParser()
    test = parser.get_doctest(text, {"upright": upright, "np": np}, name, name, 0)
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
    runner.run(test)
    return runner.summarize(verbose=False)


def test_runtime_docstring_examples_pass():
    tried = 0
    for name in PUBLIC_CALLABLES:
        result = _run_examples(getattr(upright, name).__doc__, name)
        assert result.failed == 0, name
        tried += result.attempted
    result = _run_examples(upright.__doc__, "upright")
    assert result.failed == 0
    assert tried + result.attempted >= 15


def test_stub_docstring_examples_pass_and_cover_the_module():
    stub = ast.parse((_package_dir() / "_upright.pyi").read_text())
    documented = set()
    tried = 0
    for node in stub.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            documented.add(node.name)
            doc = ast.get_docstring(node) or ""
            result = _run_examples(doc, node.name)
            assert result.failed == 0, node.name
            tried += result.attempted
    assert tried >= 15
    # Every runtime name is described in the stub, or in the package's own Python modules.
    for source in ("_systems.py", "_design.py"):
        tree = ast.parse((_package_dir() / source).read_text())
        documented |= {n.name for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    assert set(PUBLIC_CALLABLES) <= documented
    names = documented | {
        t.id for n in stub.body if isinstance(n, (ast.AnnAssign,)) for t in [n.target] if isinstance(t, ast.Name)
    }
    missing = [n for n in upright.__all__ if n not in names and n != "__version__"]
    assert missing == []


def test_readme_example_runs():
    import re

    readme = Path(__file__).resolve().parents[1] / "README.md"
    code = re.search(r"## Example\n\n```python\n(.*?)```", readme.read_text(), re.S).group(1)
    namespace = {}
    exec(compile(code, str(readme), "exec"), namespace)
    assert namespace["g"].stable is False and namespace["enable"] is True
    assert np.all(np.abs(namespace["out"]) <= 2.0)


SUBMODULES = {
    "sim": ["Robot", "Bbot", "Doggo", "sweep", "grid", "Sweep"],
    "sysid": ["identify", "Report"],
    "log": ["read", "metadata"],
}
SUBMODULE_EXAMPLES = {"sim": ["Bbot", "Doggo", "sweep", "grid"], "sysid": ["identify", "Report"], "log": ["read", "metadata"]}


def test_submodules_ship_with_stubs_and_documented_names():
    import importlib

    for area, names in SUBMODULES.items():
        module = importlib.import_module(f"upright.{area}")
        assert getattr(upright, area) is module
        assert sorted(module.__all__) == sorted(names)
        stub = ast.parse((_package_dir() / f"{area}.pyi").read_text())
        documented = {n.name for n in stub.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
        assert set(names) <= documented, area
        assert module.__doc__ and ">>>" in module.__doc__, area


def test_submodule_docstring_and_stub_examples_pass():
    import importlib

    tried = 0
    for area, names in SUBMODULE_EXAMPLES.items():
        module = importlib.import_module(f"upright.{area}")
        result = _run_examples(module.__doc__, f"upright.{area}")
        assert result.failed == 0, area
        tried += result.attempted
        for name in names:
            doc = getattr(module, name).__doc__
            assert doc and ">>>" in doc, f"{area}.{name}"
            result = _run_examples(doc, f"{area}.{name}")
            assert result.failed == 0, f"{area}.{name}"
            tried += result.attempted
        stub = ast.parse((_package_dir() / f"{area}.pyi").read_text())
        for node in ast.walk(stub):
            if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
                result = _run_examples(ast.get_docstring(node) or "", f"{area}.pyi:{node.name}")
                assert result.failed == 0, f"{area}.pyi:{node.name}"
                tried += result.attempted
    assert tried >= 40


def test_readme_notebook_example_runs():
    import re

    readme = Path(__file__).resolve().parents[1] / "README.md"
    code = re.search(r"## Notebook: [^\n]*\n\n```python\n(.*?)```", readme.read_text(), re.S).group(1)
    namespace = {}
    exec(compile(code, str(readme), "exec"), namespace)
    after, report = namespace["after"], namespace["report"]
    assert np.max(np.abs(after["state"][:, 2])) < 0.15
    # The unannounced deadband keeps the command from settling (crates/sim/tests/doggo_balance.rs).
    assert np.sqrt(np.mean(after["requested"][-200:, 0] ** 2)) > 0.0241
    assert report.effects[0]["kind"] == "deadband"
    assert abs(report.effects[0]["parameters"]["width"] - 0.05) < 0.01
    assert namespace["html"].lstrip().lower().startswith("<!doctype html")
