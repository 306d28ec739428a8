#!/usr/bin/env bash
# cmake --install into a temporary prefix, then build and run tests/api/consumer/ (find_package(qlift))
# against it, and import the Python module from it:
#   tests/api/install_test.sh BUILD_DIR
set -euo pipefail
build=$(cd "$1" && pwd)
here=$(cd "$(dirname "$0")" && pwd)
tmp=$(mktemp -d "${TMPDIR:-/tmp}/qlift-install-XXXXXX")
trap 'rm -rf "$tmp"' EXIT
prefix=$tmp/prefix
cmake --install "$build" --prefix "$prefix" >"$tmp/install.log"
test -f "$prefix/include/qlift/engine/api/qlift.hpp"
test -f "$prefix/lib/cmake/qlift/qlift-config.cmake"
cmake -S "$here/consumer" -B "$tmp/consumer" -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_BUILD_TYPE=Release >"$tmp/configure.log"
cmake --build "$tmp/consumer" >"$tmp/build.log" || { cat "$tmp/build.log"; exit 1; }
"$tmp/consumer/consumer" "$here/../data/cmu_131_03.bvh" "$tmp/out.h5"
test -f "$tmp/out.h5"
# The Python module, if it was built (pybind11 found): importable from the prefix alone.
if ls "$build"/python/qlift*.so >/dev/null 2>&1; then
  site=$(find "$prefix" -name 'qlift*.so' -printf '%h\n' | head -n1)
  test -n "$site" || { echo "the Python module was not installed"; exit 1; }
  test -f "$site/qlift.pyi"
  (cd "$tmp" && PYTHONPATH="$site" /usr/bin/python3 -c "import qlift, numpy as np; q = np.array([[1.0, 0, 0, 0]] * 8); assert np.array_equal(qlift.denoise(q, levels=2, zero=1), q); print('import qlift from', qlift.__file__)")
fi
echo "install_test: headers, libraries, package config and consumer OK"
