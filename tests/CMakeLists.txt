# One GoogleTest binary per tested area; every TEST is registered with ctest.
find_package(GTest REQUIRED)
include(GoogleTest)

# regrasp_test_binary(NAME DIR [LONG gtest-filter] [libraries...]): the tests matching the LONG
# filter (GoogleTest syntax, patterns joined by ':') get the ctest label `long`, which
# `tools/test --sanitize` skips (ctest -LE long); plain `tools/test` runs every test.
function(regrasp_test_binary name dir)
  cmake_parse_arguments(ARG "" "LONG" "" ${ARGN})
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*.cpp)
  if(NOT srcs)
    return()
  endif()
  add_executable(${name} ${srcs})
  target_link_libraries(${name} PRIVATE regrasp::core regrasp::planner regrasp::physics GTest::gtest_main ${ARG_UNPARSED_ARGUMENTS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    REGRASP_SOURCE_DIR="${PROJECT_SOURCE_DIR}" REGRASP_BINARY_DIR="${CMAKE_BINARY_DIR}")
  if(ARG_LONG)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "-${ARG_LONG}" PROPERTIES TIMEOUT 600)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "${ARG_LONG}"
      PROPERTIES TIMEOUT 1200 LABELS long)
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
  endif()
endfunction()

# Long: the MuJoCo replays of the planned baton and the Monte Carlo physics trials, the plans of
# the robust-holding, lattice, mu_T band, elbow-choice and four plan-API tests (tens of seconds under the sanitizers; the band
# test also compares 500,000 grasps of a dense grid), the spatial optimiser's dense grids (961
# spatial grasp checks each, 3-4 s in Release), the plan that crosses the planar IK's cut, the extreme-number fuzz regression (146 s under
# the sanitizers) and the task suite (tasks/suite/, one case per file).
regrasp_test_binary(test_core core LONG "FuzzRegression.ExtremeNumbers")
regrasp_test_binary(test_planner planner LONG "PhysicsBaton.*:PhysicsTrials.*:Suite/SuiteTask.*:RobustHolding.PlanForces*:RobustHolding.DefaultSqueeze*:PlanApi.EveryCall*:PlanApi.AnInfeasible*:PlanApi.TimeNormalised*:PlanApi.QuickRegrasps*:ContactOptimizer.Spatial*:Lattice.*:MuBand.BatonPlanBand:ElbowAuto.*:PhysicsControllerBaton.*:DiscQuickApproach.*:JointTurns.PlanKeeps*")
# OMPL's headers for the nearest-neighbour structure's comparison with OMPL's own.
target_include_directories(test_planner SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})
target_link_libraries(test_planner PRIVATE ${OMPL_LIBRARIES})
# test_cli: the physics replays, the study recipe (plans and trials), and the two proofs that the baton has no sequence under soft
# servos (7 s each in Release, 150-170 s under the sanitizers: the exhaustive analysis on both
# lattices with every way to insert regrasps).
if(TARGET regrasp)  # REGRASP_BUILD_TOOLS
  regrasp_test_binary(test_cli cli LONG
    "PhysicsCli.*:Study.*:PlanCli.SoftServosMakeTheBatonInfeasibleAndSayWhy:Catalogue/BadInput.FailsWithOneLineNamingTheCause/task_servos_too_soft")
endif()
# The suite test lists tasks/suite/ when it is discovered (after each link): a task file added or
# removed re-runs CMake (CONFIGURE_DEPENDS) and rebuilds the test, so its cases follow the directory.
file(GLOB REGRASP_SUITE_TASKS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tasks/suite/*.json)
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/planner/test_suite.cpp PROPERTIES
  OBJECT_DEPENDS "${REGRASP_SUITE_TASKS}")
if(TARGET test_cli)
  add_dependencies(test_cli regrasp)
endif()

# Allocation check: the sources of the measure's evaluation (model, kinematics, dynamics, measure)
# recompiled with EIGEN_RUNTIME_NO_MALLOC and live assertions. The rest of the core (the file
# reader the test loads its grasps with) comes from regrasp_core: its members that define the
# recompiled functions are never pulled in, since these objects come first on the link line and
# already define every symbol those members would.
if(REGRASP_NO_MALLOC_TEST)
  set(REGRASP_NO_MALLOC_SOURCES model kinematics dynamics measure)
  list(TRANSFORM REGRASP_NO_MALLOC_SOURCES PREPEND ${PROJECT_SOURCE_DIR}/core/)
  list(TRANSFORM REGRASP_NO_MALLOC_SOURCES APPEND .cpp)
  add_executable(test_no_malloc ${CMAKE_CURRENT_SOURCE_DIR}/no_malloc/test_no_malloc.cpp
    ${REGRASP_NO_MALLOC_SOURCES})
  target_include_directories(test_no_malloc PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(test_no_malloc PRIVATE regrasp::core Eigen3::Eigen GTest::gtest_main)
  target_compile_definitions(test_no_malloc PRIVATE EIGEN_RUNTIME_NO_MALLOC
    REGRASP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_compile_options(test_no_malloc PRIVATE -UNDEBUG)
  gtest_discover_tests(test_no_malloc DISCOVERY_TIMEOUT 60)
endif()

# The consumer test (tests/cmake_export, in the manner of OMPL's tests/cmake_export): installs this
# build into a temporary prefix, builds a small project against it with find_package(regrasp),
# plans the baton twirl with regrasp::planner alone (no MuJoCo on its link line) and replays the
# plan with regrasp::physics. Labelled long: the sanitized pass skips it (its static libraries
# would need the sanitizer runtime in the consumer).
add_test(NAME CMakeExport.ConsumerPlansAndReplaysTheBaton
  COMMAND ${CMAKE_COMMAND} -DBUILD=${CMAKE_BINARY_DIR} -DSOURCE=${PROJECT_SOURCE_DIR}
          -DWORK=${CMAKE_BINARY_DIR}/tests/cmake_export -DCONFIG=$<CONFIG>
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake_export/run.cmake)
set_tests_properties(CMakeExport.ConsumerPlansAndReplaysTheBaton PROPERTIES LABELS long TIMEOUT 900)

# The Python module's tests (tools/python/tests, pytest), with the module built into build/python.
if(TARGET regrasp_python)
  add_test(NAME Python.Pytest
    COMMAND ${REGRASP_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/tools/python/tests)
  set_tests_properties(Python.Pytest PROPERTIES TIMEOUT 600
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;REGRASP_SOURCE_DIR=${PROJECT_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1")
endif()
