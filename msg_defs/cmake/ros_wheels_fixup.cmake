# Injected with -DCMAKE_PROJECT_INCLUDE only when building against the ros-* PyPI wheels;
# a colcon build on a stock ROS 2 install never reads this file.
#
# The wheels' exported *__rosidl_generator_py targets list the Python and NumPy include
# directories of the machine that built them (/opt/python/...), which do not exist here.
# CMake rejects imported targets with missing include paths at generate time, so once every
# find_package() has run, re-point those entries at this interpreter's directories.

execute_process(
  COMMAND "${Python3_EXECUTABLE}" -c
    "import sysconfig, numpy; print(sysconfig.get_paths()['include'] + ';' + numpy.get_include())"
  OUTPUT_VARIABLE _mtc_py_includes
  OUTPUT_STRIP_TRAILING_WHITESPACE
  COMMAND_ERROR_IS_FATAL ANY)
list(GET _mtc_py_includes 0 MTC_PYTHON_INCLUDE_DIR)
list(GET _mtc_py_includes 1 MTC_NUMPY_INCLUDE_DIR)

function(_mtc_repoint_wheel_includes)
  get_property(_targets DIRECTORY "${CMAKE_SOURCE_DIR}" PROPERTY IMPORTED_TARGETS)
  foreach(_target IN LISTS _targets)
    get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT _dirs)
      continue()
    endif()
    list(TRANSFORM _dirs REPLACE "^/opt/python/[^/]+/include/python[0-9.]+$"
      "${MTC_PYTHON_INCLUDE_DIR}")
    list(TRANSFORM _dirs REPLACE "^/opt/python/.*/numpy/_core/include$"
      "${MTC_NUMPY_INCLUDE_DIR}")
    set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_dirs}")
  endforeach()
endfunction()

cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL _mtc_repoint_wheel_includes)
