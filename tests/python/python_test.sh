#!/usr/bin/env bash
# The Python module's pytest suite (tests/python/), from ctest:
#   tests/python/python_test.sh QLIFT_CLI MODULE_DIR
# Exit 77 (skipped) when the module was not built (no pybind11, a sanitizer build) or Debian's
# python3-pytest / python3-numpy are missing.
set -uo pipefail
cli=$1
module_dir=$2
here=$(cd "$(dirname "$0")" && pwd)
python=/usr/bin/python3
[ -x "$python" ] || python=python3
if ! ls "$module_dir"/qlift*.so >/dev/null 2>&1; then
  echo "python_module: no qlift module in $module_dir (pybind11-dev missing, or a sanitizer build): skipped"
  exit 77
fi
if ! "$python" -c "import pytest, numpy" 2>/dev/null; then
  echo "python_module: python3-pytest or python3-numpy missing: skipped"
  exit 77
fi
export PYTHONPATH="$module_dir${PYTHONPATH:+:$PYTHONPATH}"
export QLIFT_CLI="$cli" QLIFT_TEST_DATA="$here/../data"
exec "$python" -m pytest -q -p no:cacheprovider "$here"
