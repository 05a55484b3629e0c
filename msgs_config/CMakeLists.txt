cmake_minimum_required(VERSION 3.16)
project(lss_msgs)

# Builds with colcon (package.xml) and with pip (pyproject.toml, scikit-build-core),
# both against the ROS 2 Jazzy wheels from PyPI; see ros2_ws/README.md.

# With the PyPI wheels the ROS prefix is the root of the venv (or of pip's
# isolated build env) that holds ament_package; pip runs CMake without that
# venv's bin/ on PATH, so CMake would not find it by itself.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
execute_process(
  COMMAND "${Python3_EXECUTABLE}" -c
    "import pathlib, ament_package; print(pathlib.Path(ament_package.__file__).resolve().parents[4])"
  OUTPUT_VARIABLE _lss_python_ros_prefix
  OUTPUT_STRIP_TRAILING_WHITESPACE
  RESULT_VARIABLE _lss_result
  ERROR_QUIET)
if(_lss_result EQUAL 0 AND EXISTS "${_lss_python_ros_prefix}/share/ament_cmake")
  list(APPEND CMAKE_PREFIX_PATH "${_lss_python_ros_prefix}")
endif()

find_package(ament_cmake REQUIRED)

# rosidl looks the typesupports up in the ament index only through the
# AMENT_PREFIX_PATH environment variable.  The pip wheels set none, so add
# the prefix that holds ament_cmake (the venv root, or pip's isolated build
# env) when it is missing.
get_filename_component(_lss_ament_prefix "${ament_cmake_DIR}/../../.." ABSOLUTE)
if(DEFINED ENV{AMENT_PREFIX_PATH})
  string(REPLACE ":" ";" _lss_prefixes "$ENV{AMENT_PREFIX_PATH}")
else()
  set(_lss_prefixes "")
endif()
if(NOT _lss_ament_prefix IN_LIST _lss_prefixes)
  list(APPEND _lss_prefixes "${_lss_ament_prefix}")
  string(REPLACE ";" ":" _lss_joined "${_lss_prefixes}")
  set(ENV{AMENT_PREFIX_PATH} "${_lss_joined}")
  message(STATUS "lss_msgs: AMENT_PREFIX_PATH=$ENV{AMENT_PREFIX_PATH}")
endif()

find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(rcl_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/SubstructureMeasurement.msg"
  "msg/ControlCommand.msg"
  "msg/SubstructureInfo.msg"
  "msg/AssemblyState.msg"
  "msg/StepAck.msg"
  "msg/PlantStep.msg"
  "msg/ControllerHostAnnouncement.msg"
  "msg/ControlCommandBatch.msg"
  "srv/AppendSubstructure.srv"
  "srv/ManagerControl.srv"
  "srv/SwitchControlLaw.srv"
  "srv/LoadController.srv"
  "srv/UnloadController.srv"
  "srv/ListControllers.srv"
  DEPENDENCIES std_msgs builtin_interfaces rcl_interfaces
)

# The wheels' exported CMake targets carry the include dirs of the machine
# that built them (/opt/python/cp3XX-cp3XX/include/python3.X and NumPy's),
# and CMake refuses imported targets with non-existent include paths.
# Replace the missing Python/NumPy dirs with this interpreter's ones.
find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)
get_property(_lss_imported DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(_tgt IN LISTS _lss_imported)
  get_target_property(_dirs ${_tgt} INTERFACE_INCLUDE_DIRECTORIES)
  if(NOT _dirs)
    continue()
  endif()
  set(_fixed "")
  set(_changed FALSE)
  foreach(_dir IN LISTS _dirs)
    if(NOT _dir MATCHES "^\\$<" AND NOT EXISTS "${_dir}")
      if(_dir MATCHES "numpy")
        list(APPEND _fixed ${Python3_NumPy_INCLUDE_DIRS})
        set(_changed TRUE)
        continue()
      elseif(_dir MATCHES "include/python3")
        list(APPEND _fixed ${Python3_INCLUDE_DIRS})
        set(_changed TRUE)
        continue()
      endif()
    endif()
    list(APPEND _fixed "${_dir}")
  endforeach()
  if(_changed)
    list(REMOVE_DUPLICATES _fixed)
    set_target_properties(${_tgt} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_fixed}")
    message(STATUS "lss_msgs: fixed stale Python/NumPy include dirs of ${_tgt}")
  endif()
endforeach()

install(DIRECTORY config launch
  DESTINATION share/${PROJECT_NAME}
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
