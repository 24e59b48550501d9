"""pip's build of the keyhole Python package: CMake configures this clone in
build-pip/ (Release, without tests or benchmarks) for the interpreter pip runs,
builds the extension module _keyhole and setuptools packages it with
python/keyhole/*.py. The meshes, the page and the scenes go to the environment's
share/keyhole, where the module finds them (docs/python.md)."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = Path(__file__).resolve().parent
BUILD = ROOT / "build-pip"


class CMakeExtension(Extension):
    def __init__(self, name):
        super().__init__(name, sources=[])


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        cmake = shutil.which("cmake") or sys.exit("pip install keyhole: cmake not found (apt-get install cmake)")
        generator = ["-G", "Ninja"] if shutil.which("ninja") else []
        subprocess.run([cmake, "-S", str(ROOT), "-B", str(BUILD), *generator, "-DCMAKE_BUILD_TYPE=Release",
                        "-DBUILD_TESTING=OFF", "-DKEYHOLE_BENCH=OFF", "-DKEYHOLE_PYTHON=" + sys.executable],
                       check=True)
        subprocess.run([cmake, "--build", str(BUILD), "--target", "keyhole_python", "-j", str(os.cpu_count() or 1)],
                       check=True)
        built = sorted((BUILD / "python" / "keyhole").glob("_keyhole*.so"))
        if not built:
            sys.exit("pip install keyhole: CMake built no _keyhole module for %s (is pybind11-dev installed?)"
                     % sys.executable)
        target = Path(self.get_ext_fullpath(ext.name))
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(built[-1], target)


def data_files(folder):
    """(share/keyhole/<folder>/<subfolder>, [files]) for every file under folder/"""
    out = []
    for at, _, files in os.walk(ROOT / folder):
        files = [f for f in files if not f.endswith(".pyc")]
        if files and "__pycache__" not in at:
            rel = os.path.relpath(at, ROOT)
            out.append((os.path.join("share", "keyhole", rel), [os.path.join(rel, f) for f in sorted(files)]))
    return sorted(out)


setup(
    ext_modules=[CMakeExtension("keyhole._keyhole")],
    cmdclass={"build_ext": CMakeBuild},
    data_files=data_files("assets") + data_files("web") + data_files("scenes"),
)
