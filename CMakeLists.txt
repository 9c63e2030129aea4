cmake_minimum_required(VERSION 3.25)
project(spreadsim VERSION 0.1.4 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SPREADSIM_NATIVE "Compile Release builds for the host's instruction set (-march=native)" ON)
option(SPREADSIM_BUILD_TESTS "Build the test suite" ON)
option(SPREADSIM_BUILD_BENCHMARKS "Build the benchmarks" ON)
option(SPREADSIM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

# Every dependency is a Debian package; a missing one names its apt package.
macro(spreadsim_require pkg apt)
  find_package(${pkg} ${ARGN} QUIET)
  if(NOT ${pkg}_FOUND)
    message(FATAL_ERROR "spreadsim needs ${pkg}: install it with `apt-get install ${apt}`")
  endif()
endmacro()
spreadsim_require(TBB libtbb-dev CONFIG)
spreadsim_require(Eigen3 libeigen3-dev CONFIG)
spreadsim_require(HDF5 libhdf5-dev COMPONENTS C)
spreadsim_require(CLI11 libcli11-dev CONFIG)
spreadsim_require(tomlplusplus libtomlplusplus-dev CONFIG)
spreadsim_require(nlohmann_json nlohmann-json3-dev CONFIG)
if(SPREADSIM_BUILD_TESTS)
  spreadsim_require(GTest libgtest-dev)
endif()

add_compile_options(-Wall -Wextra -Wno-unused-parameter)
if(SPREADSIM_NATIVE AND CMAKE_BUILD_TYPE STREQUAL "Release")
  add_compile_options(-march=native)
endif()
# No -ffast-math: results must be bitwise reproducible and NaN checks must work.
# No contraction of a * b + c into one fused multiply-add either: GCC fuses where inlining and common
# subexpressions let it, so a refactor that changes no arithmetic could change the result's last bits, and
# a build with FMA (-march=native) would differ from one without. With it off, the headline checkpoint gives
# the same state hash from an AVX-512 build and a baseline x86-64 build, at no measured cost
# (benchmarks/README.md, "Contraction off").
add_compile_options(-ffp-contract=off)
add_compile_options($<$<CONFIG:Release>:-fno-math-errno>)
if(SPREADSIM_SANITIZE)
  # UBSan findings abort (no recovery), so a sanitizer run fails on undefined behaviour instead of printing it.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined -fno-sanitize-recover=all)
endif()

# kernels/: header-only pure functions (no TBB, no I/O).
add_library(spreadsim_kernels INTERFACE)
target_include_directories(spreadsim_kernels INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})

