"""Builds the Python module qlift (python/) with CMake for `pip install .` (pyproject.toml).

The module is the CMake target qlift_python; this file configures and builds it and hands the
extension file to setuptools, which installs it with its stub (qlift.pyi). The build folder is
$QLIFT_CMAKE_BUILD_DIR when set (an existing build tree is reused as it is: only the module's
target is brought up to date), else build/pip in the clone (configured without tests and
benchmarks; kept, so a second install rebuilds nothing).
"""

import os
import shutil
import subprocess
import sys
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = Path(__file__).resolve().parent


class CMakeExtension(Extension):
    def __init__(self, name):
        super().__init__(name, sources=[])


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        given = os.environ.get("QLIFT_CMAKE_BUILD_DIR")
        build = Path(given).resolve() if given else ROOT / "build" / "pip"
        jobs = os.environ.get("QLIFT_BUILD_JOBS", str(os.cpu_count() or 2))
        if not (build / "CMakeCache.txt").exists():
            subprocess.run(["cmake", "-S", str(ROOT), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release",
                            "-DQLIFT_BUILD_TESTS=OFF", "-DQLIFT_BUILD_BENCH=OFF",
                            f"-DPython3_EXECUTABLE={sys.executable}"], check=True)
        subprocess.run(["cmake", "--build", str(build), "--target", "qlift_python", "-j", jobs], check=True)
        built = sorted((build / "python").glob("qlift*.so"))
        if not built:
            sys.exit(f"setup.py: CMake built no qlift module in {build / 'python'} "
                     "(is Debian's pybind11-dev installed? CMake says so above)")
        target = Path(self.get_ext_fullpath(ext.name))
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(built[0], target)
        shutil.copy2(ROOT / "python" / "qlift.pyi", target.parent / "qlift.pyi")


setup(ext_modules=[CMakeExtension("qlift")], cmdclass={"build_ext": CMakeBuild}, zip_safe=False)
