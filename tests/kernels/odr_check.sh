#!/usr/bin/env bash
# The one-definition discipline of the architecture files (kernels/arch_impl.hpp): no symbol that
# an architecture's object (arch_sse4_2, arch_avx2, arch_avx512, arch_neon64) defines may be defined by any
# other object of the library too. Such a symbol is weak (an inline function or a template
# instantiation not tagged with the architecture); the linker keeps one copy, possibly one
# compiled for AVX-512, and the baseline path then runs it on a CPU without AVX-512.
#
#   tests/kernels/odr_check.sh path/to/libqlift_engine.a [ARCH ...]
#
# ARCH: the architecture files the build has (CMake's QLIFT_ARCH_FILES: sse4_2 avx2 avx512, or
# neon64, or none in a generic build); each one's object must be in the library.
set -euo pipefail
lib=$1
shift
# "archive:object: address type name" for every defined symbol, per object.
listing=$("${NM:-nm}" -A --defined-only "$lib")  # NM: the target's nm in a cross build
shared=$(awk '
  { n = split($1, p, ":"); obj = p[2]; sym = $NF }
  $(NF - 1) !~ /^[A-Zuvw]$/ { next }  # local symbols (.LC constants, static functions) cannot clash
  sym ~ /^DW\.ref\./ { next }          # the exception personality reference: data, identical everywhere
  { if (!((sym, obj) in seen)) { seen[sym, obj] = 1; count[sym]++; where[sym] = where[sym] " " obj }
    if (obj ~ /^(arch|interleave)_(sse4_2|avx2|avx512|neon64)\./) in_arch[sym] = 1 }
  END { for (s in in_arch) if (count[s] > 1) print s ":" where[s] }' <<<"$listing")
objects=$(awk '{ n = split($1, p, ":"); print p[2] }' <<<"$listing" | sort -u | tr '\n' ' ')
for arch in "$@"; do
  case " $objects" in
    *" arch_$arch."*) ;;
    *) echo "odr_check: $lib has no arch_$arch object (objects: $objects)" >&2; exit 1 ;;
  esac
done
if [ -n "$shared" ]; then
  echo "odr_check: symbols defined by an architecture's object and by another object of $lib:" >&2
  c++filt <<<"$shared" >&2
  exit 1
fi
echo "odr_check: no symbol of an architecture's object is defined elsewhere in $lib ($objects)"
