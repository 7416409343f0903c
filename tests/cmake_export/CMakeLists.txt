# A project that uses an installed regrasp (tests/cmake_export/run.cmake installs it into a
# temporary prefix and builds this against it): the planner alone, without MuJoCo, and the
# physics replay on top of it.
cmake_minimum_required(VERSION 3.16)
project(regrasp_consumer LANGUAGES CXX)
find_package(regrasp 0.1 REQUIRED)
if(NOT regrasp_physics_FOUND OR NOT TARGET regrasp::physics)
  message(FATAL_ERROR "the installed regrasp has no regrasp::physics")
endif()
add_executable(plan_baton plan_baton.cpp)
target_link_libraries(plan_baton PRIVATE regrasp::planner)
add_executable(replay_baton replay_baton.cpp)
target_link_libraries(replay_baton PRIVATE regrasp::physics)
