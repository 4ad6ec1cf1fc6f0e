"""test_launch_file.py: launch_scripts/cloth_sim.launch.py compiles and names only what exists.

launch/launch_ros are not on PyPI, so the launch file cannot run here. What can be checked without
them: it compiles; every repository path it builds (REPO / "a" / "b") exists (build outputs too:
run after `bash launch_scripts/build.sh` and setup_python.sh, as run_tests.sh does); every parameter it
sets and every parameter in the parameter files it names is declared by the node (the names from
`cloth_node --help`); every LaunchConfiguration it reads is declared; its remaps are the node's
topic names. Pure static checks, no DDS.
"""

from __future__ import annotations

import ast
import os
import py_compile
import re
import subprocess
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[2]
LAUNCH = REPO / "launch_scripts" / "cloth_sim.launch.py"
NODE = Path(os.environ.get("CLOTH_NODE", REPO / "target" / "release" / "cloth_node"))
NODE_TOPICS = {"skeleton", "cloth/points", "cloth/markers"}


@pytest.fixture(scope="module")
def tree() -> ast.Module:
    return ast.parse(LAUNCH.read_text(), filename=str(LAUNCH))


@pytest.fixture(scope="module")
def declared() -> set[str]:
    if not NODE.is_file():
        pytest.fail(f"{NODE} is not built: run `bash launch_scripts/build.sh`")
    out = subprocess.run([str(NODE), "--help"], capture_output=True, text=True, timeout=10)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.split("Parameters (name, type, default: description):", 1)[1].splitlines()
    names = {ln.split()[0] for ln in lines if ln.startswith("  ") and "(" in ln}
    assert {"integrator", "skeleton.source", "garment.columns"} <= names
    return names


def repo_paths(tree: ast.Module) -> list[Path]:
    """Every `REPO / "a" / "b" ...` expression, as a path."""
    out = []

    def parts(node):
        if isinstance(node, ast.Name) and node.id == "REPO":
            return []
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Div) and isinstance(node.right, ast.Constant):
            left = parts(node.left)
            return None if left is None else left + [node.right.value]
        return None

    seen = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Div):
            p = parts(node)
            if p and id(node) not in seen:
                out.append(REPO.joinpath(*p))
                # Inner prefixes of this chain are not separate paths.
                inner = node.left
                while isinstance(inner, ast.BinOp):
                    seen.add(id(inner))
                    inner = inner.left
    return [p for p in out if p]


def flat_params(data, prefix="") -> set[str]:
    names = set()
    for k, v in data.items():
        name = f"{prefix}{k}"
        names |= flat_params(v, name + ".") if isinstance(v, dict) else {name}
    return names


def calls(tree: ast.Module, func: str):
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            f = node.func
            name = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else None
            if name == func:
                yield node


def test_launch_file_compiles(tmp_path):
    py_compile.compile(str(LAUNCH), cfile=str(tmp_path / "launch.pyc"), doraise=True)


def test_every_path_it_names_exists(tree):
    paths = repo_paths(tree)
    names = {p.relative_to(REPO).as_posix() for p in paths}
    assert {"target/release/cloth_node", "config/cloth_sim.demo.yaml", "launch_scripts/visualise.py",
            "config/fastdds_large_messages.xml", ".venv/bin/python"} <= names, names
    missing = [str(p) for p in paths if not p.exists()]
    assert not missing, f"named by the launch file but missing: {missing}"


def test_launch_configurations_are_declared(tree):
    def first_str(call):
        return call.args[0].value if call.args and isinstance(call.args[0], ast.Constant) else None

    declared = {first_str(c) for c in calls(tree, "DeclareLaunchArgument")}
    used = {first_str(c) for c in calls(tree, "LaunchConfiguration")}
    assert None not in declared | used, "launch argument names must be literal strings"
    assert used <= declared, f"read but never declared: {sorted(used - declared)}"
    assert {"namespace", "params_file", "visualise", "skeleton_topic"} <= declared


def test_parameters_it_sets_are_declared_by_the_node(tree, declared):
    # Dict literals given to Node(...) or to the file's own node helpers (_node(...)): parameter overrides.
    set_here = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            f = node.func
            name = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else ""
            if name.lower().lstrip("_").endswith("node"):
                for arg in list(node.args) + [kw.value for kw in node.keywords]:
                    for d in ast.walk(arg):
                        if isinstance(d, ast.Dict):
                            for k in d.keys:
                                assert isinstance(k, ast.Constant), "parameter names must be literal strings"
                                set_here.add(k.value)
    assert "skeleton.source" in set_here
    assert set_here <= declared, f"not declared by cloth_node: {sorted(set_here - declared)}"


def test_parameter_files_it_names_hold_only_declared_parameters(tree, declared):
    text = LAUNCH.read_text()
    files = {p for p in repo_paths(tree) if p.suffix == ".yaml"}
    files |= {REPO / m for m in re.findall(r"config/[\w.]+\.yaml", text)}  # the docstring's examples
    assert len(files) >= 2, files
    for f in sorted(files):
        assert f.is_file(), f"{f} is named by the launch file but missing"
        data = yaml.safe_load(f.read_text())
        assert isinstance(data, dict) and data, f"{f}: not a parameter YAML"
        for key, section in data.items():
            params = flat_params(section["ros__parameters"])
            unknown = params - declared
            assert not unknown, f"{f.name} [{key}]: not declared by cloth_node: {sorted(unknown)}"


def test_remaps_are_the_nodes_topics(tree):
    froms = set()
    for call in calls(tree, "Node"):
        for kw in call.keywords:
            if kw.arg == "remappings":
                for t in kw.value.elts:
                    froms.add(t.elts[0].value)
    assert froms == NODE_TOPICS, froms
