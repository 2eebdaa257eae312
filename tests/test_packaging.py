"""The ROS packages follow the ament layout, declare what they import, and every console
entry point resolves.

Entry points are read from the single CONSOLE_SCRIPTS list of each setup.py and compared
with what the build installed (importlib.metadata), so both a stale build and a broken
target fail here. Every module's imports (parsed with ast) must be declared in its
package.xml: sibling and ROS packages by name, Python packages by their rosdep key, from
ros/rosdistro where it has one and from this repository's rosdep.yaml where it has none.
"""

import ast
import configparser
import importlib.metadata
import os
import shutil
import sys
from pathlib import Path

import pytest
import yaml
from ament_index_python.packages import get_packages_with_prefixes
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


# --- declared dependencies -----------------------------------------------------------

ROSDISTRO_COMMIT = "8468e88ccd523427f9131e39d2af0938f1c298b2"
ROSDISTRO_KEYS = {
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "yaml": "python3-yaml",
    "matplotlib": "python3-matplotlib",
    "PIL": "python3-pil",
    "numba": "python3-numba",
    "llvmlite": "python3-numba",  # numba's compiler back end, installed with it
    "rosbags": "python3-rosbags-pip",
    "mcap_ros2": "mcap-ros2-support",
    "pytest": "python3-pytest",
    "psutil": "python3-psutil",
    "catkin_pkg": "python3-catkin-pkg",
}
"""Import name -> its rosdep key in ros/rosdistro's rosdep/python.yaml (at ROSDISTRO_COMMIT)."""
PROJECT_KEYS = {
    "pymunk": "python3-pymunk-pip",
    "mcap": "python3-mcap-pip",
    "dask": "python3-dask-distributed-pip",
    "imageio_ffmpeg": "python3-imageio-ffmpeg-pip",
}
"""Import name -> rosdep key that rosdistro lacks, defined in this repository's rosdep.yaml."""
ROSDEP_KEYS = {**ROSDISTRO_KEYS, **PROJECT_KEYS}
NOT_ON_PYPI = {"launch", "launch_ros"}
"""ROS packages of a full install that are not installed here (the launch file imports them)."""


def imported_names(paths: list[Path]) -> dict[str, list[str]]:
    """Top-level names of the absolute imports in the files -> the files importing each."""
    found: dict[str, list[str]] = {}
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module]
            else:
                continue
            for name in names:
                found.setdefault(name.split(".")[0], []).append(path.name)
    return found


def package_modules(pkg_dir: Path) -> list[Path]:
    """The package's Python modules and launch files (setup.py is build machinery)."""
    return sorted((pkg_dir / pkg_dir.name).rglob("*.py")) + sorted(pkg_dir.glob("launch/*.py"))


def ros_packages() -> set[str]:
    return set(get_packages_with_prefixes()) | NOT_ON_PYPI | {d.name for d in PACKAGE_DIRS}


def run_dependencies(pkg_dir: Path) -> set[str]:
    """What package.xml declares for run time: <depend> and <exec_depend>."""
    return {d.name for d in parse_package(str(pkg_dir / "package.xml")).exec_depends}


def undeclared(imports: dict[str, list[str]], declared: set[str], own: set[str]) -> list[str]:
    """The imports that neither the standard library, `own` nor a declared key covers."""
    ros = ros_packages()
    missing = []
    for name, files in sorted(imports.items()):
        if name in sys.stdlib_module_names or name in own:
            continue
        if name in ros:
            key = name
        elif name in ROSDEP_KEYS:
            key = ROSDEP_KEYS[name]
        else:
            missing.append(f"{name} ({files[0]}): no rosdep key known; add it to ROSDEP_KEYS")
            continue
        if key not in declared:
            missing.append(f"{name} ({', '.join(sorted(set(files)))}): declare {key}")
    return missing


@pytest.mark.parametrize("pkg_dir", PYTHON_PACKAGES, ids=lambda d: d.name)
def test_package_xml_declares_every_import(pkg_dir):
    imports = imported_names(package_modules(pkg_dir))
    missing = undeclared(imports, run_dependencies(pkg_dir), {pkg_dir.name})
    assert not missing, f"{pkg_dir.name}/package.xml: " + "; ".join(missing)


@pytest.mark.parametrize("pkg_dir", PYTHON_PACKAGES, ids=lambda d: d.name)
def test_package_xml_declares_no_unused_python_package(pkg_dir):
    imports = imported_names(package_modules(pkg_dir))
    names: dict[str, set[str]] = {}
    for name, key in ROSDEP_KEYS.items():
        names.setdefault(key, set()).add(name)
    unused = [k for k in run_dependencies(pkg_dir) if k in names and not names[k] & set(imports)]
    assert not unused, f"{pkg_dir.name} declares but does not import: {unused}"


def test_tests_import_only_declared_dependencies():
    """The workspace tests' own dependencies are swarm_eval's test_depend."""
    tests = sorted((ROOT / "tests").glob("*.py"))
    declared = set()
    for pkg_dir in PACKAGE_DIRS:
        package = parse_package(str(pkg_dir / "package.xml"))
        declared |= {d.name for d in package.exec_depends + package.test_depends}
    own = {p.stem for p in tests} | {d.name for d in PACKAGE_DIRS}
    missing = undeclared(imported_names(tests), declared, own)
    assert not missing, "; ".join(missing)


def test_undeclared_import_is_caught():
    """The check above fails on an import nobody declared and on an unknown package."""
    imports = {"scipy": ["radio.py"], "pymunk": ["physics.py"], "frobnicate": ["x.py"]}
    assert undeclared(imports, {"python3-scipy"}, set()) == [
        "frobnicate (x.py): no rosdep key known; add it to ROSDEP_KEYS",
        "pymunk (physics.py): declare python3-pymunk-pip",
    ]


def test_project_rosdep_keys_install_the_pinned_packages():
    """rosdep.yaml defines exactly the keys rosdistro lacks, each a pip package pinned in
    requirements.txt (as are the distributions of every other third-party import)."""
    rules = yaml.safe_load((ROOT / "rosdep.yaml").read_text())
    assert set(rules) == set(PROJECT_KEYS.values())
    pinned = {
        line.split("==")[0].split("[")[0].lower().replace("_", "-")
        for line in (ROOT / "requirements.txt").read_text().splitlines()
        if "==" in line and not line.startswith("#")
    }
    for key, rule in rules.items():
        assert rule["debian"] == rule["ubuntu"], key
        (package,) = rule["debian"]["pip"]["packages"]
        assert package.split("[")[0] in pinned, f"{key}: {package} not pinned"
    distributions = importlib.metadata.packages_distributions()
    for name in ROSDEP_KEYS:
        if name != "numba":  # not used yet; its key is ready for the compiled kernels
            dists = {d.lower().replace("_", "-") for d in distributions[name]}
            assert dists & pinned, f"{name}: {dists} not pinned in requirements.txt"
