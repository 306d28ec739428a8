# The Python module `qlift` (pybind11 over engine/api/qlift.hpp). Included by the top-level
# CMakeLists.txt when pybind11 and Python 3 are found, outside sanitizer and fuzz builds.
# Importable from the build tree with PYTHONPATH=<build>/python; `cmake --install` puts it in
# QLIFT_PYTHON_INSTALL_DIR (default: the interpreter's site folder below the install prefix).

# NO_EXTRAS: no link-time optimization (GCC 12 warns falsely inside std::string when LTO inlines it).
pybind11_add_module(qlift_python MODULE NO_EXTRAS qlift_module.cpp decomposition.cpp archive_jobs.cpp)
target_link_libraries(qlift_python PRIVATE qlift_api)
set_target_properties(qlift_python PROPERTIES OUTPUT_NAME qlift LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
# The stub (editors' completion) beside the module, in the build tree and installed.
add_custom_command(TARGET qlift_python POST_BUILD
                   COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/qlift.pyi
                           ${CMAKE_BINARY_DIR}/python/qlift.pyi)

if(NOT QLIFT_PYTHON_INSTALL_DIR)
  # Debian's interpreter looks in <prefix>/lib/python3.X/dist-packages for prefix /usr/local;
  # other interpreters in .../site-packages.
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import sysconfig; print(sysconfig.get_path('platlib'))"
                  OUTPUT_VARIABLE _qlift_platlib OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(_qlift_platlib MATCHES "dist-packages")
    set(_qlift_site dist-packages)
  else()
    set(_qlift_site site-packages)
  endif()
  set(QLIFT_PYTHON_INSTALL_DIR "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/${_qlift_site}"
      CACHE STRING "Where cmake --install puts the Python module (relative: below CMAKE_INSTALL_PREFIX)")
endif()
install(TARGETS qlift_python LIBRARY DESTINATION ${QLIFT_PYTHON_INSTALL_DIR})
install(FILES qlift.pyi DESTINATION ${QLIFT_PYTHON_INSTALL_DIR})
