# Passed to colcon as -DCMAKE_PROJECT_INCLUDE=<this file> when ROS 2 comes from PyPI wheels.
#
# The ros-jazzy-* wheels export CMake targets whose INTERFACE_INCLUDE_DIRECTORIES name the
# wheel build machine's Python (/opt/python/cp311-cp311/...). CMake refuses include paths
# that do not exist, so at the end of configuration every imported target's entries under
# /opt/python/ are rewritten to this machine's Python and NumPy include directories.
include_guard(GLOBAL)

set(Python3_FIND_VIRTUALENV FIRST)
find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)

function(heli_fix_wheel_include_dirs)
  get_property(_targets DIRECTORY "${CMAKE_SOURCE_DIR}" PROPERTY IMPORTED_TARGETS)
  foreach(_t IN LISTS _targets)
    get_target_property(_dirs ${_t} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT _dirs)
      continue()
    endif()
    set(_new "")
    set(_changed FALSE)
    foreach(_d IN LISTS _dirs)
      if(_d MATCHES "^/opt/python/.*numpy")
        list(APPEND _new ${Python3_NumPy_INCLUDE_DIRS})
        set(_changed TRUE)
      elseif(_d MATCHES "^/opt/python/")
        list(APPEND _new ${Python3_INCLUDE_DIRS})
        set(_changed TRUE)
      else()
        list(APPEND _new "${_d}")
      endif()
    endforeach()
    if(_changed)
      list(REMOVE_DUPLICATES _new)
      set_target_properties(${_t} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_new}")
    endif()
  endforeach()
endfunction()

cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL heli_fix_wheel_include_dirs)
