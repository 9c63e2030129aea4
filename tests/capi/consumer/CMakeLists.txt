# A downstream project: builds tests/capi/test_capi.c against an INSTALLED spreadsim (CMAKE_PREFIX_PATH).
cmake_minimum_required(VERSION 3.16)
project(spreadsim_capi_consumer LANGUAGES C)
set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
find_package(spreadsim 0.1 REQUIRED CONFIG)
find_package(Threads REQUIRED)
add_executable(test_capi ${CMAKE_CURRENT_SOURCE_DIR}/../test_capi.c)
# mkdtemp and friends are POSIX, not C99.
target_compile_definitions(test_capi PRIVATE _POSIX_C_SOURCE=200809L)
target_compile_options(test_capi PRIVATE -Wall -Wextra -Werror -pedantic)
target_link_libraries(test_capi PRIVATE spreadsim::spreadsim Threads::Threads m)
