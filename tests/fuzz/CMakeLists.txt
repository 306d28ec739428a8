# libFuzzer targets (clang only): configure with
#   cmake -S . -B build-fuzz -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DQLIFT_FUZZ=ON
# and run them with scripts/fuzz. The io sources are compiled a second time here, instrumented
# for coverage and ASan+UBSan, so the library targets of the main build stay as they are.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "QLIFT_FUZZ needs clang (libFuzzer): configure with "
                      "-DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++")
endif()

set(QLIFT_FUZZ_SANITIZERS "address,undefined" CACHE STRING "Sanitizers for the fuzz targets")
set(qlift_fuzz_compile -g -fno-omit-frame-pointer -fsanitize=fuzzer-no-link,${QLIFT_FUZZ_SANITIZERS}
                       -fno-sanitize-recover=undefined)
set(qlift_fuzz_link -fsanitize=fuzzer,${QLIFT_FUZZ_SANITIZERS})

# A copy of qlift_io compiled with `flags`: its sources, include folders, definitions and
# libraries, whatever they are now (QLIFT_IO_SOURCES is the top-level glob of io/*.cpp), so the
# copy follows qlift_io's changes.
function(qlift_io_copy name)
  add_library(${name} STATIC ${QLIFT_IO_SOURCES})
  foreach(prop INCLUDE_DIRECTORIES COMPILE_DEFINITIONS LINK_LIBRARIES
               INTERFACE_INCLUDE_DIRECTORIES INTERFACE_COMPILE_DEFINITIONS INTERFACE_LINK_LIBRARIES)
    get_target_property(value qlift_io ${prop})
    if(value)
      set_property(TARGET ${name} PROPERTY ${prop} "${value}")
    endif()
  endforeach()
  target_compile_options(${name} PRIVATE ${ARGN})
endfunction()

qlift_io_copy(qlift_io_fuzz ${qlift_fuzz_compile})

foreach(name fuzz_bvh fuzz_archive fuzz_codec)
  add_executable(${name} ${name}.cpp)
  target_include_directories(${name} PRIVATE ${HDF5_C_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS})
  target_compile_definitions(${name} PRIVATE ${HDF5_C_DEFINITIONS} ${HDF5_DEFINITIONS})
  target_compile_options(${name} PRIVATE ${qlift_fuzz_compile})
  target_link_options(${name} PRIVATE ${qlift_fuzz_link})
  target_link_libraries(${name} PRIVATE qlift_io_fuzz ${HDF5_C_LIBRARIES})
endforeach()

# fuzz_schema builds an HDF5 file for every input, and under AddressSanitizer's allocator
# Debian's HDF5 takes about 40 times as long to create and open one (its half-megabyte metadata
# cache and many small blocks per file): UndefinedBehaviorSanitizer only, on its own copy of the
# io sources. Memory errors are fuzz_archive's to find (and the sanitizer suite's).
set(qlift_fuzz_ub_compile -g -fno-omit-frame-pointer -fsanitize=fuzzer-no-link,undefined -fno-sanitize-recover=undefined)
qlift_io_copy(qlift_io_fuzz_ub ${qlift_fuzz_ub_compile})
add_executable(fuzz_schema fuzz_schema.cpp)
target_include_directories(fuzz_schema PRIVATE ${HDF5_C_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS})
target_compile_definitions(fuzz_schema PRIVATE ${HDF5_C_DEFINITIONS} ${HDF5_DEFINITIONS})
target_compile_options(fuzz_schema PRIVATE ${qlift_fuzz_ub_compile})
target_link_options(fuzz_schema PRIVATE -fsanitize=fuzzer,undefined)
target_link_libraries(fuzz_schema PRIVATE qlift_io_fuzz_ub ${HDF5_C_LIBRARIES})
