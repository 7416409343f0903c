# regrasp::planner: the Ipopt contact optimiser and the OMPL sequence planner (Ipopt, OMPL, Boost
# and Threads are private dependencies: no header of theirs is in an installed one).
# regrasp::physics: the MuJoCo physics replay (physics*.cpp: the replay, its controllers and its
# Monte Carlo trials, which run replays on std::threads), on top of the planner, so that linking
# the planner does not pull in MuJoCo.
find_package(mujoco REQUIRED)
file(GLOB REGRASP_PLANNER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
file(GLOB REGRASP_PHYSICS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/physics*.cpp)
list(REMOVE_ITEM REGRASP_PLANNER_SOURCES ${REGRASP_PHYSICS_SOURCES})

add_library(regrasp_planner ${REGRASP_PLANNER_SOURCES})
add_library(regrasp::planner ALIAS regrasp_planner)
target_compile_features(regrasp_planner PUBLIC cxx_std_17)
target_include_directories(regrasp_planner PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:include/regrasp> $<INSTALL_INTERFACE:include>)
target_include_directories(regrasp_planner SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})
target_link_libraries(regrasp_planner PUBLIC regrasp_core PRIVATE PkgConfig::IPOPT ${OMPL_LIBRARIES}
  Boost::serialization Boost::filesystem Boost::system Threads::Threads)
target_compile_options(regrasp_planner PRIVATE -Wall -Wextra)
# regrasp::planner when installed; position-independent, like the core, for the Python module.
set_target_properties(regrasp_planner PROPERTIES EXPORT_NAME planner POSITION_INDEPENDENT_CODE ON)

add_library(regrasp_physics ${REGRASP_PHYSICS_SOURCES})
add_library(regrasp::physics ALIAS regrasp_physics)
target_compile_features(regrasp_physics PUBLIC cxx_std_17)
target_include_directories(regrasp_physics PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:include/regrasp> $<INSTALL_INTERFACE:include>)
target_link_libraries(regrasp_physics PUBLIC regrasp_planner PRIVATE mujoco::mujoco Threads::Threads)
target_compile_options(regrasp_physics PRIVATE -Wall -Wextra)
set_target_properties(regrasp_physics PROPERTIES EXPORT_NAME physics POSITION_INDEPENDENT_CODE ON)

install(TARGETS regrasp_planner EXPORT regraspTargets ARCHIVE DESTINATION lib LIBRARY DESTINATION lib)
install(TARGETS regrasp_physics EXPORT regraspPhysicsTargets ARCHIVE DESTINATION lib LIBRARY DESTINATION lib)
# Every public header; sequence_space_ompl.hpp (OMPL's classes for the search, used by the
# planner's sources and tests) and the *_internal.hpp headers (what the sources of one part
# share) are internal.
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/ DESTINATION include/regrasp/planner FILES_MATCHING PATTERN "*.hpp"
  PATTERN "sequence_space_ompl.hpp" EXCLUDE PATTERN "*_internal.hpp" EXCLUDE)
