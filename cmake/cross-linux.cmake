# The body of cmake/toolchain-<cpu>.cmake: a Debian cross compiler (g++-<triplet>), the
# libraries from a sysroot folder of Debian packages of that architecture (scripts/cross-test
# makes it), and every program the build runs (the tests, through ctest) run under
# qemu-<cpu> -L SYSROOT. The including file sets QLIFT_CROSS_CPU (aarch64, s390x).
# QLIFT_SYSROOT: the sysroot folder (default build/sysroot-<cpu> of this source tree).

set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR ${QLIFT_CROSS_CPU})
set(_qlift_triplet ${QLIFT_CROSS_CPU}-linux-gnu)
set(CMAKE_C_COMPILER ${_qlift_triplet}-gcc)
set(CMAKE_CXX_COMPILER ${_qlift_triplet}-g++)
set(CMAKE_LIBRARY_ARCHITECTURE ${_qlift_triplet})

if(NOT QLIFT_SYSROOT)
  get_filename_component(QLIFT_SYSROOT "${CMAKE_CURRENT_LIST_DIR}/../build/sysroot-${QLIFT_CROSS_CPU}" ABSOLUTE)
endif()
set(QLIFT_SYSROOT "${QLIFT_SYSROOT}" CACHE PATH "Sysroot of ${QLIFT_CROSS_CPU} Debian packages (scripts/cross-test)")
# try_compile projects read this file again: hand them the sysroot.
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES QLIFT_SYSROOT QLIFT_CROSS_CPU)

# Headers, libraries and CMake package files from the sysroot only; programs from the host.
# The compiler keeps its own libc (/usr/<triplet>): the sysroot adds the libraries above it.
set(CMAKE_FIND_ROOT_PATH "${QLIFT_SYSROOT}")
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
# The libraries' own dependencies (libhdf5's libsz, libcurl, ...) are found at link time here.
set(_qlift_libdirs "${QLIFT_SYSROOT}/usr/lib/${_qlift_triplet}:${QLIFT_SYSROOT}/lib/${_qlift_triplet}")
set(CMAKE_EXE_LINKER_FLAGS_INIT "-Wl,-rpath-link,${_qlift_libdirs}")
set(CMAKE_SHARED_LINKER_FLAGS_INIT "-Wl,-rpath-link,${_qlift_libdirs}")

# HDF5: FindHDF5 would ask the host's h5cc (x86-64 paths); a value that is not *-NOTFOUND keeps
# it from looking, and it then searches the sysroot's Debian layout.
set(HDF5_C_COMPILER_EXECUTABLE "HDF5_C_COMPILER_EXECUTABLE-NONE" CACHE STRING "no compiler wrapper in a cross build")
set(HDF5_ROOT "${QLIFT_SYSROOT}/usr/lib/${_qlift_triplet}/hdf5/serial")
# pkg-config (libdeflate): the sysroot's .pc files, their paths prefixed with the sysroot.
set(ENV{PKG_CONFIG_LIBDIR} "${QLIFT_SYSROOT}/usr/lib/${_qlift_triplet}/pkgconfig:${QLIFT_SYSROOT}/usr/share/pkgconfig")
set(ENV{PKG_CONFIG_SYSROOT_DIR} "${QLIFT_SYSROOT}")

# ctest runs every test program under the emulator (qemu-user, Debian's qemu-user package).
find_program(QLIFT_QEMU qemu-${QLIFT_CROSS_CPU} REQUIRED)
set(CMAKE_CROSSCOMPILING_EMULATOR "${QLIFT_QEMU};-L;${QLIFT_SYSROOT}")
