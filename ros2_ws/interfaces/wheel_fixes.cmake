# Included into each interface package's project() by ros2_ws/build_interfaces.py
# (CMAKE_PROJECT_INCLUDE), so the packages' CMakeLists stay as upstream's.
#
# The PyPI ROS wheels were built in a manylinux image: their exported *__rosidl_generator_py targets
# name that image's Python and numpy include folders (/opt/python/cp3XX-cp3XX/...), which do not
# exist here, and CMake refuses to generate with an imported target that includes a missing path.
# At the end of the configure step (when every dependency has been found), such paths are replaced
# by this interpreter's: HYDRO_PYTHON_INCLUDE and HYDRO_NUMPY_INCLUDE, passed by the build script.
function(_hydro_fix_wheel_include_dirs)
  get_property(targets DIRECTORY "${CMAKE_SOURCE_DIR}" PROPERTY IMPORTED_TARGETS)
  foreach(target IN LISTS targets)
    get_target_property(dirs ${target} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT dirs)
      continue()
    endif()
    set(fixed "")
    set(changed FALSE)
    foreach(dir IN LISTS dirs)
      if(NOT dir MATCHES "^\\$<" AND NOT EXISTS "${dir}")
        if(dir MATCHES "/numpy/(_core/)?include$")
          set(dir "${HYDRO_NUMPY_INCLUDE}")
          set(changed TRUE)
        elseif(dir MATCHES "/include/python3\\.[0-9]+$")
          set(dir "${HYDRO_PYTHON_INCLUDE}")
          set(changed TRUE)
        endif()
      endif()
      list(APPEND fixed "${dir}")
    endforeach()
    if(changed)
      set_target_properties(${target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${fixed}")
    endif()
  endforeach()
endfunction()

if(NOT HYDRO_PYTHON_INCLUDE OR NOT HYDRO_NUMPY_INCLUDE)
  message(FATAL_ERROR "wheel_fixes.cmake: HYDRO_PYTHON_INCLUDE and HYDRO_NUMPY_INCLUDE must be set")
endif()
cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL _hydro_fix_wheel_include_dirs)
