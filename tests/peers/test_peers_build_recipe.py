"""scripts/build_dso.sh (`make dso`) on a stand-in upstream tree: checkout or tarball, with or without a patch.

The stand-in is a one-file CMake project with a `dso_dataset` target, so the recipe's steps (copy or unpack,
patch the copy, configure, build, say where the program is) run in seconds; the real DSO build is the same steps
on the upstream tarball (minutes)."""

from __future__ import annotations

import shutil
import subprocess
import tarfile
from pathlib import Path

import pytest

from repo_testing import REPO

SCRIPT = REPO / "scripts" / "build_dso.sh"
pytestmark = pytest.mark.skipif(not (shutil.which("cmake") and shutil.which("c++") and shutil.which("patch")),
                                reason="needs cmake, a C++ compiler and patch")

CMAKE = """cmake_minimum_required(VERSION 3.5)
project(standin CXX)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
add_executable(dso_dataset main.cpp)
"""
MAIN = '#include <cstdio>\nint main() { std::puts("%s"); return 0; }\n'
PATCH = """--- a/main.cpp
+++ b/main.cpp
@@ -1,2 +1,2 @@
 #include <cstdio>
-int main() { std::puts("upstream"); return 0; }
+int main() { std::puts("patched"); return 0; }
"""


def upstream(root: Path, cmake: str = CMAKE) -> Path:
    root.mkdir(parents=True)
    (root / "CMakeLists.txt").write_text(cmake)
    (root / "main.cpp").write_text(MAIN % "upstream")
    return root


def build(*args) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", str(SCRIPT), *map(str, args)], capture_output=True, text=True, timeout=300)


def test_checkout_is_copied_patched_and_built(tmp_path):
    src = upstream(tmp_path / "dso")
    (tmp_path / "fix.patch").write_text(PATCH)
    done = build(src, tmp_path / "out", tmp_path / "fix.patch")
    assert done.returncode == 0, done.stderr
    program = Path(done.stdout.strip().splitlines()[-1])
    assert program == tmp_path / "out" / "build" / "bin" / "dso_dataset"
    assert subprocess.run([program], capture_output=True, text=True).stdout.strip() == "patched"
    assert "upstream" in (src / "main.cpp").read_text()  # the checkout itself is untouched


def test_tarball_builds_without_a_patch_and_rebuilds_in_place(tmp_path):
    src = upstream(tmp_path / "tree" / "dso-abc")
    tarball = tmp_path / "dso-abc.tar.gz"
    with tarfile.open(tarball, "w:gz") as tar:
        tar.add(src, arcname="dso-abc")
    for _ in range(2):  # a second build replaces the first (the folder is the script's own)
        done = build(tarball, tmp_path / "out")
        assert done.returncode == 0, done.stderr
    program = Path(done.stdout.strip().splitlines()[-1])
    assert subprocess.run([program], capture_output=True, text=True).stdout.strip() == "upstream"


def test_no_dso_dataset_target_says_to_pass_the_compat_patch(tmp_path):
    src = upstream(tmp_path / "dso", cmake=CMAKE.replace("add_executable(dso_dataset", "add_executable(other"))
    done = build(src, tmp_path / "out")
    assert done.returncode == 1 and "compat patch" in done.stderr and "Pangolin" in done.stderr


def test_bad_arguments_are_one_line_errors(tmp_path):
    done = build(tmp_path / "absent", tmp_path / "out")
    assert done.returncode == 1 and "DSO_SRC=" in done.stderr and "does not exist" in done.stderr
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "keep.txt").write_text("a user's file")
    done = build(upstream(tmp_path / "dso"), foreign)
    assert done.returncode == 1 and "not made by this script" in done.stderr
    assert (foreign / "keep.txt").is_file()
