"""pip install . : builds navenv's extension modules and navenv-server with the project's CMake
(Release, Ninja, only the targets the package needs) and installs the package `navenv` with
them: python/navenv/*.py, navenv/_env*.so, navenv/_agent*.so, navenv/_train*.so, navenv/data/*.json (the shipped
datasets) and navenv/bin/navenv-server (where navenv.server_binary() looks first).

    /usr/bin/python3 -m venv --system-site-packages VENV
    VENV/bin/pip install --no-build-isolation .

Everything setuptools and CMake write goes to build/pip (gitignored), or to $NAVENV_PIP_BUILD_DIR;
a second install reuses its CMake tree (an incremental build)."""
import glob
import os
import re
import shutil
import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext
from setuptools.command.build_py import build_py

ROOT = os.path.dirname(os.path.abspath(__file__))
BUILD_BASE = os.path.abspath(os.environ.get("NAVENV_PIP_BUILD_DIR") or os.path.join(ROOT, "build", "pip"))
CMAKE_TARGETS = ["navenv_py_env", "navenv_py_agent", "navenv_py_train", "navenv_py_package", "navenv-server"]


def cmake_project_version():
    with open(os.path.join(ROOT, "CMakeLists.txt")) as f:
        return re.search(r"project\(navenv VERSION ([0-9.]+)", f.read()).group(1)


class CleanBuildPy(build_py):
    """build_py into an emptied <build_lib>/navenv, so a file removed from the sources (or a
    dataset) does not linger in a reused build dir and land in the next wheel."""

    def run(self):
        shutil.rmtree(os.path.join(self.build_lib, "navenv"), ignore_errors=True)
        super().run()


class CMakeBuild(build_ext):
    """One CMake configure and build for both extension modules (the sources are CMake's, not
    setuptools'), then the artefacts are copied into the build lib."""

    def run(self):
        if self.inplace:  # pip install -e: the package would need the artefacts in python/navenv
            sys.exit("navenv: editable installs are not supported; use PYTHONPATH=build/release/python")
        cmake_dir = os.path.join(os.path.abspath(self.build_temp), "cmake")
        jobs = os.environ.get("CMAKE_BUILD_PARALLEL_LEVEL") or str(len(os.sched_getaffinity(0)))
        # Python3_EXECUTABLE: the interpreter running this build (the venv's), so the modules
        # match it; it overrides the top-level default /usr/bin/python3. Tests off: the
        # package needs none of them (nor Catch2).
        self.spawn(["cmake", "-S", ROOT, "-B", cmake_dir, "-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release",
                    "-DNAVENV_BUILD_TESTS=OFF", f"-DPython3_EXECUTABLE={sys.executable}"])
        self.spawn(["cmake", "--build", cmake_dir, "-j", jobs, "--target", *CMAKE_TARGETS])

        built = os.path.join(cmake_dir, "python", "navenv")
        for ext in self.extensions:  # navenv._env -> <cmake>/python/navenv/_env.cpython-311-....so
            stem = ext.name.split(".")[-1]
            found = glob.glob(os.path.join(built, f"{stem}.*.so"))
            if len(found) != 1:
                sys.exit(f"navenv: expected one {stem}.*.so in {built}, found {found}")
            self.mkpath(os.path.dirname(self.get_ext_fullpath(ext.name)))
            self.copy_file(found[0], self.get_ext_fullpath(ext.name))
        package = os.path.join(self.build_lib, "navenv")
        for sub in ("data", "bin"):  # rebuilt from scratch, like CleanBuildPy
            shutil.rmtree(os.path.join(package, sub), ignore_errors=True)
            self.mkpath(os.path.join(package, sub))
        for src in sorted(glob.glob(os.path.join(built, "data", "*.json"))):
            self.copy_file(src, os.path.join(package, "data"))
        # copy_file keeps the mode, and the wheel keeps the executable bit.
        self.copy_file(os.path.join(cmake_dir, "bin", "navenv-server"), os.path.join(package, "bin"))


# setuptools writes egg-info into the source tree by default; keep it with the rest of the build.
os.makedirs(BUILD_BASE, exist_ok=True)
setup(
    version=cmake_project_version(),
    # Named so that setuptools tags the wheel for this platform and Python and build_ext runs;
    # no sources: CMakeBuild builds them.
    ext_modules=[Extension("navenv._env", sources=[]), Extension("navenv._agent", sources=[]),
                 Extension("navenv._train", sources=[])],
    cmdclass={"build_py": CleanBuildPy, "build_ext": CMakeBuild},
    options={"build": {"build_base": BUILD_BASE}, "egg_info": {"egg_base": BUILD_BASE}},
)
