"""The ROS packages follow the ament layout, and every console entry point resolves.

Entry points are read from the single CONSOLE_SCRIPTS list of each setup.py and compared
with what the build installed (importlib.metadata), so both a stale build and a broken
target fail here.
"""

import ast
import configparser
import importlib.metadata
import os
import shutil
from pathlib import Path

import pytest
from catkin_pkg.package import parse_package

ROOT = Path(__file__).resolve().parents[1]
EXPECTED = {"swarm_msgs", "swarm_robot", "swarm_world", "swarm_eval"}
PACKAGE_DIRS = sorted(p.parent for p in ROOT.glob("*/package.xml"))
PYTHON_PACKAGES = [
    d
    for d in PACKAGE_DIRS
    if parse_package(str(d / "package.xml")).get_build_type() == "ament_python"
]


def declared_console_scripts(setup_py: Path) -> list[str]:
    """The literal CONSOLE_SCRIPTS list of a setup.py, normalised to 'name = module:func'."""
    for node in ast.parse(setup_py.read_text()).body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "CONSOLE_SCRIPTS" for t in node.targets
        ):
            entries = ast.literal_eval(node.value)
            return [" = ".join(part.strip() for part in e.split("=", 1)) for e in entries]
    raise AssertionError(f"{setup_py}: no CONSOLE_SCRIPTS = [...] list")


def test_expected_packages_present():
    names = {d.name for d in PACKAGE_DIRS}
    assert EXPECTED <= names, f"missing packages: {EXPECTED - names}"
    assert {d.name for d in PYTHON_PACKAGES} == EXPECTED - {"swarm_msgs"}


@pytest.mark.parametrize("pkg_dir", PACKAGE_DIRS, ids=lambda d: d.name)
def test_package_xml(pkg_dir):
    warnings = []
    package = parse_package(str(pkg_dir / "package.xml"), warnings=warnings)
    assert not warnings, warnings
    assert package.package_format == 3
    assert package.name == pkg_dir.name
    assert package.get_build_type() in ("ament_cmake", "ament_python")
    marker = (
        ROOT
        / "install"
        / package.name
        / "share"
        / "ament_index"
        / "resource_index"
        / "packages"
        / package.name
    )
    assert marker.is_file(), f"{marker} missing: run make setup"


def test_swarm_msgs_is_interface_package():
    package = parse_package(str(ROOT / "swarm_msgs" / "package.xml"))
    assert "rosidl_interface_packages" in [g.name for g in package.member_of_groups]
    assert package.get_build_type() == "ament_cmake"


@pytest.mark.parametrize("pkg_dir", PYTHON_PACKAGES, ids=lambda d: d.name)
def test_ament_python_layout(pkg_dir):
    name = pkg_dir.name
    assert (pkg_dir / "resource" / name).is_file()
    assert (pkg_dir / name / "__init__.py").is_file()
    assert (pkg_dir / "config").is_dir()
    cfg = configparser.ConfigParser()
    cfg.read(pkg_dir / "setup.cfg")
    assert cfg["develop"]["script_dir"] == f"$base/lib/{name}"
    assert cfg["install"]["install_scripts"] == f"$base/lib/{name}"


@pytest.mark.parametrize("pkg_dir", PYTHON_PACKAGES, ids=lambda d: d.name)
def test_console_scripts_resolve(pkg_dir):
    name = pkg_dir.name
    declared = declared_console_scripts(pkg_dir / "setup.py")
    distribution = importlib.metadata.distribution(name)
    installed = distribution.entry_points.select(group="console_scripts")
    assert sorted(f"{ep.name} = {ep.value}" for ep in installed) == sorted(declared), (
        "installed entry points differ from setup.py: run make setup"
    )
    for ep in installed:
        target = ep.load()
        assert callable(target), f"{ep.name} = {ep.value} is not callable"
        exe = ROOT / "install" / name / "lib" / name / ep.name
        assert exe.is_file() and os.access(exe, os.X_OK), f"{exe} missing (ros2 run layout)"
        on_path = shutil.which(ep.name)
        assert on_path and Path(on_path).resolve() == exe.resolve(), (
            f"{ep.name} not on PATH from install/{name}/lib/{name}: source env.sh"
        )
