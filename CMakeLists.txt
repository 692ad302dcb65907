# planar_pm's compiled core (planar_pm._compiled), built by scikit-build-core
# against the Pinocchio C++ library of the installed `pin` wheel (its cmeel
# prefix has the headers, the shared libraries and the CMake package config);
# Eigen's headers come from cmeel-eigen, the bindings from nanobind. Without a
# C++ compiler the package installs without it and runs on the Python path.
cmake_minimum_required(VERSION 3.18)
project(planar_pm_compiled LANGUAGES NONE)

include(CheckLanguage)
check_language(CXX)
if(NOT CMAKE_CXX_COMPILER)
  message(WARNING "planar_pm: no C++ compiler found; installing the Python path only")
  return()
endif()
enable_language(CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)
# the prefixes of the build environment's wheels: Pinocchio (cmeel), Eigen
# (cmeel-eigen), nanobind
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c "import sys, pathlib; print(';'.join(str(p / 'cmeel.prefix') for p in map(pathlib.Path, sys.path) if (p / 'cmeel.prefix').is_dir()))"
  OUTPUT_VARIABLE _cmeel_prefixes OUTPUT_STRIP_TRAILING_WHITESPACE)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
  OUTPUT_VARIABLE _nanobind_dir OUTPUT_STRIP_TRAILING_WHITESPACE)
list(APPEND CMAKE_PREFIX_PATH ${_cmeel_prefixes} "${_nanobind_dir}"
     "${CMAKE_CURRENT_SOURCE_DIR}/cmake/stubs")
foreach(_p IN LISTS _cmeel_prefixes)
  if(EXISTS "${_p}/lib/urdfdom/cmake")
    set(urdfdom_DIR "${_p}/lib/urdfdom/cmake")
  endif()
endforeach()

find_package(nanobind CONFIG REQUIRED)
find_package(pinocchio REQUIRED)

# NOMINSIZE: nanobind adds -Os by default, which costs Eigen and Pinocchio a factor of
# two; the hot path wants -O3
nanobind_add_module(_compiled NB_STATIC NOMINSIZE csrc/closed_chain.cpp)
# pinocchio::pinocchio brings the compile definitions its headers need
target_link_libraries(_compiled PRIVATE pinocchio::pinocchio)
# no -march=native: Eigen's alignment must match the prebuilt libpinocchio
install(TARGETS _compiled LIBRARY DESTINATION planar_pm)
if(SKBUILD_STATE STREQUAL "editable")
  # an editable install imports planar_pm from the source tree when it is on
  # sys.path first (python -m pytest from the checkout): keep a copy there too
  add_custom_command(TARGET _compiled POST_BUILD
    COMMAND ${CMAKE_COMMAND} -E copy "$<TARGET_FILE:_compiled>" "${CMAKE_CURRENT_SOURCE_DIR}/planar_pm/")
endif()
