#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""`pip install --no-build-isolation .` into a fresh virtual environment, offline (--no-index), reusing
a CMake build folder (AONAV_BUILD_DIR), then `import aonav` from that environment: it must be the
installed copy (in the environment's site-packages, the build's module byte for byte), not the build
tree's. Also: an empty AONAV_BUILD_DIR, and a build folder configured for other sources, are refused. The ctest test aonav_python_pip_install.

    pip_install.py SOURCE_DIR BUILD_DIR
"""
import filecmp
import os
import pathlib
import re
import subprocess
import sys
import tempfile

PROBE = r"""
import json, sys, sysconfig
import numpy as np
import aonav, aonav._aonav, aonav.habitat
m = aonav.OccupancyMap(resolution=0.1)
m.insert_point_cloud(np.array([[1.0, 0.0, 0.5]]), (0.0, 0.0, 0.5))
print(json.dumps({"init": aonav.__file__, "ext": aonav._aonav.__file__, "version": aonav.__version__,
                  "platlib": sysconfig.get_paths()["platlib"], "purelib": sysconfig.get_paths()["purelib"],
                  "hit": int(np.asarray(m.query((1.0, 0.0, 0.5))).ravel()[0])}))
"""


def fail(message):
    print("FAIL: " + message, file=sys.stderr)
    sys.exit(1)


def main():
    if len(sys.argv) != 3:
        fail("usage: pip_install.py SOURCE_DIR BUILD_DIR")
    source, build = (pathlib.Path(a).resolve() for a in sys.argv[1:])
    version = re.search(r"project\(aonav VERSION ([0-9.]+)", (source / "CMakeLists.txt").read_text()).group(1)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "PIP_INDEX_URL")}
    with tempfile.TemporaryDirectory(prefix="aonav-pip-") as tmp:
        venv = pathlib.Path(tmp) / "venv"
        subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(venv)], check=True)
        python = str(venv / "bin" / "python")
        pip = [python, "-m", "pip", "install", "--no-build-isolation", "--no-index", "--disable-pip-version-check",
               str(source)]

        refused = subprocess.run(pip, cwd=tmp, env=dict(env, AONAV_BUILD_DIR=" "), capture_output=True, text=True)
        if refused.returncode == 0 or "AONAV_BUILD_DIR" not in refused.stdout + refused.stderr:
            fail("an empty AONAV_BUILD_DIR was not refused by name:\n" + refused.stdout + refused.stderr)

        elsewhere = pathlib.Path(tmp) / "elsewhere-build"
        elsewhere.mkdir()
        (elsewhere / "CMakeCache.txt").write_text("CMAKE_HOME_DIRECTORY:INTERNAL=/nonexistent/other-sources\n"
                                                  "AONAV_BUILD_PYTHON:BOOL=ON\n")
        refused = subprocess.run(pip, cwd=tmp, env=dict(env, AONAV_BUILD_DIR=str(elsewhere)), capture_output=True,
                                 text=True)
        if refused.returncode == 0 or "/nonexistent/other-sources" not in refused.stdout + refused.stderr:
            fail("a build folder of other sources was not refused:\n" + refused.stdout + refused.stderr)

        done = subprocess.run(pip, cwd=tmp, env=dict(env, AONAV_BUILD_DIR=str(build)), capture_output=True, text=True)
        if done.returncode != 0:
            fail("pip install failed:\n" + done.stdout + done.stderr)

        probe = subprocess.run([python, "-c", PROBE], cwd=tmp, env=env, capture_output=True, text=True)
        if probe.returncode != 0:
            fail("import aonav from the environment failed:\n" + probe.stderr)
        import json
        got = json.loads(probe.stdout.strip().splitlines()[-1])
        site = [pathlib.Path(got["platlib"]).resolve(), pathlib.Path(got["purelib"]).resolve()]
        for key in ("init", "ext"):
            where = pathlib.Path(got[key]).resolve()
            if not any(where.is_relative_to(s) for s in site) or not where.is_relative_to(venv.resolve()):
                fail("aonav %s was imported from %s, not from the environment's site-packages %s" % (key, where, site))
        if got["version"] != version:
            fail("aonav.__version__ = %r, CMakeLists.txt says %r" % (got["version"], version))
        built = sorted((build / "python" / "aonav").glob("_aonav*.so"))
        if len(built) != 1 or not filecmp.cmp(built[0], got["ext"], shallow=False):
            fail("the installed %s is not the build's module %s" % (got["ext"], built))
        for name in sorted(p.name for p in (source / "python" / "aonav").glob("*.py")):
            if not filecmp.cmp(source / "python" / "aonav" / name, pathlib.Path(got["init"]).parent / name,
                               shallow=False):
                fail("the installed %s differs from python/aonav/%s" % (name, name))
        if got["hit"] != 1:
            fail("the installed module's map does not answer: query = %r, expected 1 (occupied)" % got["hit"])
    print("pip install: aonav %s imported from the environment's site-packages" % version)


if __name__ == "__main__":
    main()
