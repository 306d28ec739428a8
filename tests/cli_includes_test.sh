#!/usr/bin/env bash
# cli/ is a client of the public API (engine/qlift.hpp): its files include only cli/ headers,
# engine/qlift.hpp (or engine/qlift_*.hpp), system and command-line-parsing headers, and
# io/interrupt.hpp — the signal handlers, fault guard and cleanup registry, process-wide parts
# the library must not own. No other project header (base/, kernels/, engine/, io/, python/),
# no SIMD, threading or HDF5 header.
#   tests/cli_includes_test.sh [CLI_DIR]   (default: the cli/ folder beside this script)
# Checks CLI_DIR, then checks that the check catches an include injected into a copy of it.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
cli=${1:-$here/../cli}

# Prints every forbidden include line of the files in $1; fails if there is one.
check() {
  local bad
  bad=$(grep -HnE '^[[:space:]]*#[[:space:]]*include[[:space:]]*[<"]' "$1"/*.cpp "$1"/*.hpp |
        grep -E '[<"](\.\./)*(base|kernels|engine|io|python)/|[<"](xsimd|tbb|oneapi|hdf5|H5)' |
        grep -vE '[<"](\.\./)*(engine/qlift(_[a-z0-9_]+)?\.hpp|io/interrupt\.hpp)[>"]' || true)
  if [ -n "$bad" ]; then
    printf '%s\n' "$bad"
    return 1
  fi
}

if ! out=$(check "$cli"); then
  echo "cli/ includes internal headers (use engine/qlift.hpp; see tests/cli_includes_test.sh):"
  printf '%s\n' "$out"
  exit 1
fi

# The check must fail on an injected internal include, quoted or angled, and on a SIMD header.
tmp=$(mktemp -d "${TMPDIR:-/tmp}/qlift-cli-includes-XXXXXX")
trap 'rm -rf "$tmp"' EXIT
for inject in '#include "engine/jobs/common.hpp"' '#include <io/archive.hpp>' '#  include "../base/quat.hpp"' '#include <xsimd/xsimd.hpp>'; do
  rm -rf "$tmp/cli" && cp -r "$cli" "$tmp/cli"
  printf '%s\n' "$inject" >>"$tmp/cli/main.cpp"
  if check "$tmp/cli" >/dev/null; then
    echo "the include check missed an injected line: $inject"
    exit 1
  fi
done
echo "cli_includes: cli/ includes only engine/qlift*.hpp, io/interrupt.hpp and cli/ headers"
