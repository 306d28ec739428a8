cmake_minimum_required(VERSION 3.25)
project(qlift VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
# Strict ISO mode: no GNU extensions.
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(QLIFT_BUILD_TESTS "Build the GoogleTest suite" ON)
option(QLIFT_BUILD_BENCH "Build the Google Benchmark suite" ON)

# Debian 12's xsimd 8.1 exports INTERFACE_LINK_LIBRARIES "xtl" although xtl is an optional,
# header-only companion (complex support) that Debian does not package; an empty target keeps
# the linker from looking for a libxtl that does not exist.
if(NOT TARGET xtl)
  add_library(xtl INTERFACE)
endif()
find_package(xsimd REQUIRED)
find_package(TBB REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
# The read and write pipeline stages call HDF5 from two threads at once (each call under HDF5's
# global lock): that needs an HDF5 built thread-safe, as Debian's is. Refuse any other.
include(CheckSymbolExists)
set(CMAKE_REQUIRED_INCLUDES ${HDF5_C_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS})
check_symbol_exists(H5_HAVE_THREADSAFE "H5pubconf.h" QLIFT_HDF5_THREADSAFE)
unset(CMAKE_REQUIRED_INCLUDES)
if(NOT QLIFT_HDF5_THREADSAFE)
  message(FATAL_ERROR "qlift needs an HDF5 C library built thread-safe (H5_HAVE_THREADSAFE in "
                      "H5pubconf.h): its pipeline calls HDF5 from two threads at once. The HDF5 found "
                      "(include dirs: ${HDF5_C_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS}) is not; install "
                      "Debian's libhdf5-dev (built with --enable-threadsafe) or build HDF5 with it.")
endif()
find_package(CLI11 REQUIRED)

add_compile_options(-Wall -Wextra)
# No contraction of a*b+c into FMA outside the files that ask for it, so that the scalar reference
# rounds as written on every CPU: GCC's C++ default is -ffp-contract=fast, which fuses wherever
# the target has FMA in its baseline (aarch64, s390x; on x86-64 only under -mfma). The AVX2,
# AVX-512 and NEON files ask for contraction (QLIFT_ARCH_CONTRACT, below); the kernels make no
# decision that depends on it.
add_compile_options(-ffp-contract=off)
# The contraction of the architecture files. The drivers (kernels/levels.hpp) must give the bits
# of the pair and row kernels they fuse (tests/kernels/test_kernels.cpp): the same source must
# contract the same way wherever it is inlined. GCC forms an FMA from a product only when every
# use of the product is a sum, which the kernels' code keeps the same in both places. Clang's
# back end chooses, in a sum of two products (the Hamilton product's a.w*b.x + a.x*b.w), which
# one to fuse by the order of the sum's operands in its graph of the whole function, which
# inlining changes: the four-row Haar inverse then differs from the pair kernels in the last
# bit. So with clang the architecture files are compiled without contraction (its
# -ffp-contract=on contracts only within one expression, and xsimd's operators are each their
# own: no FMA either). They then use FMA only where the code asks for it (xsimd::fma,
# kernels/fast_math.hpp), and so do a little more work than GCC's build.
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  set(QLIFT_ARCH_CONTRACT -ffp-contract=off)
else()
  set(QLIFT_ARCH_CONTRACT -ffp-contract=fast)
endif()

# ---- sanitizers (scripts/sanitize) -------------------------------------------------------
option(QLIFT_SANITIZE "Build everything with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
if(QLIFT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
endif()
# ThreadSanitizer (scripts/sanitize --thread): every target, qlift's own code instrumented; oneTBB
# and HDF5 are Debian's, uninstrumented (tests/tsan.supp says what that costs).
option(QLIFT_SANITIZE_THREAD "Build everything with ThreadSanitizer" OFF)
if(QLIFT_SANITIZE_THREAD)
  if(QLIFT_SANITIZE)
    message(FATAL_ERROR "QLIFT_SANITIZE and QLIFT_SANITIZE_THREAD exclude each other")
  endif()
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread -fno-omit-frame-pointer)
endif()

# ---- base (header-only) <- kernels <- engine ---------------------------------------------
# base/: quaternion algebra, scheme and architecture names, level lengths; depends on nothing.
add_library(qlift_base INTERFACE)
add_library(qlift::base ALIAS qlift_base)
target_include_directories(qlift_base INTERFACE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
                                                $<INSTALL_INTERFACE:include/qlift>)

# ---- the kernels' architectures, by target CPU ------------------------------------------
# x86-64: the scalar reference, SSE4.2, AVX2 and AVX-512; aarch64: the scalar reference and NEON
# (neon64); any other CPU, or QLIFT_GENERIC: the scalar reference alone, with no architecture
# flag. Nothing of another CPU family is compiled. base/arch.hpp learns the choice through
# qlift::base's interface definition (QLIFT_ARCHS_X86 / QLIFT_ARCHS_NEON; none: generic), so
# a program built against the installed library sees the same all_archs.
option(QLIFT_GENERIC "Build the scalar reference kernels alone, whatever the target CPU" OFF)
if(QLIFT_GENERIC)
  set(QLIFT_ARCH_FAMILY generic)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set(QLIFT_ARCH_FAMILY x86)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64|ARM64)$")
  set(QLIFT_ARCH_FAMILY neon)
else()
  set(QLIFT_ARCH_FAMILY generic)
endif()
if(QLIFT_ARCH_FAMILY STREQUAL x86)
  set(QLIFT_ARCH_FILES sse4_2 avx2 avx512)
  target_compile_definitions(qlift_base INTERFACE QLIFT_ARCHS_X86)
elseif(QLIFT_ARCH_FAMILY STREQUAL neon)
  set(QLIFT_ARCH_FILES neon64)
  target_compile_definitions(qlift_base INTERFACE QLIFT_ARCHS_NEON)
else()
  set(QLIFT_ARCH_FILES)
endif()
list(JOIN QLIFT_ARCH_FILES " " _qlift_arch_list)
message(STATUS "qlift: kernels for ${CMAKE_SYSTEM_PROCESSOR} (${QLIFT_ARCH_FAMILY}): scalar ${_qlift_arch_list}")

file(GLOB QLIFT_ENGINE_SOURCES CONFIGURE_DEPENDS engine/parallel/*.cpp engine/transform/*.cpp engine/interleaved/*.cpp
     engine/denoise/*.cpp engine/analysis/*.cpp kernels/*.cpp)
# The architecture files: the baseline ones (arch_scalar.cpp, interleave_scalar.cpp) and this
# family's only.
list(FILTER QLIFT_ENGINE_SOURCES EXCLUDE REGEX "/kernels/(arch|interleave)_[a-z0-9_]+\\.cpp$")
list(APPEND QLIFT_ENGINE_SOURCES kernels/arch_scalar.cpp kernels/interleave_scalar.cpp)
foreach(arch ${QLIFT_ARCH_FILES})
  list(APPEND QLIFT_ENGINE_SOURCES kernels/arch_${arch}.cpp kernels/interleave_${arch}.cpp)
endforeach()
add_library(qlift_engine STATIC ${QLIFT_ENGINE_SOURCES})
add_library(qlift::engine ALIAS qlift_engine)
# Generic builds: on a CPU xsimd has no architecture for, the kernels' batch overloads need its
# names declared (kernels/xsimd_generic.hpp explains), in the engine and everything above it; on
# x86-64 with QLIFT_GENERIC it declares nothing.
if(QLIFT_ARCH_FAMILY STREQUAL generic)
  target_compile_options(qlift_engine PUBLIC
    "SHELL:-include ${CMAKE_CURRENT_SOURCE_DIR}/kernels/xsimd_generic.hpp")
endif()
target_include_directories(qlift_engine PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>)
# No public header needs xsimd or oneTBB (engine/api/qlift.hpp): both PRIVATE. xsimd is header-only
# (not in the installed link interface at all); oneTBB reaches the link of a static library's
# users as $<LINK_ONLY:TBB::tbb> (cmake/qlift-config.cmake.in finds it).
target_link_libraries(qlift_engine PUBLIC qlift_base PRIVATE $<BUILD_INTERFACE:xsimd> TBB::tbb)
# One translation unit per architecture, each with that architecture's flags only
# (kernels/arch_impl.hpp explains the one-definition trap this layout avoids).
set_source_files_properties(kernels/arch_sse4_2.cpp PROPERTIES COMPILE_OPTIONS "-msse4.2")
set_source_files_properties(kernels/arch_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma;${QLIFT_ARCH_CONTRACT}")
# GCC 12 warns inside its own avx512fintrin.h (the `__m512 __Y = __Y` of _mm512_undefined_*, used
# by xsimd's masked selects and rsqrt14, reads as uninitialized): a known false positive,
# silenced for this file only. The same kernel bodies are compiled with every warning on in the
# other architectures' files.
# (GCC's own: clang has no -Wmaybe-uninitialized and does not warn there.)
set(_qlift_avx512_options "-mavx512f;-mavx512cd;-mavx512dq;-mavx512bw;${QLIFT_ARCH_CONTRACT}")
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  string(APPEND _qlift_avx512_options ";-Wno-maybe-uninitialized;-Wno-uninitialized")
endif()
set_source_files_properties(kernels/arch_avx512.cpp PROPERTIES COMPILE_OPTIONS "${_qlift_avx512_options}")

# NEON is in every aarch64 CPU: no flag, only contraction, as in the AVX2 and AVX-512 files.
set_source_files_properties(kernels/arch_neon64.cpp PROPERTIES COMPILE_OPTIONS "${QLIFT_ARCH_CONTRACT}")

# The architecture files are always optimized, also in -O0 (sanitizer, debug) builds: at -O0 GCC
# emits xsimd's scalar helpers behind sin, cos and atan2 (constants, numeric_limits, register
# constructors; used by the resampling kernels) out of line, as weak symbols every architecture's
# object shares (the one-definition trap; tests/kernels/odr_check.sh lists them). At -O2 they are inlined.
foreach(arch_file kernels/arch_sse4_2.cpp kernels/arch_avx2.cpp kernels/arch_avx512.cpp kernels/arch_neon64.cpp)
  set_property(SOURCE ${arch_file} APPEND PROPERTY COMPILE_OPTIONS "-O2")
endforeach()
# kernels/interleave.hpp's rows (the public API's transposes inside the wavefront): one file per
# architecture too, at -O3 (GCC vectorizes the deinterleave only there) and without contraction,
# so that the norms, and so the unit checks' verdicts, are bitwise the scalar reference's.
set_source_files_properties(kernels/interleave_sse4_2.cpp PROPERTIES COMPILE_OPTIONS "-msse4.2")
set_source_files_properties(kernels/interleave_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")
set_source_files_properties(kernels/interleave_avx512.cpp PROPERTIES COMPILE_OPTIONS
  "-mavx512f;-mavx512cd;-mavx512dq;-mavx512bw")
foreach(arch_file kernels/interleave_scalar.cpp kernels/interleave_sse4_2.cpp kernels/interleave_avx2.cpp
                  kernels/interleave_avx512.cpp kernels/interleave_neon64.cpp)
  set_property(SOURCE ${arch_file} APPEND PROPERTY COMPILE_OPTIONS "-O3;-ffp-contract=off")
endforeach()
# Under AddressSanitizer, GCC 12 at -O2 also warns inside xsimd's own rem_pio2 (the argument
# reduction behind sin and cos: its `fq` array is filled by a loop the instrumentation hides from
# the analysis), a false positive; silenced in the sanitizer builds' architecture files only.
if(QLIFT_SANITIZE)
  foreach(arch_file kernels/arch_sse4_2.cpp kernels/arch_avx2.cpp)
    set_property(SOURCE ${arch_file} APPEND PROPERTY COMPILE_OPTIONS "-Wno-maybe-uninitialized")
  endforeach()
  # Use-after-scope poisoning of every inlined xsimd temporary makes GCC take several times as
  # long for arch_avx2.cpp alone, most of the sanitizer build's time; these files hold no
  # stack object that outlives its scope by design (their kernels work on the caller's rows), and
  # every other ASan check (heap, stack and global bounds, use after free) stays on.
  foreach(arch_file kernels/arch_sse4_2.cpp kernels/arch_avx2.cpp kernels/arch_avx512.cpp)
    set_property(SOURCE ${arch_file} APPEND PROPERTY COMPILE_OPTIONS "-fno-sanitize-address-use-after-scope")
  endforeach()
endif()

# ---- io ---------------------------------------------------------------------------------
file(GLOB QLIFT_IO_SOURCES CONFIGURE_DEPENDS io/*.cpp io/codec/*.cpp)
add_library(qlift_io STATIC ${QLIFT_IO_SOURCES})
add_library(qlift::io ALIAS qlift_io)
target_include_directories(qlift_io PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}> PRIVATE ${HDF5_C_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS})
# libdeflate: compresses archive chunks several times faster than zlib at the same level, in
# the zlib format HDF5's deflate filter reads (io/chunks.hpp).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBDEFLATE REQUIRED IMPORTED_TARGET libdeflate)
# io/ sits beside the engine: it uses base/ (the one quaternion algebra) and never the engine.
target_link_libraries(qlift_io PUBLIC qlift_base PRIVATE ${HDF5_C_LIBRARIES} $<BUILD_INTERFACE:PkgConfig::LIBDEFLATE>
                                $<INSTALL_INTERFACE:${LIBDEFLATE_LINK_LIBRARIES}>)
target_compile_definitions(qlift_io PRIVATE ${HDF5_C_DEFINITIONS} ${HDF5_DEFINITIONS})

# ---- jobs: the archive jobs the CLI (and a future Python module) run --------------------
# engine/jobs/ sits above the engine and io: read a clip -> plan frame blocks -> transform ->
# write, with a progress callback; no command-line parsing and no printing.
file(GLOB QLIFT_JOBS_SOURCES CONFIGURE_DEPENDS engine/jobs/*.cpp)
add_library(qlift_jobs STATIC ${QLIFT_JOBS_SOURCES})
add_library(qlift::jobs ALIAS qlift_jobs)
target_link_libraries(qlift_jobs PUBLIC qlift_engine qlift_io PRIVATE TBB::tbb)
# MPI (Debian: libopenmpi-dev): on by default when found. Only engine/jobs/ranks.cpp sees it; with
# it the jobs run sharded when an MPI launcher (mpirun, srun) starts qlift as more than one rank
# (engine/api/cluster.hpp). Without it qlift is the same program, and refuses such a launch.
# Off by default in the sanitizer builds: Open MPI's library is not instrumented and its MPI tests
# do not run there (below), so the sanitizers see qlift as without MPI.
find_package(MPI COMPONENTS C QUIET)
if(MPI_C_FOUND AND NOT QLIFT_SANITIZE AND NOT QLIFT_SANITIZE_THREAD)
  option(QLIFT_MPI "Build the MPI launch support (qlift under mpirun: sharded jobs)" ON)
else()
  option(QLIFT_MPI "Build the MPI launch support (qlift under mpirun: sharded jobs)" OFF)
endif()
if(QLIFT_MPI)
  if(NOT MPI_C_FOUND)
    message(FATAL_ERROR "QLIFT_MPI=ON but no MPI C library was found (Debian: libopenmpi-dev)")
  endif()
  set_source_files_properties(engine/jobs/ranks.cpp PROPERTIES COMPILE_DEFINITIONS "QLIFT_MPI=1;OMPI_SKIP_MPICXX=1;MPICH_SKIP_MPICXX=1")
  # (the C interface only: Open MPI's mpi.h would pull in its deprecated C++ bindings)
  # A consumer of the installed static libraries links MPI by its library paths, recorded here
  # (as HDF5's are): find_package(MPI COMPONENTS C) would need the consumer to enable C.
  target_link_libraries(qlift_jobs PRIVATE $<BUILD_INTERFACE:MPI::MPI_C> $<INSTALL_INTERFACE:${MPI_C_LIBRARIES}>)
  find_program(QLIFT_MPIEXEC NAMES mpirun mpiexec)
  message(STATUS "qlift: MPI launch support on (${MPI_C_LIBRARIES})")
else()
  message(STATUS "qlift: MPI launch support off (no MPI found, or QLIFT_MPI=OFF)")
endif()

# ---- the public API: engine/api/qlift.hpp over the engine, io and the jobs ----------------------
# qlift::qlift (in the build tree and from find_package(qlift)) is what a program links.
file(GLOB QLIFT_API_SOURCES CONFIGURE_DEPENDS engine/api/*.cpp)
add_library(qlift_api STATIC ${QLIFT_API_SOURCES})
add_library(qlift::qlift ALIAS qlift_api)
set_target_properties(qlift_api PROPERTIES EXPORT_NAME qlift OUTPUT_NAME qlift)
target_link_libraries(qlift_api PUBLIC qlift_jobs qlift_engine qlift_io qlift_base PRIVATE TBB::tbb)

# ---- command line -----------------------------------------------------------------------
file(GLOB QLIFT_CLI_SOURCES CONFIGURE_DEPENDS cli/*.cpp)
add_executable(qlift ${QLIFT_CLI_SOURCES})
# oneTBB's scalable allocator replaces malloc in the executable. With glibc's, a run over
# thousands of clips grows its resident memory with every clip while the live heap stays small:
# clip-sized buffers freed between HDF5's long-lived small allocations leave holes the next clip
# cannot use. With tbbmalloc the resident memory stays near the live heap, at no cost in speed.
# The CLI is a client of the public API only (tests/layers/include_layers_test.py holds cli/ to it).
target_link_libraries(qlift PRIVATE qlift_api CLI11::CLI11)
if(NOT QLIFT_SANITIZE AND NOT QLIFT_SANITIZE_THREAD)  # the sanitizers bring their own malloc
  target_link_libraries(qlift PRIVATE TBB::tbbmalloc_proxy)
endif()

# ---- Python module (python/): built by default when pybind11 (Debian: pybind11-dev) is found ----
# Not in the sanitizer or fuzz builds (an uninstrumented interpreter would load it).
option(QLIFT_PYTHON "Build the Python module qlift (python/) when pybind11 is found" ON)
if(QLIFT_PYTHON AND NOT QLIFT_SANITIZE AND NOT QLIFT_SANITIZE_THREAD AND NOT QLIFT_FUZZ)
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)  # Debian's, with its numpy (not a pyenv shim on PATH)
  endif()
  find_package(Python3 COMPONENTS Interpreter Development.Module)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 CONFIG QUIET)
  if(Python3_FOUND AND pybind11_FOUND)
    add_subdirectory(python)
  else()
    message(STATUS "qlift: no pybind11 or Python 3 development files: the Python module is not built")
  endif()
endif()

# ---- install and export: headers, static libraries, find_package(qlift) ----------------------
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
# The public header and what it includes (engine/api/qlift.hpp lists them), below include/qlift.
install(FILES engine/api/qlift.hpp engine/api/cluster.hpp engine/api/transforms.hpp engine/api/planar.hpp engine/api/archives.hpp engine/api/jobs.hpp engine/api/clip_codec.hpp
        DESTINATION include/qlift/engine/api)
install(FILES engine/parallel/exec.hpp DESTINATION include/qlift/engine/parallel)
install(FILES base/arch.hpp base/compression.hpp base/errors.hpp base/unit_norm.hpp base/text.hpp base/quote.hpp base/arrays.hpp base/levels.hpp base/scheme.hpp base/threshold.hpp base/interp.hpp base/joint_frame.hpp DESTINATION include/qlift/base)
install(FILES kernels/cpu.hpp DESTINATION include/qlift/kernels)
install(TARGETS qlift RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS qlift_api qlift_jobs qlift_engine qlift_io qlift_base EXPORT qliftTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} INCLUDES DESTINATION include/qlift)
install(EXPORT qliftTargets NAMESPACE qlift:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/qlift)
configure_package_config_file(cmake/qlift-config.cmake.in ${CMAKE_BINARY_DIR}/qlift-config.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/qlift)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/qlift-config-version.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/qlift-config.cmake ${CMAKE_BINARY_DIR}/qlift-config-version.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/qlift)

# ---- tests ------------------------------------------------------------------------------
if(QLIFT_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  include(GoogleTest)
  # The qlift the tests start (QLIFT_CLI_RUN). In a cross build (cmake/toolchain-*.cmake) ctest
  # runs the test programs under the emulator, and a program they start must run under it too:
  # bin/qlift-emulated, a wrapper that execs the emulator on qlift (so signals reach it).
  if(CMAKE_CROSSCOMPILING AND CMAKE_CROSSCOMPILING_EMULATOR)
    list(JOIN CMAKE_CROSSCOMPILING_EMULATOR "\" \"" _qlift_emulator)
    file(GENERATE OUTPUT ${CMAKE_BINARY_DIR}/bin/qlift-emulated
         CONTENT "#!/bin/sh\nexec \"${_qlift_emulator}\" \"$<TARGET_FILE:qlift>\" \"$@\"\n"
         FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
    set(QLIFT_CLI_RUN ${CMAKE_BINARY_DIR}/bin/qlift-emulated)
    set(QLIFT_CLI_EMULATED 1)  # the tests' limits on it go to qemu (tests/cli/test_cli.cpp)
  else()
    set(QLIFT_CLI_RUN $<TARGET_FILE:qlift>)
    set(QLIFT_CLI_EMULATED 0)
  endif()
  # One executable per test file, so a file being worked on never blocks the others.
  file(GLOB QLIFT_TEST_SOURCES CONFIGURE_DEPENDS tests/*/test_*.cpp)
  foreach(src ${QLIFT_TEST_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(qlift_${name} ${src})
    target_include_directories(qlift_${name} PRIVATE ${HDF5_C_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS})
    target_link_libraries(qlift_${name} PRIVATE qlift_api qlift_jobs qlift_io qlift_engine xsimd TBB::tbb GTest::gtest_main ${HDF5_C_LIBRARIES})
    target_compile_definitions(qlift_${name} PRIVATE
      QLIFT_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/tests/data"
      QLIFT_CLI_PATH="${QLIFT_CLI_RUN}")
    add_dependencies(qlift_${name} qlift)
    gtest_discover_tests(qlift_${name} DISCOVERY_TIMEOUT 60)
  endforeach()
  set_property(SOURCE tests/cli/test_cli.cpp APPEND PROPERTY COMPILE_DEFINITIONS QLIFT_CLI_EMULATED=${QLIFT_CLI_EMULATED})
  # The layers' includes run one way, cli/ and python/ include only the public headers, and
  # engine/ holds only sub-folders; the script also checks that it catches injected violations.
  add_test(NAME include_layers COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/layers/include_layers_test.py ${CMAKE_CURRENT_SOURCE_DIR})
  # README.md is a short user's guide that starts with the two commands, every relative link and
  # anchor in README.md and docs/ resolves, and no source or doc cites an issue number; the script
  # also checks that it catches injected violations.
  add_test(NAME docs COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/layers/docs_test.py ${CMAKE_CURRENT_SOURCE_DIR})
  # No command-line option name (--force, --shifts, ...) in a string literal below cli/: the
  # library names options by their API names and the front ends phrase them; the script also
  # checks that it catches an injected one.
  add_test(NAME no_cli_words COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/layers/no_cli_words_test.py ${CMAKE_CURRENT_SOURCE_DIR})
  # No weak symbol shared between an architecture's object and another (kernels/arch_impl.hpp).
  add_test(NAME odr_architecture_files COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/kernels/odr_check.sh $<TARGET_FILE:qlift_engine>
                                               ${QLIFT_ARCH_FILES})
  set_tests_properties(odr_architecture_files PROPERTIES ENVIRONMENT "NM=${CMAKE_NM}")  # the target's nm
  # scripts/plot end to end (Python, Debian's matplotlib and h5py); exit 77 = skipped.
  add_test(NAME plot_script COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/scripts/plot_test.sh ${QLIFT_CLI_RUN})
  set_tests_properties(plot_script PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
  # qlift features' CSV and HDF5 outputs read by Python's csv and h5py; exit 77 = skipped.
  add_test(NAME features_output COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/cli/features_output_test.sh ${QLIFT_CLI_RUN})
  set_tests_properties(features_output PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
  # Every --compression output read by h5py with no plugin (Python, Debian's h5py); exit 77 =
  # skipped; not registered in sanitizer builds (the Python interpreter is not instrumented).
  if(NOT QLIFT_SANITIZE AND NOT QLIFT_SANITIZE_THREAD)
    add_test(NAME h5py_storage COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/cli/h5py_storage_test.py ${QLIFT_CLI_RUN})
    set_tests_properties(h5py_storage PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
  endif()
  # Archives written by every CPU's build (tests/data/portable/: x86-64, aarch64, s390x) are
  # bitwise what this qlift writes and reads, through h5py; in a cross build this qlift is the
  # emulated one. Exit 77 = skipped (no h5py).
  if(NOT QLIFT_SANITIZE AND NOT QLIFT_SANITIZE_THREAD)
    add_test(NAME portable_archives COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/cli/portable_archives_test.py ${QLIFT_CLI_RUN})
    set_tests_properties(portable_archives PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
  endif()
  # The Python module's pytest suite (tests/python/); exit 77 = skipped (module not built).
  add_test(NAME python_module COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/python/python_test.sh ${QLIFT_CLI_RUN}
                                      ${CMAKE_BINARY_DIR}/python)
  set_tests_properties(python_module PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
  # `pip install .` (pyproject.toml, setup.py) into a fresh venv, reusing this build folder (the
  # module is built already); exit 77 = skipped. Not in cross builds (the host's Python).
  if(NOT CMAKE_CROSSCOMPILING)
    add_test(NAME pip_install COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/python/pip_install_test.sh
                                      ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_BINARY_DIR})
    set_tests_properties(pip_install PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
  endif()
  # cmake --install into a temporary prefix; tests/api/consumer/ builds against it (find_package(qlift)).
  # Not in sanitizer builds: their instrumented libraries need the sanitizer's runtime in the consumer;
  # not in cross builds (the consumer is configured with the host's compiler).
  if(NOT QLIFT_SANITIZE AND NOT QLIFT_SANITIZE_THREAD AND NOT CMAKE_CROSSCOMPILING)
    add_test(NAME install_consumer COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/api/install_test.sh ${CMAKE_BINARY_DIR})
    set_tests_properties(install_consumer PROPERTIES TIMEOUT 300)
  endif()
  # bench/instructions' gate on synthetic JSON: a rise above the tolerance or a lost case fails,
  # named, with how to update the baseline; a fall or a new case passes (no valgrind needed).
  add_test(NAME instructions_gate_logic COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/scripts/instructions_gate_test.py ${CMAKE_BINARY_DIR})
  set_tests_properties(instructions_gate_logic PROPERTIES TIMEOUT 120)
  # bench/compare on synthetic JSON: quality metrics 1% worse fail, runs of different CPUs are
  # refused unless --force.
  add_test(NAME compare_guards COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/scripts/compare_test.py)
  set_tests_properties(compare_guards PROPERTIES TIMEOUT 120)
  # bench/ab's statistics on synthetic timings (paired t on log ratios, Holm): equal builds give no
  # change, a 5% slowdown is slower, under drift and bursts; exit 77 = skipped (no scipy).
  add_test(NAME ab_stats COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/scripts/ab_stats_test.py)
  set_tests_properties(ab_stats PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
  # bench/history's step detector (bench/steps.py) on synthetic series: instruction counts step at
  # > 1%; timings find a step at its commit and flag neither a burst nor a noisier machine.
  add_test(NAME history_steps COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/scripts/history_steps_test.py)
  set_tests_properties(history_steps PROPERTIES TIMEOUT 60)
  # qlift under mpirun (tests/cluster/mpi_test.sh): every sharded job bitwise the one-process
  # run, and all or nothing when a rank fails. Only in an MPI build with mpirun found.
  # Not in sanitizer builds: Open MPI's own allocations at exit read as leaks there.
  if(QLIFT_MPI AND QLIFT_MPIEXEC AND NOT QLIFT_SANITIZE AND NOT QLIFT_SANITIZE_THREAD)
    foreach(mode bitwise-transforms bitwise-others failures)
      add_test(NAME mpi_${mode} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/cluster/mpi_test.sh $<TARGET_FILE:qlift>
                                        ${QLIFT_MPIEXEC} ${CMAKE_CURRENT_SOURCE_DIR}/tests/data ${mode})
      set_tests_properties(mpi_${mode} PROPERTIES TIMEOUT 300 LABELS mpi)
    endforeach()
  endif()
  # bench/quality --quick end to end (Python: numpy, scipy, pywt, h5py, matplotlib); exit 77 = skipped.
  add_test(NAME quality_smoke COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/scripts/quality_test.sh ${QLIFT_CLI_RUN})
  # Under qemu (a cross build) the emulated qlift is several times slower: bench/quality --quick
  # needs about 13 min there on a busy 2-core host.
  if(CMAKE_CROSSCOMPILING)
    set(QLIFT_QUALITY_TIMEOUT 2400)
  else()
    set(QLIFT_QUALITY_TIMEOUT 300)
  endif()
  set_tests_properties(quality_smoke PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT ${QLIFT_QUALITY_TIMEOUT})
endif()

# ---- benchmarks -------------------------------------------------------------------------
if(QLIFT_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  file(GLOB QLIFT_BENCH_SOURCES CONFIGURE_DEPENDS bench/*.cpp)
  if(QLIFT_BENCH_SOURCES)
    find_package(Eigen3 REQUIRED NO_MODULE)
    add_executable(qlift_bench ${QLIFT_BENCH_SOURCES})
    # qlift_api: bench/api_roundtrip.cpp times the public API (engine/api/qlift.hpp).
    target_link_libraries(qlift_bench PRIVATE qlift_api qlift_engine xsimd TBB::tbb benchmark::benchmark Eigen3::Eigen)
    if(QLIFT_BUILD_TESTS)
      # Smoke test so the bench binary cannot rot: one small kernel case, well under a second.
      add_test(NAME qlift_bench_smoke
               COMMAND qlift_bench --benchmark_filter=kernel/midpoint/float/scalar --benchmark_min_time=0.01)
      set_tests_properties(qlift_bench_smoke PROPERTIES TIMEOUT 30)
      # The instruction-count gate: bench/instructions runs its fixed set under valgrind
      # (callgrind) and fails on a rise of more than 3% over bench/baseline.json in any case; exit
      # 77 = skipped (no valgrind, no AVX2, or a toolchain other than the baseline's). Two
      # valgrind processes at a time. Not in sanitizer builds (no valgrind under ASan/TSan).
      if(NOT QLIFT_SANITIZE AND NOT QLIFT_SANITIZE_THREAD)
        add_test(NAME instructions_gate COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/bench/instructions --check
                                                --build ${CMAKE_BINARY_DIR} --out ${CMAKE_BINARY_DIR}/instructions.json)
        set_tests_properties(instructions_gate PROPERTIES LABELS bench SKIP_RETURN_CODE 77 TIMEOUT 1800 PROCESSORS 2)
      endif()
    endif()
  endif()
  # qlift_compression (bench/compression's program): qlift's clip codec against ACL 2.1.0, the
  # codec game engines use. ACL and its maths library RTM are header-only and read in place from
  # QLIFT_ACL_DIR (never copied into the repository); SYSTEM, so their warnings do not count.
  set(QLIFT_ACL_DIR "${CMAKE_SOURCE_DIR}/../shared/peers" CACHE PATH
      "Folder holding acl-2.1.0/ and rtm-2.2.0/ (for qlift_compression)")
  if(EXISTS "${QLIFT_ACL_DIR}/acl-2.1.0/includes/acl" AND EXISTS "${QLIFT_ACL_DIR}/rtm-2.2.0/includes/rtm")
    add_executable(qlift_compression bench/codec_vs_acl/main.cpp bench/codec_vs_acl/acl_codec.cpp)
    target_include_directories(qlift_compression SYSTEM PRIVATE "${QLIFT_ACL_DIR}/acl-2.1.0/includes"
                                                               "${QLIFT_ACL_DIR}/rtm-2.2.0/includes")
    target_link_libraries(qlift_compression PRIVATE qlift_io)
    if(QLIFT_BUILD_TESTS)
      # One small clip at 0.01 cm: the metric agrees with ACL's own to 1%, qlift is within its
      # bound, and each check catches its rule broken on purpose (tests/scripts/compression_test.py).
      add_test(NAME compression_bench COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/scripts/compression_test.py
                                              $<TARGET_FILE:qlift_compression>)
      set_tests_properties(compression_bench PROPERTIES LABELS bench TIMEOUT 120)
    endif()
  else()
    message(STATUS "qlift_compression (bench/compression) not built: no acl-2.1.0/includes/acl and "
                   "rtm-2.2.0/includes/rtm in QLIFT_ACL_DIR (${QLIFT_ACL_DIR})")
  endif()
endif()

# ---- fuzzing (scripts/fuzz; clang + libFuzzer) -------------------------------------------
option(QLIFT_FUZZ "Build the libFuzzer targets in tests/fuzz (needs clang)" OFF)
if(QLIFT_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
