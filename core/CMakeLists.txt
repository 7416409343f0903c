# regrasp::core: the paper's model (sections II-III), contact feasibility and file I/O.
# Sources are listed by glob (CONFIGURE_DEPENDS) so that adding a module needs no edit here.
file(GLOB REGRASP_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/io/*.cpp)
add_library(regrasp_core ${REGRASP_CORE_SOURCES})
add_library(regrasp::core ALIAS regrasp_core)
target_compile_features(regrasp_core PUBLIC cxx_std_17)
target_include_directories(regrasp_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:include/regrasp> $<INSTALL_INTERFACE:include>)
target_link_libraries(regrasp_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE Qhull::qhull_r fcl)
target_compile_options(regrasp_core PRIVATE -Wall -Wextra)
set_target_properties(regrasp_core PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME core)
install(TARGETS regrasp_core EXPORT regraspTargets ARCHIVE DESTINATION lib LIBRARY DESTINATION lib)
# Headers under include/regrasp/core; consumers include <regrasp/core/...> (include/ is on their
# path), the headers themselves "core/..." (include/regrasp is too). *_internal.hpp (declarations
# shared by the sources of one module, e.g. verify_internal.hpp) are not installed.
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/ DESTINATION include/regrasp/core FILES_MATCHING PATTERN "*.hpp"
  PATTERN "*_internal.hpp" EXCLUDE)
