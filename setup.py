# SPDX-License-Identifier: Apache-2.0
"""pip install of the Python package aonav: build_ext runs CMake on this project and installs the
extension it builds (aonav._aonav) beside the pure-Python files of python/aonav/.

Offline with Debian 12's pip, setuptools and wheel (nothing is downloaded):

    /usr/bin/python3 -m venv --system-site-packages ~/venv    # Debian's numpy stays visible
    ~/venv/bin/python -m pip install --no-build-isolation .

``--no-build-isolation`` is needed offline: without it pip would fetch setuptools and wheel into a
fresh build environment. The build needs the project's C++ dependencies (scripts/install-deps.sh).

Environment:
  AONAV_BUILD_DIR   the CMake build folder (default: build-pip in the source tree). An existing,
                    configured folder is reused as it is (its build type and options kept; only
                    -DAONAV_BUILD_PYTHON=ON is added if it is off), so only what changed is rebuilt.
  AONAV_CMAKE_ARGS  extra arguments of the CMake configure step, split as a shell would
                    ("-DCMAKE_BUILD_TYPE=Debug -G Ninja"); given, the configure step always runs.
  AONAV_BUILD_JOBS  parallel build jobs (default: os.cpu_count()).

A fresh folder is configured Release, with -DAONAV_BUILD_PYTHON=ON, for this interpreter
(-DPython3_EXECUTABLE=sys.executable), without the test suites; only the module's target
(aonav_python) is built.
"""
import os
import pathlib
import re
import shlex
import shutil
import subprocess
import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

SOURCE_DIR = pathlib.Path(__file__).resolve().parent
TARGET = "aonav_python"


def _version():
    text = (SOURCE_DIR / "CMakeLists.txt").read_text()
    found = re.search(r"project\(aonav VERSION ([0-9.]+)", text)
    if not found:
        raise RuntimeError("CMakeLists.txt: no 'project(aonav VERSION x.y.z' line to take the version from")
    return found.group(1)


def _build_dir():
    given = os.environ.get("AONAV_BUILD_DIR")
    if given is not None:
        if not given.strip():
            raise RuntimeError("AONAV_BUILD_DIR = %r: empty (unset it for the default build-pip folder)" % given)
        return pathlib.Path(given).expanduser().resolve()
    return SOURCE_DIR / "build-pip"


def _jobs():
    given = os.environ.get("AONAV_BUILD_JOBS")
    if given is None:
        return os.cpu_count() or 1
    if not given.isdigit() or int(given) < 1:
        raise RuntimeError("AONAV_BUILD_JOBS = %r: expected a whole number >= 1" % given)
    return int(given)


def _cache_value(cache, name):
    found = re.search(r"^%s:[A-Z]+=(.*)$" % re.escape(name), cache, re.MULTILINE)
    return found.group(1) if found else None


class CMakeExtension(Extension):
    """An extension CMake builds (no sources for setuptools to compile)."""

    def __init__(self, name):
        super().__init__(name, sources=[])


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        if shutil.which("cmake") is None:
            raise RuntimeError("cmake: not found on PATH (Debian: apt-get install cmake; see scripts/install-deps.sh)")
        build_dir = _build_dir()
        build_dir.mkdir(parents=True, exist_ok=True)
        extra = shlex.split(os.environ.get("AONAV_CMAKE_ARGS", ""))
        cache_file = build_dir / "CMakeCache.txt"
        cache = cache_file.read_text() if cache_file.exists() else None
        if cache is None:
            configure = ["-DCMAKE_BUILD_TYPE=Release", "-DAONAV_BUILD_PYTHON=ON", "-DAONAV_BUILD_TESTS=OFF",
                         "-DPython3_EXECUTABLE=" + sys.executable]
        else:
            source = _cache_value(cache, "CMAKE_HOME_DIRECTORY")
            if source is not None and pathlib.Path(source).resolve() != SOURCE_DIR:
                raise RuntimeError("AONAV_BUILD_DIR = %s: configured for the sources in %s, not %s"
                                   % (build_dir, source, SOURCE_DIR))
            configure = [] if _cache_value(cache, "AONAV_BUILD_PYTHON") == "ON" else ["-DAONAV_BUILD_PYTHON=ON"]
        if cache is None or configure or extra:
            self.spawn(["cmake", "-S", str(SOURCE_DIR), "-B", str(build_dir)] + configure + extra)
        self.spawn(["cmake", "--build", str(build_dir), "--target", TARGET, "-j", str(_jobs())])

        built = sorted((build_dir / "python" / "aonav").glob("_aonav*.so"))
        if len(built) != 1:
            raise RuntimeError("%s: expected one _aonav*.so after building %s, found %s"
                               % (build_dir / "python" / "aonav", TARGET, [p.name for p in built] or "none"))
        destination = pathlib.Path(self.get_ext_fullpath(ext.name))
        if built[0].name != destination.name:
            raise RuntimeError("%s: built for another interpreter than %s (expected %s; the folder's "
                               "Python3_EXECUTABLE differs: reconfigure it or use another AONAV_BUILD_DIR)"
                               % (built[0], sys.executable, destination.name))
        destination.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(built[0], destination)


# setuptools' own intermediate files (build/lib..., aonav.egg-info) go into the CMake build folder's
# setuptools/, not into the source tree.
_SETUPTOOLS_DIR = _build_dir() / "setuptools"
_SETUPTOOLS_DIR.mkdir(parents=True, exist_ok=True)

setup(
    name="aonav",
    version=_version(),
    description="A safety layer for LLM navigation agents: OctoMap + FCL path validation, OMPL repair",
    license="Apache-2.0",
    python_requires=">=3.8",
    install_requires=["numpy"],
    packages=["aonav"],
    package_dir={"": "python"},
    ext_modules=[CMakeExtension("aonav._aonav")],
    cmdclass={"build_ext": CMakeBuild},
    zip_safe=False,
    options={"build": {"build_base": str(_SETUPTOOLS_DIR)}, "egg_info": {"egg_base": str(_SETUPTOOLS_DIR)}},
)