# runtime/: device, storage, cells, neighbours, history, scene, stages, I/O, sweeps (runtime/sweep: grids, Slurm).
file(GLOB_RECURSE SPREADSIM_RUNTIME_SOURCES CONFIGURE_DEPENDS runtime/*.cpp)
list(FILTER SPREADSIM_RUNTIME_SOURCES EXCLUDE REGEX "runtime/capi/")
add_library(spreadsim_runtime STATIC ${SPREADSIM_RUNTIME_SOURCES})
set_target_properties(spreadsim_runtime PROPERTIES POSITION_INDEPENDENT_CODE ON)
# The drift's kernel vectorises only where GCC may if-convert floating-point selects (no value changes:
# runtime/engine/kick_drift.cpp).
set_source_files_properties(runtime/engine/kick_drift.cpp tests/unit/test_kick_drift_block.cpp
                            PROPERTIES COMPILE_OPTIONS -fno-trapping-math)
target_include_directories(spreadsim_runtime PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${HDF5_INCLUDE_DIRS})
# Eigen: the powder fit's least-squares algebra (runtime/setup/powder.cpp); no header of the runtime includes it.
target_link_libraries(spreadsim_runtime PUBLIC spreadsim_kernels nlohmann_json::nlohmann_json
  PRIVATE TBB::tbb tomlplusplus::tomlplusplus Eigen3::Eigen ${HDF5_C_LIBRARIES})
target_compile_definitions(spreadsim_runtime PUBLIC SPREADSIM_VERSION="${PROJECT_VERSION}"
  SPREADSIM_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")

# tools/: the CLI.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tools/spreadsim_cli.cpp)
  add_executable(spreadsim tools/spreadsim_cli.cpp)
  target_link_libraries(spreadsim PRIVATE spreadsim_runtime CLI11::CLI11)
endif()

# runtime/capi/: the C API, libspreadsim.so with its CMake package and pkg-config files.
add_subdirectory(runtime/capi)

if(SPREADSIM_BUILD_BENCHMARKS)
  file(GLOB SPREADSIM_BENCH_SOURCES CONFIGURE_DEPENDS benchmarks/bench_*.cpp)
  foreach(src ${SPREADSIM_BENCH_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE spreadsim_runtime CLI11::CLI11)
  endforeach()
endif()

if(SPREADSIM_BUILD_TESTS)
  enable_testing()
  include(GoogleTest)
  # One executable per test file: tests/<tier>/test_<area>.cpp. The tier is a ctest label;
  # "validation" is the long tier, left out of the default run (ctest -LE validation).
  file(GLOB_RECURSE SPREADSIM_TEST_SOURCES CONFIGURE_DEPENDS tests/*/test_*.cpp)
  foreach(src ${SPREADSIM_TEST_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    get_filename_component(dir ${src} DIRECTORY)
    get_filename_component(tier ${dir} NAME)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE spreadsim_runtime GTest::gtest GTest::gtest_main)
    if(tier STREQUAL "slurm")
      # The slurm tier (tests/slurm, README "Running a study on a cluster"): its tests share the host's cores with
      # the jobs they submit, so they run one at a time. Not in the default run (-LE "validation|slurm"): the
      # real-Slurm tests need root and start daemons; .ci/run runs the tier on its own.
      gtest_discover_tests(${name} PROPERTIES LABELS ${tier} RUN_SERIAL TRUE DISCOVERY_TIMEOUT 60)
    else()
      gtest_discover_tests(${name} PROPERTIES LABELS ${tier} DISCOVERY_TIMEOUT 60)
    endif()
  endforeach()
  # The campaign's tools (tests/tools/*.py, Python with h5py and matplotlib as tools/ uses): the case list
  # checked case by case, the queue's protocol, the pictures from a micro campaign, the tables from a
  # hand-made results tree, the pile's history from a hand-made result, the checkpoint converter of the A/B
  # against older builds; and each study family's sweep file (results/sweeps/) parsed case by case and
  # `spreadsim check`ed value by value.
  if(TARGET spreadsim)
    add_test(NAME campaign_runner COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tests/tools/test_campaign_runner.py)
    foreach(py_test study_tables pile_history)
      add_test(NAME ${py_test} COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tests/tools/test_${py_test}.py)
    endforeach()
    foreach(py_test campaign_cases study_plots checkpoint_as_v3)
      add_test(NAME ${py_test}
               COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tests/tools/test_${py_test}.py $<TARGET_FILE:spreadsim>)
    endforeach()
    set_tests_properties(campaign_runner campaign_cases study_plots study_tables pile_history checkpoint_as_v3 PROPERTIES LABELS integration)
    file(GLOB SPREADSIM_SWEEP_FILES CONFIGURE_DEPENDS results/sweeps/family*.sh)
    foreach(sweep_file ${SPREADSIM_SWEEP_FILES})
      get_filename_component(family ${sweep_file} NAME_WE)
      add_test(NAME sweep_file_${family}
               COMMAND ${CMAKE_COMMAND} -E env SPREADSIM=$<TARGET_FILE:spreadsim>
                       SWEEP_OUT=${CMAKE_CURRENT_BINARY_DIR}/sweep_check/${family} bash ${sweep_file} check)
      set_tests_properties(sweep_file_${family} PROPERTIES LABELS integration FAIL_REGULAR_EXPRESSION "FAILED")
    endforeach()
  endif()
  # The folders include each other without a cycle (ARCHITECTURE.md, "Layers").
  add_test(NAME folder_includes COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tools/check_folder_includes.sh)
  set_tests_properties(folder_includes PROPERTIES LABELS unit)
  foreach(cli_test test_cli test_checkpoint test_reliability test_slurm_script test_slurm_cluster)
    if(TARGET ${cli_test} AND TARGET spreadsim)
      add_dependencies(${cli_test} spreadsim)  # these tests run the built binary
    endif()
  endforeach()
endif()
