# The C API: libspreadsim.so (target spreadsim_c; the CLI executable owns the name `spreadsim`), its header, a
# CMake package (find_package(spreadsim) -> spreadsim::spreadsim) and a pkg-config file. Included from the top
# level with add_subdirectory(runtime/capi). Everything installs in the component `spreadsim_capi`.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# The header's version macros must match the project version (the library also checks it at compile time).
file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/spreadsim.h _spreadsim_h_version REGEX "#define SPREADSIM_VERSION_STRING ")
if(NOT _spreadsim_h_version MATCHES "\"${PROJECT_VERSION}\"")
  message(FATAL_ERROR "runtime/capi/spreadsim.h: SPREADSIM_VERSION_STRING is not \"${PROJECT_VERSION}\"")
endif()

add_library(spreadsim_c SHARED spreadsim_capi.cpp)
add_library(spreadsim::spreadsim ALIAS spreadsim_c)
set_target_properties(spreadsim_c PROPERTIES
  OUTPUT_NAME spreadsim
  EXPORT_NAME spreadsim
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}
  C_VISIBILITY_PRESET hidden
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)
target_compile_features(spreadsim_c PRIVATE cxx_std_20)
target_compile_definitions(spreadsim_c PRIVATE SPREADSIM_C_BUILDING)
target_link_libraries(spreadsim_c PRIVATE spreadsim_runtime)
# The static runtime (and the C++ standard library's inline code) is compiled with default visibility: the
# version script keeps only the spreadsim_* API in the dynamic symbol table.
set(_spreadsim_map ${CMAKE_CURRENT_SOURCE_DIR}/spreadsim.map)
target_link_options(spreadsim_c PRIVATE "LINKER:--version-script=${_spreadsim_map}")
if(SPREADSIM_SANITIZE)
  # Repeats the top level's flags so the library is instrumented wherever this directory is added.
  target_compile_options(spreadsim_c PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(spreadsim_c PRIVATE -fsanitize=address,undefined)
else()
  target_link_options(spreadsim_c PRIVATE "LINKER:--no-undefined")
endif()
set_property(TARGET spreadsim_c APPEND PROPERTY LINK_DEPENDS ${_spreadsim_map})
target_sources(spreadsim_c PUBLIC FILE_SET HEADERS BASE_DIRS ${CMAKE_CURRENT_SOURCE_DIR} FILES spreadsim.h)
target_include_directories(spreadsim_c INTERFACE $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)

set(_spreadsim_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/spreadsim)
install(TARGETS spreadsim_c EXPORT spreadsimTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT spreadsim_capi
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT spreadsim_capi
  FILE_SET HEADERS DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/spreadsim COMPONENT spreadsim_capi)
install(EXPORT spreadsimTargets NAMESPACE spreadsim:: DESTINATION ${_spreadsim_cmake_dir}
  COMPONENT spreadsim_capi)
configure_package_config_file(spreadsimConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/spreadsimConfig.cmake
  INSTALL_DESTINATION ${_spreadsim_cmake_dir})
# 0.x: a minor version may break the API.
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/spreadsimConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/spreadsimConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/spreadsimConfigVersion.cmake
  DESTINATION ${_spreadsim_cmake_dir} COMPONENT spreadsim_capi)
# Relocatable: the prefix is found from the .pc file's own location.
file(RELATIVE_PATH SPREADSIM_PC_TO_PREFIX /prefix/${CMAKE_INSTALL_LIBDIR}/pkgconfig /prefix)
string(REGEX REPLACE "/$" "" SPREADSIM_PC_TO_PREFIX "${SPREADSIM_PC_TO_PREFIX}")
configure_file(spreadsim.pc.in ${CMAKE_CURRENT_BINARY_DIR}/spreadsim.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/spreadsim.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig
  COMPONENT spreadsim_capi)

# The gtest driver (tests/capi/test_capi_driver.cpp, made by the top level's test loop) installs this library
# and builds a C consumer against it: it needs the library built and a few paths. The test target is defined
# after this directory, so the wiring runs at the end of the top-level directory.
function(spreadsim_capi_wire_tests)
  if(TARGET test_capi_driver)
    add_dependencies(test_capi_driver spreadsim_c)
    target_compile_definitions(test_capi_driver PRIVATE
      SPREADSIM_BUILD_DIR="${CMAKE_BINARY_DIR}"
      SPREADSIM_CMAKE_COMMAND="${CMAKE_COMMAND}"
      SPREADSIM_C_COMPILER="${CMAKE_C_COMPILER}"
      SPREADSIM_C_LIBRARY="$<TARGET_FILE:spreadsim_c>"
      SPREADSIM_CAPI_SANITIZE=$<BOOL:${SPREADSIM_SANITIZE}>)
  endif()
endfunction()
if(TARGET test_capi_driver)
  spreadsim_capi_wire_tests()
else()
  cmake_language(DEFER DIRECTORY ${CMAKE_SOURCE_DIR} CALL spreadsim_capi_wire_tests)
endif()
