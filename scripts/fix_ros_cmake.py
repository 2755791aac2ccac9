"""Rewrite the wheel builder's paths that some ROS 2 PyPI wheels leave in their exported CMake
files (``/opt/python/cpXY-cpXY/include/python3.Y`` and that Python's numpy include) to this
venv's real Python and numpy include folders. Idempotent; run with the venv's python. Files are
replaced (new inode), never edited in place, so a package cache hard-linked into the venv is
never modified."""
import os
import re
import sys
import sysconfig
from pathlib import Path

import numpy

prefix = Path(sys.prefix)
py_inc = sysconfig.get_paths()["include"]
np_inc = numpy.get_include()
numpy_pat = re.compile(r'[^;"\s]*/site-packages/numpy/_core/include')
py_pat = re.compile(r'[^;"\s]*/include/python3\.\d+t?(?=[;"\s])')
changed = 0
for f in (prefix / "share").rglob("*Export.cmake"):
    text = f.read_text(errors="surrogateescape")
    if "INTERFACE_INCLUDE_DIRECTORIES" not in text:
        continue
    new = py_pat.sub(lambda m: py_inc, numpy_pat.sub(lambda m: np_inc, text))
    if new != text:
        tmp = f.with_suffix(".cmake.tmp")
        tmp.write_text(new, errors="surrogateescape")
        os.replace(tmp, f)
        changed += 1
print(f"[setup] fixed wheel-builder paths in {changed} CMake file(s)")
