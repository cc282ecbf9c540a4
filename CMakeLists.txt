cmake_minimum_required(VERSION 3.22)
project(manyeyes VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(MANYEYES_BUILD_TESTS "Build the test suite" ON)

find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio calib3d)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(octomap REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_program(FASTDDSGEN fastddsgen REQUIRED)

# Warnings on our own targets only.
add_library(manyeyes_warnings INTERFACE)
target_compile_options(manyeyes_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor)

# ---- IDL types, generated at build time by fastddsgen ------------------------------------
set(MANYEYES_IDL CameraFrame CameraInfo JointState AlterCommand ObjectDetections TrackedObject
    OccupancyMap Alarm SimTruth)
set(IDL_OUT ${CMAKE_BINARY_DIR}/idl_gen)
file(MAKE_DIRECTORY ${IDL_OUT})
set(IDL_SOURCES)
foreach(t IN LISTS MANYEYES_IDL)
  set(outs ${IDL_OUT}/${t}.cxx ${IDL_OUT}/${t}.h ${IDL_OUT}/${t}PubSubTypes.cxx ${IDL_OUT}/${t}PubSubTypes.h
      ${IDL_OUT}/${t}TypeObject.cxx ${IDL_OUT}/${t}TypeObject.h)
  add_custom_command(
    OUTPUT ${outs}
    COMMAND ${FASTDDSGEN} -typeobject -replace -cs -d ${IDL_OUT} ${CMAKE_SOURCE_DIR}/idl/${t}.idl
    DEPENDS ${CMAKE_SOURCE_DIR}/idl/${t}.idl
    COMMENT "fastddsgen ${t}.idl"
    VERBATIM)
  list(APPEND IDL_SOURCES ${IDL_OUT}/${t}.cxx ${IDL_OUT}/${t}PubSubTypes.cxx ${IDL_OUT}/${t}TypeObject.cxx)
endforeach()
add_library(manyeyes_idl STATIC ${IDL_SOURCES})
target_include_directories(manyeyes_idl PUBLIC $<BUILD_INTERFACE:${IDL_OUT}>)
target_link_libraries(manyeyes_idl PUBLIC fastrtps fastcdr)
set_target_properties(manyeyes_idl PROPERTIES POSITION_INDEPENDENT_CODE ON)
add_library(manyeyes::idl ALIAS manyeyes_idl)

# ---- pure computation: no DDS ------------------------------------------------------------
add_library(manyeyes_core STATIC
  components/core/src/time.cpp
  components/core/src/geometry.cpp
  components/core/src/rx130.cpp
  components/core/src/camera_model.cpp
  components/core/src/cell_config.cpp
  components/core/src/world_model.cpp
  components/core/src/scene_renderer.cpp
  components/core/src/alter_controller.cpp
  components/core/src/silhouette.cpp
  components/core/src/occupancy_grid.cpp
  components/core/src/kalman.cpp
  components/core/src/tracker_logic.cpp
  components/core/src/lunge.cpp
  components/core/src/commander_logic.cpp)
target_include_directories(manyeyes_core PUBLIC components/core/include)
target_link_libraries(manyeyes_core
  PUBLIC Eigen3::Eigen opencv_core opencv_imgproc
  PRIVATE yaml-cpp manyeyes_warnings)
add_library(manyeyes::core ALIAS manyeyes_core)

# ---- storage: MCAP recordings (no DDS) ---------------------------------------------------
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
add_library(manyeyes_storage STATIC
  components/storage/src/mcap.cpp
  components/storage/src/mcap_reader.cpp)
target_include_directories(manyeyes_storage PUBLIC components/storage/include)
target_link_libraries(manyeyes_storage PRIVATE PkgConfig::ZSTD manyeyes_warnings)
add_library(manyeyes::storage ALIAS manyeyes_storage)

# ---- DDS framework: contracts, nodes, alarms ---------------------------------------------
add_library(manyeyes_framework STATIC
  components/framework/src/contracts.cpp
  components/framework/src/alarm_book.cpp
  components/framework/src/node.cpp
  components/framework/src/conversions.cpp)
target_include_directories(manyeyes_framework PUBLIC components/framework/include)
target_link_libraries(manyeyes_framework
  PUBLIC manyeyes::core manyeyes::idl fastrtps nlohmann_json::nlohmann_json
  PRIVATE manyeyes_warnings)
add_library(manyeyes::framework ALIAS manyeyes_framework)

# ---- components: thin DDS glue over the core ---------------------------------------------
add_library(manyeyes_components STATIC
  components/world/world_component.cpp
  components/robot/robot_component.cpp
  components/camera_array/camera_array_component.cpp
  components/occupancy/occupancy_component.cpp
  components/tracker/tracker_component.cpp
  components/commander/commander_component.cpp
  components/evaluator/evaluator.cpp
  components/cli/registry.cpp
  components/cli/bench.cpp)
target_include_directories(manyeyes_components PUBLIC components)
target_link_libraries(manyeyes_components
  PUBLIC manyeyes::framework opencv_imgcodecs ${OCTOMAP_LIBRARIES}
  PRIVATE manyeyes_warnings)
target_include_directories(manyeyes_components PUBLIC ${OCTOMAP_INCLUDE_DIRS})
add_library(manyeyes::components ALIAS manyeyes_components)

add_executable(manyeyes components/cli/main.cpp)
target_link_libraries(manyeyes PRIVATE manyeyes::components CLI11::CLI11 manyeyes_warnings)

if(MANYEYES_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
