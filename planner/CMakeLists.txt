# regrasp::planner: the Ipopt contact optimiser, the OMPL sequence planner and the MuJoCo physics
# replay (physics.cpp, and its Monte Carlo trials physics_trials.cpp, which run replays on
# std::threads; libmujoco is a private dependency: no MuJoCo header is in a public one).
find_package(mujoco REQUIRED)
file(GLOB REGRASP_PLANNER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(regrasp_planner ${REGRASP_PLANNER_SOURCES})
add_library(regrasp::planner ALIAS regrasp_planner)
target_compile_features(regrasp_planner PUBLIC cxx_std_17)
target_include_directories(regrasp_planner PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:include/regrasp>)
target_include_directories(regrasp_planner SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})
target_link_libraries(regrasp_planner PUBLIC regrasp_core PRIVATE PkgConfig::IPOPT ${OMPL_LIBRARIES}
  Boost::serialization Boost::filesystem Boost::system Threads::Threads mujoco::mujoco)
target_compile_options(regrasp_planner PRIVATE -Wall -Wextra)
install(TARGETS regrasp_planner EXPORT regraspTargets ARCHIVE DESTINATION lib LIBRARY DESTINATION lib)
