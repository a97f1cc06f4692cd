"""The package as a user meets it: docstrings and type stubs for every public name, the
the guide's Python example (docs/guide.md), the example script, and `cmake --install` into a virtual
environment."""
import ast
import inspect
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import gradcomp
from conftest import BUILD, SOURCE, cli

STUB = Path(gradcomp.__file__).with_name("__init__.pyi")


def stub_tree():
    return ast.parse(STUB.read_text())


def test_every_public_name_has_a_docstring():
    for name in gradcomp.__all__:
        obj = getattr(gradcomp, name)
        if name == "__version__":
            continue
        assert inspect.getdoc(obj), name


def test_the_stubs_declare_every_public_name_with_the_runtime_signature():
    tree = stub_tree()
    declared = {n.name: n for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    declared.update({t.id: n for n in tree.body if isinstance(n, ast.AnnAssign) for t in [n.target]})
    for name in gradcomp.__all__:
        assert name in declared, f"{name} missing from {STUB.name}"
        obj = getattr(gradcomp, name)
        node = declared[name]
        if isinstance(node, ast.FunctionDef):
            stub_args = [a.arg for a in node.args.args + node.args.kwonlyargs]
            assert stub_args == list(inspect.signature(obj).parameters), name
        if isinstance(node, ast.ClassDef) and name in ("Recording", "Calibration"):
            stub_members = {m.name for m in node.body if isinstance(m, ast.FunctionDef)}
            runtime = {m for m in dir(obj) if not m.startswith("_")}
            assert runtime <= stub_members, (name, runtime - stub_members)


def readme_python_block():
    text = (SOURCE / "docs" / "guide.md").read_text()
    section = text[text.index("## From Python"):]
    section = section[:section.index("\n## ", 4)]
    blocks = re.findall(r"```python\n(.*?)```", section, re.S)
    assert blocks, "docs/guide.md 'From Python' has no python block"
    return blocks[0]


def python_blocks(path, heading):
    text = (SOURCE / path).read_text()
    section = text[text.index(heading):]
    section = section[:section.index("\n## ", 4)]
    blocks = re.findall(r"```python\n(.*?)```", section, re.S)
    assert blocks, f"{path} '{heading}' has no python block"
    return blocks[0]


def test_the_readme_tolles_lawson_example_prints_what_it_says(tmp_path):
    (tmp_path / "tests").symlink_to(SOURCE / "tests")
    env = {**os.environ, "PYTHONPATH": str(Path(gradcomp.__file__).resolve().parents[1])}
    r = subprocess.run([sys.executable, "-c", python_blocks("README.md", "## From Python")], cwd=tmp_path,
                       capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    # What the README says it prints, and what the command prints for the same file.
    assert "960 rows fitted, rank 18 of 18, F = 1.79652 nT^2 (rms 0.04326 nT), condition number 5875" in r.stdout
    assert "identical coefficients: True" in r.stdout
    line = cli("calibrate", SOURCE / "tests/data/magnav/test_data_TL.mat", "--map", "magnav-tl", "--model",
               "tolles-lawson", "--estimator", "lls", "--set", "ridge=1e-3", "--out", "c.json",
               cwd=tmp_path).stdout.splitlines()[-1]
    assert line.split(", 1 iterations")[0] in r.stdout


def test_the_readme_example_runs(tmp_path):
    # As a reader would run it from a working copy (it names experiments/ and tests/),
    # without writing into the tree.
    for folder in ("experiments", "tests"):
        (tmp_path / folder).symlink_to(SOURCE / folder)
    env = {**os.environ, "PYTHONPATH": str(Path(gradcomp.__file__).resolve().parents[1])}
    r = subprocess.run([sys.executable, "-c", readme_python_block()], cwd=tmp_path, capture_output=True, text=True,
                       env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "rank" in r.stdout


def test_the_example_script_redraws_the_readme_figure(tmp_path):
    out = tmp_path / "comp_vs_samples.png"
    r = subprocess.run([sys.executable, str(SOURCE / "scripts/example_module.py"), str(out), "--repetitions", "1"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "14 lls trials" in r.stdout  # 7 sample counts x 2 modes
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10000


def test_cmake_install_into_a_virtual_environment(tmp_path):
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", "--system-site-packages", str(venv)], check=True)
    subprocess.run(["cmake", "--install", str(BUILD), "--prefix", str(venv), "--component", "python"], check=True,
                   capture_output=True)
    code = "import gradcomp, sys; print(gradcomp.__file__); print(len(gradcomp.estimators()))"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    r = subprocess.run([str(venv / "bin/python"), "-c", code], capture_output=True, text=True, env=env, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    where, count = r.stdout.split()
    assert Path(where).resolve().is_relative_to(venv.resolve()) and int(count) == len(gradcomp.estimators())
    installed = Path(where).parent
    assert (installed / "__init__.pyi").is_file() and (installed / "py.typed").is_file()
