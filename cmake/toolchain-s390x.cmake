# Cross build for s390x Linux with Debian's g++-s390x-linux-gnu, tests run under qemu-s390x
# (scripts/cross-test s390x makes the sysroot and uses this file; cmake/cross-linux.cmake explains).
set(QLIFT_CROSS_CPU s390x)
include(${CMAKE_CURRENT_LIST_DIR}/cross-linux.cmake)
