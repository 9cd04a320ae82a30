# Injected into every CMake package of the workspace by scripts/setup.sh through
#   colcon build --cmake-args -DCMAKE_PROJECT_INCLUDE=<this file>
#
# The ROS 2 Jazzy PyPI wheels export CMake targets whose INTERFACE_INCLUDE_DIRECTORIES
# name the Python and numpy include folders of the machine the wheels were built on
# (/opt/python/cp311-cp311/...). CMake refuses such targets at generate time. This file
# defers, to the end of configure, a rewrite of those two paths into this interpreter's
# own ones in every imported target. No installed file is touched.
include_guard(GLOBAL)

set(_TAIL_ILC_WHEEL_PY_INCLUDE "/opt/python/cp311-cp311/include/python3.11")
set(_TAIL_ILC_WHEEL_NUMPY_INCLUDE
    "/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include")

if(NOT TAIL_ILC_PYTHON_EXECUTABLE)
  find_program(TAIL_ILC_PYTHON_EXECUTABLE NAMES python3 python REQUIRED)
endif()
execute_process(
  COMMAND "${TAIL_ILC_PYTHON_EXECUTABLE}" -c
    "import sysconfig, numpy; print(sysconfig.get_paths()['include'] + ';' + numpy.get_include())"
  OUTPUT_VARIABLE _tail_ilc_includes OUTPUT_STRIP_TRAILING_WHITESPACE
  RESULT_VARIABLE _tail_ilc_rc)
if(NOT _tail_ilc_rc EQUAL 0)
  message(FATAL_ERROR "fix_wheel_include_dirs: cannot ask ${TAIL_ILC_PYTHON_EXECUTABLE} "
                      "for its include folders (is numpy installed?)")
endif()
list(GET _tail_ilc_includes 0 _TAIL_ILC_PY_INCLUDE)
list(GET _tail_ilc_includes 1 _TAIL_ILC_NUMPY_INCLUDE)

function(_tail_ilc_fix_directory dir)
  get_property(targets DIRECTORY "${dir}" PROPERTY IMPORTED_TARGETS)
  foreach(target IN LISTS targets)
    get_target_property(includes ${target} INTERFACE_INCLUDE_DIRECTORIES)
    if(includes AND includes MATCHES "/opt/python/cp311-cp311")
      string(REPLACE "${_TAIL_ILC_WHEEL_NUMPY_INCLUDE}" "${_TAIL_ILC_NUMPY_INCLUDE}"
             includes "${includes}")
      string(REPLACE "${_TAIL_ILC_WHEEL_PY_INCLUDE}" "${_TAIL_ILC_PY_INCLUDE}"
             includes "${includes}")
      set_target_properties(${target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${includes}")
    endif()
  endforeach()
  get_property(subdirs DIRECTORY "${dir}" PROPERTY SUBDIRECTORIES)
  foreach(subdir IN LISTS subdirs)
    _tail_ilc_fix_directory("${subdir}")
  endforeach()
endfunction()

function(_tail_ilc_fix_all)
  _tail_ilc_fix_directory("${CMAKE_SOURCE_DIR}")
endfunction()

cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL _tail_ilc_fix_all)
