#!/usr/bin/env bash
# `pip install .` from the clone into a fresh venv, then `import qlift` and one call, from ctest:
#   tests/python/pip_install_test.sh SOURCE_DIR BUILD_DIR
# No network: the venv sees Debian's site packages (--system-site-packages: numpy, setuptools)
# and pip runs with --no-build-isolation --no-index. setup.py reuses BUILD_DIR
# (QLIFT_CMAKE_BUILD_DIR), where ctest's build has made the module already. Exit 77 (skipped)
# when the module was not built or Debian's python3-venv / python3-pip are missing.
set -euo pipefail
src=$1
build=$2
python=/usr/bin/python3
if ! ls "$build"/python/qlift*.so >/dev/null 2>&1; then
  echo "pip_install: no qlift module in $build/python (pybind11-dev missing, or a sanitizer build): skipped"
  exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
if ! "$python" -m venv --system-site-packages "$tmp/venv" >/dev/null 2>&1 || ! "$tmp/venv/bin/python" -m pip --version >/dev/null 2>&1; then
  echo "pip_install: python3-venv or python3-pip missing: skipped"
  exit 77
fi
QLIFT_CMAKE_BUILD_DIR=$build "$tmp/venv/bin/python" -m pip install -q --no-build-isolation --no-index \
  --disable-pip-version-check "$src"
# From another folder, so that nothing of the clone is on the path: the installed module only.
cd "$tmp"
"$tmp/venv/bin/python" - "$tmp/venv" <<'PY'
import sys
import numpy as np
import qlift

venv = sys.argv[1]
assert qlift.__file__.startswith(venv), f"qlift imported from {qlift.__file__}, not from the venv {venv}"
# Haar at one level of two rotations: the coarse row is their midpoint, and reconstructing gives
# them back.
a = np.array([1.0, 0.0, 0.0, 0.0])
h = np.sqrt(0.5)
b = np.array([h, h, 0.0, 0.0])  # 90 degrees about x
q = np.stack([a, b])
dec = qlift.decompose(q, scheme="haar", levels=1)
mid = np.array([np.cos(np.pi / 8), np.sin(np.pi / 8), 0.0, 0.0])  # 45 degrees about x
coarse = np.asarray(dec.coarse).reshape(-1, 4)[0]
assert min(np.abs(coarse - mid).max(), np.abs(coarse + mid).max()) < 1e-12, coarse
back = qlift.reconstruct(dec)
assert np.abs(np.asarray(back).reshape(q.shape) - q).max() < 1e-12
print(f"pip_install: qlift installed in {venv}, decompose and reconstruct agree")
PY
