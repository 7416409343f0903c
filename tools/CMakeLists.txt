# The `regrasp` command line (REGRASP_BUILD_TOOLS): one small file per subcommand (cmd_*.cpp).
if(REGRASP_BUILD_TOOLS)
file(GLOB REGRASP_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(regrasp ${REGRASP_CLI_SOURCES})

# The browser viewer's template (tools/viewer/viewer.html) is embedded into the binary as a
# generated header, regenerated whenever the template changes.
set(REGRASP_VIEWER_HEADER ${CMAKE_CURRENT_BINARY_DIR}/generated/tools/viewer/viewer_template.hpp)
add_custom_command(OUTPUT ${REGRASP_VIEWER_HEADER}
  COMMAND ${CMAKE_COMMAND} -DINPUT=${CMAKE_CURRENT_SOURCE_DIR}/viewer/viewer.html
          -DOUTPUT=${REGRASP_VIEWER_HEADER} -DNAME=kViewerTemplate
          -P ${CMAKE_CURRENT_SOURCE_DIR}/viewer/embed.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/viewer/viewer.html ${CMAKE_CURRENT_SOURCE_DIR}/viewer/embed.cmake
  COMMENT "Embedding the plan viewer template")
target_sources(regrasp PRIVATE ${REGRASP_VIEWER_HEADER})
target_include_directories(regrasp PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(regrasp PRIVATE regrasp::core regrasp::planner regrasp::physics)
if(TARGET CLI11::CLI11)
  target_link_libraries(regrasp PRIVATE CLI11::CLI11)
endif()
target_compile_options(regrasp PRIVATE -Wall -Wextra)
install(TARGETS regrasp RUNTIME DESTINATION bin)
endif()

if(REGRASP_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  file(GLOB REGRASP_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
  add_executable(regrasp_bench ${REGRASP_BENCH_SOURCES})
  target_link_libraries(regrasp_bench PRIVATE regrasp::core regrasp::planner regrasp::physics benchmark::benchmark)
  target_compile_definitions(regrasp_bench PRIVATE REGRASP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

if(REGRASP_BUILD_PYTHON)
  add_subdirectory(python)
endif()
