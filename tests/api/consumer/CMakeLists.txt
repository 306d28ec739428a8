# A program outside qlift's tree that uses the installed library: find_package(qlift) ->
# qlift::qlift. Built by tests/api/install_test.sh against a temporary install prefix.
cmake_minimum_required(VERSION 3.25)
project(qlift_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(qlift 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE qlift::qlift)
