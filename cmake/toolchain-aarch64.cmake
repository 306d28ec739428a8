# Cross build for aarch64 Linux with Debian's g++-aarch64-linux-gnu, tests run under qemu-aarch64
# (scripts/cross-test aarch64 makes the sysroot and uses this file; cmake/cross-linux.cmake explains).
set(QLIFT_CROSS_CPU aarch64)
include(${CMAKE_CURRENT_LIST_DIR}/cross-linux.cmake)
